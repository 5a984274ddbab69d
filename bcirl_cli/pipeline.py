"""The library API for running what the CLI runs: each command is a plan, checked once, and its run.

    from bcirl_cli import pipeline
    plan = pipeline.prepare_learn(env_id="pointmass", method="bcirl", seed=0)   # every check, no work
    with pipeline.Registry("rewards") as reg:
        outcome = pipeline.learn_reward(plan, registry=reg)                      # r<N>, registered

The functions live in ``bcirl_cli.runs`` (``collect``, ``learn``, ``transfer``, ``reproduce``);
this module names them in one place for users of the library. The package itself never imports it.
"""

from __future__ import annotations

from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.checks import check_seed, parse_seeds, set_determinism
from bcirl_cli.runs.collect import CollectPlan, collect_demos, default_demos, prepare_collect, train_expert
from bcirl_cli.runs.learn import LearnOutcome, LearnPlan, learn_reward, learn_rewards, load_demos, prepare_learn
from bcirl_cli.runs.reproduce import reproduce
from bcirl_cli.runs.transfer import TransferOutcome, transfer, transfer_seeds
from bcirl_cli.runs.transfer_plan import TransferPlan, prepare_transfer

__all__ = [
    "CollectPlan",
    "LearnOutcome",
    "LearnPlan",
    "Registry",
    "TransferOutcome",
    "TransferPlan",
    "check_seed",
    "collect_demos",
    "default_demos",
    "learn_reward",
    "learn_rewards",
    "load_demos",
    "parse_seeds",
    "prepare_collect",
    "prepare_learn",
    "prepare_transfer",
    "reproduce",
    "set_determinism",
    "train_expert",
    "transfer",
    "transfer_seeds",
]

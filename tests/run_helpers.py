"""Plan-and-run in one call, for tests that run many small transfers and learning runs."""

from __future__ import annotations

from typing import Any

from bcirl_cli.registry.core import Registry
from bcirl_cli.runs import learn
from bcirl_cli.runs.transfer import TransferOutcome, transfer
from bcirl_cli.runs.transfer_plan import prepare_transfer


def run_transfer(
    reg: Registry,
    *,
    seed: int = 0,
    progress: Any = None,
    resume: bool = False,
    checkpoint_every: int | None = None,
    **request: Any,
) -> TransferOutcome:
    plan = prepare_transfer(registry=reg, **request)
    return transfer(plan, registry=reg, seed=seed, progress=progress, resume=resume, checkpoint_every=checkpoint_every)


def run_learn(
    reg: Registry, *, progress: Any = None, resume: bool = False, checkpoint_every: int | None = None, **request: Any
) -> learn.LearnOutcome:
    plan = learn.prepare_learn(**request)
    return learn.learn_reward(plan, registry=reg, progress=progress, resume=resume, checkpoint_every=checkpoint_every)

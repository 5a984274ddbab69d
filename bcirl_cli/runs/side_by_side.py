"""Runs that differ only in their seed, run side by side by the serial backend (``rl/stack.py``).

``stack_key`` says which jobs can share a stack: learning runs of one config with a method whose
entry trains seeds side by side, or transfers of one kind (the rewards may differ, one per seed).
``run_stack`` runs such a group in one batched computation and registers one artefact per job,
each with the bytes its own run would have (``stacked_with`` in its info says it was stacked).
"""

from __future__ import annotations

from typing import Any, Hashable, Sequence

from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.loop import Progress
from bcirl_cli.runs.jobs import LearnJob, TransferJob


def stack_key(job: Any, registry: Registry) -> Hashable | None:
    """Jobs with equal keys (and distinct seeds) can run as one stack; None: this one runs alone."""
    if isinstance(job, LearnJob):
        from bcirl_cli.methods import method_spec
        from bcirl_cli.registry.artefacts import config_hash

        if not method_spec(job.method).stacks(job.cfg):
            return None
        return (
            "learn",
            job.env_id,
            job.method,
            config_hash(job.cfg, observing=True),
            str(job.demos_path),
            job.demos_sha256,
            job.backend,
        )
    if isinstance(job, TransferJob) and job.mode != "policy":
        parent = registry.get(job.reward_id)  # one reward per seed, all of one method and config
        return (
            "transfer",
            parent.env,
            parent.method,
            parent.config_hash,
            job.dist,
            job.mode,
            job.steps,
            job.episodes,
            job.eval_backend,
        )
    return None


def run_stack(jobs: Sequence[Any], *, registry: Registry, progress: Progress | None = None) -> list[ArtefactMeta]:
    """Run ``jobs`` (equal ``stack_key``s, distinct seeds) side by side where they can, else in turn."""
    from bcirl_cli.runs import learn
    from bcirl_cli.runs.transfer import stackable, transfer_seeds

    if isinstance(jobs[0], LearnJob):
        plans = [job.plan() for job in jobs]
        return [o.meta for o in learn.learn_rewards(plans, registry=registry, progress=progress)]
    runs = [(job.plan(registry), job.seed) for job in jobs]
    if not stackable(runs, registry):
        return [job.run(registry, progress=progress, resume=True) for job in jobs]
    return [o.meta for o in transfer_seeds(runs, registry=registry, progress=progress)]

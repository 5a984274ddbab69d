"""``--seeds 0,1,2``: several seeds of one learning run in one process (``learn.learn_rewards``)."""

from __future__ import annotations

import dataclasses
from typing import Any

import typer

from bcirl_cli.errors import BcirlError


def learn_seeds(
    ctx: typer.Context, plan: Any, seeds_text: str, *, resume: bool, as_json: bool, note: str | None = None
) -> None:
    """Run ``plan`` once per seed of ``seeds_text`` and print one registered artefact per seed
    (``note``: a line for the log once every check passed)."""
    from bcirl_cli.cli.common import (
        emit,
        err,
        final_eval_words,
        interrupted,
        metrics_table,
        progress_bar,
        registry_root,
        shown,
    )
    from bcirl_cli.registry.core import Registry
    from bcirl_cli.runs import checks, learn

    seeds = checks.parse_seeds(seeds_text)
    stacked = plan.method.stacks(plan.cfg) and len(seeds) > 1
    if resume and stacked:
        raise BcirlError(
            "a stack of seeds keeps no checkpoints; resume a killed seed on its own with --seed", field="seeds"
        )
    plans = [dataclasses.replace(plan, seed=s) for s in seeds]
    total = plan.iterations * (1 if stacked else len(plans))
    how = "side by side" if stacked else "one after another"
    with Registry(registry_root(ctx)) as registry:
        registry.preflight()
        if note is not None:
            err.print(note, highlight=False, soft_wrap=True)
        calls = [0]

        def progress(_it: int, _n: int, steps: int, stats: dict[str, float]) -> None:
            calls[0] += 1
            bar(calls[0], shown(stats), steps)

        with (
            interrupted(resume_hint=False),
            progress_bar(
                f"{plan.method.name} on {plan.env_id}, seeds {seeds_text} ({how})", total, quiet=as_json
            ) as bar,
        ):
            outcomes = learn.learn_rewards(plans, registry=registry, progress=progress)
    for p, outcome in zip(plans, outcomes):
        payload = {
            "id": outcome.meta.id,
            "kind": outcome.meta.kind,
            "env": p.env_id,
            "method": p.method.name,
            "seed": p.seed,
            "metrics": outcome.metrics,
        }
        emit(
            as_json,
            payload,
            metrics_table(f"registered {outcome.meta.id} (seed {p.seed})", {"id": outcome.meta.id, **outcome.metrics}),
        )
    if not as_json:
        ids = ", ".join(o.meta.id for o in outcomes)
        err.print(
            f"{ids} are in {registry_root(ctx)}; their metrics are {final_eval_words(plan)}",
            highlight=False,
            soft_wrap=True,
        )


def transfer_seeds(ctx: typer.Context, rewards_text: str, seeds_text: str, *, as_json: bool, **request: Any) -> None:
    """Transfer each (reward, seed) pair and print one registered transfer per pair."""
    from bcirl_cli.cli.common import emit, interrupted, metrics_table, progress_bar, registry_root, shown
    from bcirl_cli.registry.shipped import open_layered
    from bcirl_cli.runs import checks
    from bcirl_cli.runs.transfer import stackable
    from bcirl_cli.runs.transfer import transfer_seeds as run_seeds
    from bcirl_cli.runs.transfer_plan import GT_REWARDS, prepare_transfer

    seeds = checks.parse_seeds(seeds_text)
    rewards = rewards_text.split(",")
    if len(rewards) == 1:
        rewards = rewards * len(seeds)
    if len(rewards) != len(seeds):
        raise BcirlError(
            f"names {len(rewards)} rewards for {len(seeds)} seeds: give one reward, or one per seed", field="reward"
        )
    create = all(r in GT_REWARDS or ":" in r for r in rewards)
    with open_layered(registry_root(ctx), create=create) as registry:
        runs = [(prepare_transfer(registry=registry, reward_id=r, **request), s) for r, s in zip(rewards, seeds)]
        registry.preflight()  # bad input fails above, before the progress bar
        stacked = stackable(runs, registry)
        total = runs[0][0].total_updates * (1 if stacked else len(runs))
        calls = [0]

        def progress(_u: int, _n: int, steps: int, stats: dict[str, float]) -> None:
            calls[0] += 1
            bar(calls[0], shown(stats), steps)

        how = "side by side" if stacked else "one after another"
        with (
            interrupted(resume_hint=False),
            progress_bar(
                f"transfer {rewards_text} -> {runs[0][0].dist}, seeds {seeds_text} ({how})", total, quiet=as_json
            ) as bar,
        ):
            outcomes = run_seeds(runs, registry=registry, progress=progress)
    for (plan, seed), outcome in zip(runs, outcomes):
        m = outcome.meta
        payload = {
            "id": m.id,
            "parent": m.parent,
            "env": m.env,
            "method": m.method,
            "mode": plan.mode,
            "dist": plan.dist,
            "seed": seed,
            "metrics": outcome.metrics,
        }
        emit(
            as_json,
            payload,
            metrics_table(
                f"registered {m.id} (seed {seed})",
                {"id": m.id, "parent": m.parent or "-", "mode": plan.mode, "dist": plan.dist, **outcome.metrics},
            ),
        )

"""The outer loop every method runs: iterate, evaluate on the curve, report, snapshot, evaluate last.

A method writes only what one iteration does (``step``); this loop owns the bookkeeping around it,
so every method's curve, progress reports and checkpoints mean the same thing::

    result = run_loop(iterations=n, step=one_iteration, parts=dict(agent=agent, generator=gen),
                      seeds=seeds, evaluate=lambda s: evaluate(eval_env, agent, seed=s), ...)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from bcirl_cli.rl.resume import Checkpoint, resume, save
from bcirl_cli.rl.seeds import Seeds

#: progress(iteration, total_iterations, env_steps, stats) after every iteration
Progress = Callable[[int, int, int, dict[str, float]], None]


@dataclass
class LoopResult:
    curve: list[dict[str, float]]
    steps: int  # env steps taken, all iterations (0 for methods that never step the env)
    stats: dict[str, float] = field(default_factory=dict)  # the last iteration's
    final: Any = None  # the final evaluation, if the loop was given one


def iterations_for(total_steps: int, steps_per_iteration: int) -> int:
    """Outer iterations an env-step budget buys (at least one)."""
    return max(1, total_steps // steps_per_iteration)


def run_loop(
    *,
    iterations: int,
    step: Callable[[int], dict[str, float]],
    parts: dict[str, Any],
    seeds: Seeds,
    eval_every: int,
    evaluate: Callable[[int], Any] | None = None,
    steps_per_iteration: int = 0,
    curve_stats: Sequence[str] = (),
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
) -> LoopResult:
    """Run ``step(it)`` for every iteration not yet done (a checkpoint may hold some).

    Every ``eval_every`` iterations and after the last, ``evaluate(seed)`` adds a curve point with
    the step count, distance, success and the ``curve_stats`` of that iteration (without
    ``evaluate``, the point holds only the stats). ``parts`` is everything a snapshot must hold;
    the curve is added to it. After the loop, ``evaluate`` runs once more on the final-evaluation
    seed (``LoopResult.final``).
    """
    curve: list[dict[str, float]] = []
    parts = {**parts, "curve": curve}
    start, steps = resume(checkpoint, parts, steps=0)
    stats: dict[str, float] = {}
    for it in range(start, iterations):
        stats = step(it)
        steps += steps_per_iteration
        if (it + 1) % eval_every == 0 or it + 1 == iterations:
            x = steps if steps_per_iteration else it + 1
            if evaluate is None:
                curve.append({"step": x, **{k: stats[k] for k in curve_stats}})
            else:
                ev = evaluate(seeds.curve_eval)
                curve.append({"step": x, "distance": ev.mean, "success": ev.success_rate,
                              **{k: stats.get(k, math.nan) for k in curve_stats}})
                stats["eval_distance"] = ev.mean
        if progress is not None:
            progress(it, iterations, steps, stats)
        save(checkpoint, parts, it + 1, iterations, steps=steps)
    final = evaluate(seeds.final_eval) if evaluate is not None else None
    return LoopResult(curve=curve, steps=steps, stats=stats, final=final)

"""The outer loop every method runs: iterate, evaluate on the curve, report, snapshot, evaluate last.

A method writes only what one iteration does (``step``); this loop owns the bookkeeping around it,
so every method's curve, progress reports and checkpoints mean the same thing::

    result = run_loop(iterations=n, step=one_iteration, parts=dict(agent=agent, generator=gen),
                      seeds=seeds, evaluate=lambda s: evaluate(eval_env, agent, seed=s), ...)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

from bcirl_cli.rl.resume import Checkpoint, resume, save
from bcirl_cli.rl.seeds import Seeds

#: progress(iteration, total_iterations, env_steps, stats) after every iteration
Progress = Callable[[int, int, int, dict[str, float]], None]


class Probe(Protocol):
    """What the loop needs of a reward probe: when it is due, and a run on the current reward."""

    def due(self, iteration: int) -> bool: ...

    def run(self) -> Any: ...  # an Evaluation: .mean and .success_rate


@dataclass
class LoopResult:
    curve: list[dict[str, float]]
    steps: int  # env steps taken, all iterations (0 for methods that never step the env)
    stats: dict[str, Any] = field(default_factory=dict)  # the last iteration's
    final: Any = None  # the final evaluation, if the loop was given one
    #: a stack of seeds' loop: one curve and one final evaluation per seed (``curve`` is the first)
    curves: list[list[dict[str, float]]] = field(default_factory=list)
    finals: list[Any] = field(default_factory=list)


def run_loop(
    *,
    iterations: int,
    step: Callable[[int], dict[str, Any]],
    parts: dict[str, Any],
    seeds: Seeds | Sequence[Seeds],
    eval_every: int,
    evaluate: Callable[[Any], Any] | None = None,
    steps_per_iteration: int = 0,
    curve_stats: Sequence[str] = (),
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    probe: Probe | None = None,
) -> LoopResult:
    """Run ``step(it)`` for every iteration not yet done (a checkpoint may hold some).

    Every ``eval_every`` iterations and after the last, ``evaluate(seed)`` adds a curve point with
    the step count, distance, success and the ``curve_stats`` of that iteration (without
    ``evaluate``, the point holds only the stats). ``parts`` is everything a snapshot must hold;
    the curve is added to it. After the loop, ``evaluate`` runs once more on the final-evaluation
    seed (``LoopResult.final``).

    ``probe``: (``due(it)``, ``run()``), a reward probe (``rl.probe``) whose final metric goes on
    the curve as ``probe_distance`` and ``probe_success`` after each iteration it is due (a point
    of its own, or beside that iteration's evaluation); for a stack, ``run()`` gives one per member.

    For a stack of seeds (``rl.stack``) ``seeds`` is their list: ``evaluate`` then takes one seed
    per member and returns one evaluation each, ``step``'s stats may hold one value per member,
    and each member gets its own curve. Such a loop takes no checkpoint.
    """
    members = [seeds] if isinstance(seeds, Seeds) else list(seeds)
    stacked = not isinstance(seeds, Seeds)
    if stacked and checkpoint is not None and checkpoint.sink is not None:
        raise ValueError("a stack of seeds is not checkpointed; run the seeds one by one to resume them")
    curves: list[list[dict[str, float]]] = [[] for _ in members]
    parts = {**parts, "curve": curves[0]}

    def stream(name: str) -> Any:
        values = [m.of(name) for m in members]
        return values if stacked else values[0]

    def evaluations(name: str) -> list[Any]:
        ev = evaluate(stream(name))  # type: ignore[misc]  # called only when evaluate is given
        return list(ev) if stacked else [ev]

    def member_stat(stats: dict[str, Any], key: str, i: int) -> float:
        v = stats.get(key, math.nan)
        return v[i] if isinstance(v, list) else v

    start, steps = resume(checkpoint, parts, steps=0)
    stats: dict[str, Any] = {}
    for it in range(start, iterations):
        stats = step(it)
        steps += steps_per_iteration
        if (it + 1) % eval_every == 0 or it + 1 == iterations:
            x = steps if steps_per_iteration else it + 1
            if evaluate is None:
                for i, curve in enumerate(curves):
                    curve.append({"step": x, **{k: member_stat(stats, k, i) for k in curve_stats}})
            else:
                evs = evaluations("curve_eval")
                for i, (curve, ev) in enumerate(zip(curves, evs)):
                    curve.append(
                        {
                            "step": x,
                            "distance": ev.mean,
                            "success": ev.success_rate,
                            **{k: member_stat(stats, k, i) for k in curve_stats},
                        }
                    )
                stats["eval_distance"] = [ev.mean for ev in evs] if stacked else evs[0].mean
        if probe is not None and probe.due(it):
            x = steps if steps_per_iteration else it + 1
            probes = list(probe.run()) if stacked else [probe.run()]  # a stack: one probe per member
            for curve, ev in zip(curves, probes, strict=True):
                if not curve or curve[-1]["step"] != x:
                    curve.append({"step": x})
                curve[-1].update(probe_distance=ev.mean, probe_success=ev.success_rate)
            stats["probe_distance"] = [ev.mean for ev in probes] if stacked else probes[0].mean
        if progress is not None:
            progress(it, iterations, steps, _mean_over_members(stats) if stacked else stats)
        save(checkpoint, parts, it + 1, iterations, steps=steps)
    finals = evaluations("final_eval") if evaluate is not None else [None] * len(members)
    return LoopResult(curve=curves[0], steps=steps, stats=stats, final=finals[0], curves=curves, finals=finals)


def _mean_over_members(stats: dict[str, Any]) -> dict[str, float]:
    """A stack's per-seed stats as their means, for a progress display."""
    return {k: (sum(v) / len(v) if isinstance(v, list) else v) for k, v in stats.items()}

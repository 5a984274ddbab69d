"""A sweep: one method on one env over a grid of settings and seeds, every run a ``learn-reward``.

The grid is the cartesian product of its axes (``ppo.lr=1e-4,1e-3`` x ``reward_lr=1e-3,1e-2``)
times the seeds; each point is the preset with the fixed ``--set`` overrides and then the point's
values, so a sweep over the reach study's two learning rates makes exactly the runs
``reproduce --table reach-lr`` reads. Every point is planned (and checked) before any run starts,
and a point whose run is already registered is reused, so a killed sweep resumes when rerun.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import config_hash
from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.backends import SerialBackend
from bcirl_cli.runs.jobs import Emit, Finished, LearnJob, Step, ready


@dataclass(frozen=True)
class SweepPoint:
    settings: tuple[str, ...]  # the grid's KEY=VALUE items of this point
    seed: int
    job: LearnJob
    steps: int  # env steps its run takes

    @property
    def label(self) -> str:
        return f"{self.job.method} seed {self.seed}: {' '.join(self.settings) or 'the preset'}"


@dataclass(frozen=True)
class SweepPlan:
    env_id: str
    method: str
    axes: tuple[tuple[str, tuple[str, ...]], ...]  # (key, raw values) per grid axis
    points: tuple[SweepPoint, ...]


@dataclass
class SweepOutcome:
    plan: SweepPlan
    runs: list[Finished]  # one per point, in the plan's order


def split_values(text: str) -> list[str]:
    """``1e-4,[64,64],3`` -> ``['1e-4', '[64,64]', '3']``: commas inside brackets stay."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch in "[{(") - (ch in "]})")
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [*parts, cur.strip()]


def parse_grid(items: Sequence[str]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """``["ppo.lr=1e-4,1e-3", ...]`` -> ``(("ppo.lr", ("1e-4", "1e-3")), ...)``, checked."""
    axes: dict[str, tuple[str, ...]] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        values = tuple(split_values(raw))
        if not sep or not key or not all(values):
            raise BcirlError(f"{item!r}: expected KEY=VALUE[,VALUE...], e.g. ppo.lr=1e-4,1e-3", field="grid")
        if key in axes:
            raise BcirlError(f"{key} is given twice; put all its values in one --grid {key}=A,B", field="grid")
        if len(set(values)) < len(values):
            raise BcirlError(f"{item!r}: a value is listed twice", field="grid")
        axes[key] = values
    return tuple(axes.items())


def plan_sweep(
    *,
    env_id: str,
    method: str,
    grid: Sequence[str],
    seeds: Sequence[int],
    overrides: Sequence[str] = (),
    steps: int | None = None,
    demos_path: Path | None = None,
    backend: str = "torch",
) -> SweepPlan:
    """Check every point of the grid (and the demos) and build its config; nothing runs, nothing is
    written. BcirlError naming the field (``grid`` for a grid value) when anything is wrong."""
    from bcirl_cli.runs import checks, collect, learn

    axes = parse_grid(grid)
    fixed = {o.partition("=")[0].strip() for o in overrides}
    for key, _ in axes:
        if key in fixed:
            raise BcirlError(f"{key} is also set by --set; give it in one place", field="grid")
    if not seeds:
        raise BcirlError("give at least one seed", field="seeds")
    checks.check_backend(env_id, backend, field="env_backend")
    request: dict[str, Any] = dict(env_id=env_id, method=method, steps=steps, backend=backend)
    learn.prepare_learn(**request, overrides=overrides, check_demos=False)  # --set, --steps, ... alone first
    for key, values in axes:  # then each grid value alone, so an error names --grid
        for v in values:
            _as_grid(lambda: learn.prepare_learn(**request, overrides=[*overrides, f"{key}={v}"], check_demos=False))  # noqa: B023 (called here)
    demos_path = Path(demos_path) if demos_path is not None else collect.default_demos(env_id)
    points: list[SweepPoint] = []
    seen: dict[tuple[str, int], str] = {}
    for combo in itertools.product(*[[f"{key}={v}" for v in values] for key, values in axes]):
        plan = _as_grid(
            lambda: learn.prepare_learn(**request, demos_path=demos_path, seed=seeds[0], overrides=[*overrides, *combo])  # noqa: B023
        )
        label = " ".join(combo) or "the preset"
        for seed in seeds:
            ident = (config_hash(plan.cfg), seed)
            if ident in seen:
                raise BcirlError(f"{seen[ident]} and {label} are the same run (equal configs)", field="grid")
            seen[ident] = label
            job = LearnJob(
                env_id=plan.env_id,
                method=plan.method.name,
                cfg=plan.cfg,
                seed=seed,
                demos_path=plan.demos_path.absolute(),
                demos_sha256=plan.demo_set.sha256,
                backend=backend,
            )
            points.append(
                SweepPoint(
                    settings=combo,
                    seed=seed,
                    job=job,
                    steps=plan.iterations * plan.method.env_steps_per_iteration(plan.cfg),
                )
            )
    return SweepPlan(env_id=env_id, method=method, axes=axes, points=tuple(points))


def _as_grid(prepare: Any) -> Any:
    """``prepare()``, its bad-override errors reworded as errors of the grid."""
    try:
        return prepare()
    except BcirlError as e:
        if e.field != "overrides":
            raise
        raise BcirlError(e.message, field="grid") from None


def sweep(plan: SweepPlan, *, registry: Registry, backend: Any = None, emit: Emit | None = None) -> SweepOutcome:
    """Run (or reuse) every point of ``plan`` on ``backend`` (default: serial, in this process)."""
    steps = [Step(i, p.label, p.steps, make=ready(p.job)) for i, p in enumerate(plan.points)]
    done = (backend or SerialBackend()).run(steps, registry=registry, emit=emit)
    return SweepOutcome(plan=plan, runs=[done[i] for i in range(len(plan.points))])

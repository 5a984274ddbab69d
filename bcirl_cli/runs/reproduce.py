"""Reproduce a paper table: every reward-learning and transfer run it needs, resumable.

The runs come from the table's definition (``studies.py``): for each method of its
columns and each seed, learn the reward (:func:`bcirl_cli.runs.learn.learn_reward`, which also
trains the policy of a ``Train`` row; BC registers a policy instead), then one transfer
(:func:`bcirl_cli.runs.transfer.transfer`) per (row, column) that is not the learning run's own metric,
in the column's mode on the row's distribution, evaluated on the column's backend. A run whose
artefact is already in the registry with the same config hash, seed and demos (and, for a
transfer, the same parent) is reused, so an interrupted reproduction resumes where it stopped; a run killed mid-way
continues from its last checkpoint (same bytes as an uninterrupted run).

``steps_scale`` multiplies every run's env-step budget (at least one update each): 1.0 is the
paper's budget, small values give a quick end-to-end check. The expert that records missing demos
is not scaled (the demos define the task).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Mapping

from bcirl_cli.config import TrainConfig, outer_iterations
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import METHODS
from bcirl_cli.presets import PRESETS, preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.backends import SerialBackend
from bcirl_cli.runs.jobs import LearnJob, RunEvent, Step, TransferJob, ready
from bcirl_cli.runs.studies import table_def, variant_config
from bcirl_cli.util import is_gym

#: demonstrations per task (SPEC: 4 for point mass, 100 with the obstacle and on Fetch, 1 on TriFinger)
DEMOS_PER_ENV = {"pointmass": 4, "pointmass-obstacle": 100, "fetch": 100, "trifinger": 1}


@dataclass(frozen=True)
class Run:
    kind: str  # "reward" or "transfer"
    method: str
    seed: int
    steps: int  # env steps the run takes
    dist: str | None = None  # transfers only
    mode: str = "reward"  # transfers only
    eval_backend: str = "torch"  # transfers only
    variant: str = ""  # the learning run's --set overrides in a study's grid ("" = the preset)

    @property
    def learner(self) -> tuple:
        """Key of the learning run: (method, seed), plus the variant in a study's grid."""
        return (self.method, self.seed) + ((self.variant,) if self.variant else ())

    @property
    def label(self) -> str:
        if self.kind == "reward":
            what = "learn reward" + (f" ({self.variant})" if self.variant else "")
        else:
            how = "" if self.mode == "reward" else f" ({self.mode})"
            where = "" if self.eval_backend == "torch" else f", evaluated on {self.eval_backend}"
            what = f"transfer to {self.dist}{how}{where}"
        return f"{self.method} seed {self.seed}: {what}"


@dataclass
class ReproduceEvent:
    """What ``progress`` receives. ``event``: demos | queued | start | progress | done | failed."""

    event: str
    index: int = 0  # of the run in the plan
    runs: int = 0
    run: Run | None = None
    steps_done: int = 0  # over the whole reproduction (reused runs count as done)
    steps_total: int = 0
    artefact_id: str | None = None
    reused: bool = False
    message: str = ""
    stats: dict[str, float] = field(default_factory=dict)
    run_steps: int = 0  # this run's env steps so far
    error: str = ""  # why a run failed


@dataclass
class ReproduceOutcome:
    """The runs of a table (``report.tables.build_table`` assembles it from these ids)."""

    table: str
    methods: list[str]
    #: (method, seed) -> r<N>; (method, seed, variant) in a study's grid
    rewards: dict[tuple, str] = field(default_factory=dict)
    #: (method, seed, dist, mode, eval_backend) -> t<N>; plus the variant in a study's grid
    transfers: dict[tuple, str] = field(default_factory=dict)
    created: list[str] = field(default_factory=list)
    reused: list[str] = field(default_factory=list)


#: the largest --steps-scale: the paper's budgets times this stay below the steps ceiling (bounds.py)
MAX_STEPS_SCALE = 1000.0


def scaled(cfg: Any, scale: float, minimum: int, field: str = "total_steps") -> Any:
    """``cfg`` with its budget ``field`` scaled (at least ``minimum``); unchanged at scale 1."""
    if scale == 1.0:
        return cfg
    return cfg.model_copy(update={field: max(minimum, int(round(getattr(cfg, field) * scale)))})


def _scaled_method_config(method: str, cfg: Any, scale: float) -> Any:
    """A learning run's config at ``scale`` of its budget: at least one iteration (or step)."""
    spec = METHODS[method]
    return scaled(cfg, scale, spec.steps_per_iteration(cfg) or 1, spec.budget_field)


def _reward_run_steps(method: str, cfg: Any) -> int:
    spec = METHODS[method]
    return spec.iterations(cfg) * spec.env_steps_per_iteration(cfg)  # every env step, a population's too


def reproduce(
    *,
    registry: Registry,
    table: str = "pointmass",
    methods: Iterable[str] | None = None,
    seeds: int = 3,
    steps_scale: float = 1.0,
    demos_path: Path | None = None,
    episodes: int = 100,
    progress: Callable[[ReproduceEvent], None] | None = None,
    backend: Any = None,
) -> ReproduceOutcome:
    """Run (or reuse) every run ``table`` needs on ``backend`` (default: serial, in this process)."""
    from bcirl_cli.runs import collect, learn

    tdef = table_def(table)
    if seeds < 1:
        raise BcirlError(f"must be at least 1, got {seeds}", field="seeds")
    if not 0 < steps_scale <= MAX_STEPS_SCALE:  # inf and nan too: a budget is a whole number of steps
        raise BcirlError(f"must be a number in (0, {MAX_STEPS_SCALE:g}], got {steps_scale}", field="steps_scale")
    env = tdef.env
    if tdef.columns is not None:  # a fixed table: its columns' methods
        known = set(tdef.methods)
        default = tdef.methods
    else:  # a column per method: every reward-learning method with a preset for the env
        presets: set[str] = set(PRESETS.get(env, {}))
        if is_gym(env):  # a user's gymnasium env: every method that runs on it has a generic preset
            from bcirl_cli.envs import env_class

            presets = {m for m, s in METHODS.items() if s.unsupported(env, env_class(env).obs_dim) is None}
        known = {m for m in presets if m in METHODS and METHODS[m].produces == "reward"}
        default = list(tdef.default_methods)
    methods = list(dict.fromkeys(methods)) if methods is not None else default
    unknown = [m for m in methods if m not in known]
    if unknown or not methods:
        raise BcirlError(
            f"unknown method(s) {', '.join(unknown) or '(none given)'}; choose from {', '.join(sorted(known))}",
            field="methods",
        )

    def emit(ev: ReproduceEvent) -> None:
        if progress is not None:
            progress(ev)

    outcome = ReproduceOutcome(table=table, methods=methods)

    # -- the plan: configs first, so the total is known before anything runs
    plan: list[tuple[Run, Any]] = []
    tcfg = preset(env, "transfer")
    assert isinstance(tcfg, TrainConfig)
    transfer_steps = scaled(tcfg, steps_scale, tcfg.ppo.batch_size).total_steps
    transfer_run_steps = outer_iterations(transfer_steps, tcfg.ppo.batch_size) * tcfg.ppo.batch_size
    transfer_steps_of = {"reward": transfer_run_steps, "policy+reward": transfer_run_steps, "policy": 0}
    for method in methods:
        # the learning runs this method's cells come from: its preset, or one per grid variant
        learners: dict[str, tuple[Any, list[tuple[str, str, str]]]] = {}  # variant -> (cfg, transfers)
        for col in tdef.method_columns([method]):
            for row in tdef.rows:
                variant = ",".join((*row.overrides, *col.overrides))
                if variant not in learners:
                    cfg = variant_config(env, method, row, col) if variant else preset(env, method)
                    learners[variant] = (_scaled_method_config(method, cfg, steps_scale), [])
                wanted = learners[variant][1]  # (dist, mode, eval_backend), each once
                if row.learning and not col.train_by_transfer:
                    continue
                if (row.dist, col.mode, col.eval_backend) not in wanted:
                    wanted.append((row.dist, col.mode, col.eval_backend))
        for seed in range(seeds):
            for variant, (cfg, wanted) in learners.items():
                plan.append((Run("reward", method, seed, _reward_run_steps(method, cfg), variant=variant), cfg))
                for dist, mode, eval_backend in wanted:
                    plan.append(
                        (
                            Run(
                                "transfer",
                                method,
                                seed,
                                transfer_steps_of[mode],
                                dist,
                                mode,
                                eval_backend,
                                variant=variant,
                            ),
                            None,
                        )
                    )
    steps_total = sum(r.steps for r, _ in plan)

    # -- demos (shared by every method)
    chosen = Path(demos_path) if demos_path is not None else collect.default_demos(env)
    # yours or the shipped ones, said once the demos passed their checks below
    note = collect.demos_choice(env, chosen) if plan and demos_path is None and chosen.is_file() else None
    demos_path = chosen.absolute()
    if plan and not demos_path.is_file():
        emit(ReproduceEvent("demos", message=f"no demos at {demos_path}: training an expert and recording them"))
        demos_path.parent.mkdir(parents=True, exist_ok=True)
        collect.collect_demos(
            collect.prepare_collect(
                env, num=DEMOS_PER_ENV.get(env, 4), seed=0, out=demos_path, cache_dir=registry.root / "experts"
            )
        )
    demo_sha = learn.load_demos(demos_path, env)[0].sha256 if plan else None
    for n in sorted({(cfg.num_demos or 0) for _, cfg in plan if cfg is not None} - {0}):
        learn.load_demos(demos_path, env, num_demos=n)  # a subset past the file's end fails before any run
    if note is not None:
        emit(ReproduceEvent("demos", message=note))

    # -- the runs, as steps of a backend: a transfer once its reward (and any twin whose policy it
    # evaluates elsewhere) is registered; registered runs are reused, so a rerun resumes
    steps: list[Step] = []
    reward_step: dict[tuple, int] = {}  # learner -> index of its reward run
    trained_step: dict[tuple, int] = {}  # (learner, dist, mode) -> its transfer evaluated on torch
    for index, (run, cfg) in enumerate(plan):
        if run.kind == "reward":
            reward_step[run.learner] = index
            job = LearnJob(
                env_id=env,
                method=run.method,
                cfg=cfg,
                seed=run.seed,
                demos_path=demos_path,
                demos_sha256=demo_sha or "",
            )
            steps.append(Step(index, run.label, run.steps, make=ready(job)))
            continue
        after: tuple[int, ...] = (reward_step[run.learner],)
        twin = (run.learner, run.dist, run.mode)
        if run.eval_backend == "torch":
            trained_step[twin] = index
        elif twin in trained_step:
            after += (trained_step[twin],)

        def make(ids: Mapping[Hashable, str], run: Run = run, parent: int = after[0]) -> TransferJob:
            return TransferJob(
                reward_id=ids[parent],
                dist=run.dist or "",
                mode=run.mode,
                steps=transfer_steps,
                episodes=episodes,
                eval_backend=run.eval_backend,
                seed=run.seed,
            )

        steps.append(Step(index, run.label, run.steps, make=make, after=after))

    finished_steps = 0  # env steps of the finished runs; of each running one:
    current: dict[Hashable, int] = {}

    def on_run(ev: RunEvent) -> None:
        nonlocal finished_steps
        assert isinstance(ev.key, int)  # a step's key is its index in the plan
        run = plan[ev.key][0]
        if ev.event in ("done", "failed"):
            finished_steps += run.steps if ev.event == "done" else 0
            current.pop(ev.key, None)
        elif ev.event in ("start", "progress"):
            current[ev.key] = ev.steps
        emit(
            ReproduceEvent(
                ev.event,
                index=ev.key,
                runs=len(plan),
                run=run,
                steps_done=finished_steps + sum(current.values()),
                steps_total=steps_total,
                artefact_id=ev.artefact_id,
                reused=ev.reused,
                stats=ev.stats,
                run_steps=ev.steps,
                error=ev.error,
            )
        )

    done = (backend or SerialBackend()).run(steps, registry=registry, emit=on_run)
    for index, (run, _) in enumerate(plan):
        aid = done[index].artefact_id
        (outcome.reused if done[index].reused else outcome.created).append(aid)
        if run.kind == "reward":
            outcome.rewards[run.learner] = aid
        else:
            # a study's variants each have their own transfers: the variant is part of the key
            outcome.transfers[
                (run.method, run.seed, run.dist or "", run.mode, run.eval_backend)
                + ((run.variant,) if run.variant else ())
            ] = aid
    return outcome

"""Where runs execute: one after another in this process, or as Ray tasks (``ray_backend.py``).

A *job* is one run, described by value so it can be sent to another machine: a reward-learning
run (``LearnJob``) or a transfer (``TransferJob``). ``job.registered(registry)`` finds the artefact
an earlier run of it registered (so a killed sweep or reproduction resumes), and
``job.run(registry)`` runs it and registers what it makes. The backends schedule *steps*: a job
made once the steps it depends on (``after``) are registered (a transfer needs its reward's id).

The serial backend runs each job straight into the user's registry. The Ray backend runs each
job in a worker, into a temporary registry of the worker's own, and registers the files the
worker sends back (``Registry.ingest``): no shared filesystem is needed, and the registry holds
the same artefacts, byte for byte, as a serial run would make.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Mapping, Protocol, Sequence

from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.loop import Progress

BACKENDS = ("serial", "ray")


class Job(Protocol):
    #: a file the run reads, by the path its lineage records (a worker gets a copy); None: none
    demos_path: Path | None

    def registered(self, registry: Registry) -> ArtefactMeta | None: ...

    def inputs(self, registry: Registry) -> tuple[str, ...]: ...

    def run(self, registry: Registry, *, progress: Progress | None = None, demos_file: Path | None = None,
            resume: bool = False) -> ArtefactMeta: ...


@dataclass(frozen=True)
class LearnJob:
    """A reward-learning run of a fully built config (``pipeline.prepare_learn`` checked it)."""

    env_id: str
    method: str
    cfg: Any
    seed: int
    demos_path: Path
    demos_sha256: str
    backend: str = "torch"  # the env's

    def registered(self, registry: Registry) -> ArtefactMeta | None:
        """The latest artefact of this same run (env, method, config, seed, demos), if any."""
        from bcirl_cli.methods import method_spec

        hits = [m for m in registry.find(method_spec(self.method).produces, env=self.env_id, method=self.method,
                                         config=self.cfg, seed=self.seed)
                if m.demos_sha256 == self.demos_sha256 and m.info.get("backend", "torch") == self.backend]
        return hits[-1] if hits else None

    def inputs(self, registry: Registry) -> tuple[str, ...]:
        return ()

    def plan(self, demos_file: Path | None = None) -> Any:
        """The run's ``LearnPlan``; ``demos_file``: a local copy of ``demos_path`` (on a worker),
        while the lineage names the original."""
        from bcirl_cli.runs import pipeline

        plan = pipeline.prepare_learn(env_id=self.env_id, method=self.method, demos_path=demos_file or self.demos_path,
                                      seed=self.seed, cfg=self.cfg, backend=self.backend)
        if plan.demo_set.sha256 != self.demos_sha256:
            raise BcirlError(f"demos file {self.demos_path} changed since the run was planned", field="demos")
        return dataclasses.replace(plan, demos_path=self.demos_path)

    def run(self, registry: Registry, *, progress: Progress | None = None, demos_file: Path | None = None,
            resume: bool = False) -> ArtefactMeta:
        from bcirl_cli.runs import pipeline

        plan = self.plan(demos_file)
        return pipeline.learn_reward(plan, registry=registry, progress=progress, resume=resume).meta


@dataclass(frozen=True)
class TransferJob:
    """A transfer of a registered reward (or its policy), as ``transfer.prepare_transfer`` takes it."""

    reward_id: str
    dist: str
    mode: str
    steps: int | None
    episodes: int
    eval_backend: str
    seed: int
    demos_path: None = None

    def plan(self, registry: Registry) -> Any:
        from bcirl_cli.runs.transfer import prepare_transfer

        return prepare_transfer(registry=registry, reward_id=self.reward_id, dist=self.dist, mode=self.mode,
                                steps=self.steps, episodes=self.episodes, eval_backend=self.eval_backend)

    def registered(self, registry: Registry) -> ArtefactMeta | None:
        from bcirl_cli.runs.transfer import find_transfer

        plan = self.plan(registry)
        return find_transfer(registry, reward_id=self.reward_id, env_id=plan.env_id, config=plan.config, seed=self.seed)

    def inputs(self, registry: Registry) -> tuple[str, ...]:
        """The artefacts the run reads: its reward, and the policy of a twin run it evaluates."""
        from bcirl_cli.runs.transfer import trained_twin

        twin = trained_twin(self.plan(registry), registry, self.seed)
        return (self.reward_id,) + (() if twin is None else (twin.id,))

    def run(self, registry: Registry, *, progress: Progress | None = None, demos_file: Path | None = None,
            resume: bool = False) -> ArtefactMeta:
        from bcirl_cli.runs.transfer import transfer

        return transfer(self.plan(registry), registry=registry, seed=self.seed, progress=progress,
                        resume=resume).meta


@dataclass(frozen=True)
class Step:
    """One run of a sweep or a reproduction: ``make`` builds its job from the ids of ``after``."""

    key: Hashable
    label: str
    steps: int  # env steps the run takes (for progress)
    make: Callable[[Mapping[Hashable, str]], Job]
    after: tuple[Hashable, ...] = ()


@dataclass
class RunEvent:
    """What a backend reports. ``event``: queued (Ray: every step, first) | start | progress | done |
    failed (Ray: the others go on)."""

    event: str
    key: Hashable
    label: str
    steps: int = 0  # this run's env steps so far
    total: int = 0  # this run's env steps in all
    stats: dict[str, float] = field(default_factory=dict)
    artefact_id: str | None = None
    reused: bool = False
    error: str = ""


@dataclass
class Finished:
    """A run that ended with an artefact: its id, and whether it was already registered."""

    artefact_id: str
    reused: bool


@dataclass(frozen=True)
class Packed:
    """An artefact as bytes, for another registry (``Registry.ingest``): what a worker sends back."""

    meta: ArtefactMeta
    files: dict[str, bytes]


def pack(registry: Registry, artefact_id: str) -> Packed:
    """The artefact's metadata and its files' bytes, each file checked against its sha256."""
    meta = registry.get(artefact_id)
    return Packed(meta, {name: registry.file(meta, name).read_bytes() for name in meta.files})


class RunsFailed(BcirlError):
    """Some runs raised; the others finished and are registered (rerunning resumes)."""

    exit_code = 1


Emit = Callable[[RunEvent], None]


def check_order(steps: Sequence[Step]) -> None:
    """Every step's ``after`` names an earlier step (a programming error otherwise)."""
    seen: set[Hashable] = set()
    for s in steps:
        missing = [a for a in s.after if a not in seen]
        assert not missing, f"step {s.key!r} runs after {missing!r}, which do not come before it"
        seen.add(s.key)


def by_depth(steps: Sequence[Step]) -> list[Step]:
    """``steps`` (in a valid order) reordered by how many steps each waits on in a chain: first
    those that wait on none, then those that wait on only these, and so on; stable otherwise."""
    depth: dict[Hashable, int] = {}
    for s in steps:
        depth[s.key] = 1 + max((depth[a] for a in s.after), default=-1)
    return sorted(steps, key=lambda s: depth[s.key])


def failure(failed: Mapping[Hashable, str], steps: Iterable[Step]) -> RunsFailed:
    labels = {s.key: s.label for s in steps}
    first = next(iter(failed))
    return RunsFailed(f"{len(failed)} run(s) failed; the finished ones are registered and a rerun resumes; "
                      f"first: {labels[first]}: {failed[first]}")


class SerialBackend:
    """Each run in this process, in order, straight into the registry (killed runs resume from
    their last checkpoint). With ``stack``, the runs that differ only in their seed and are
    ready together run side by side as one computation (``stacking.py``: the same bytes per
    run; a stack keeps no checkpoints)."""

    name = "serial"

    def __init__(self, *, stack: bool = False) -> None:
        self.stack = stack

    def __enter__(self) -> "SerialBackend":
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def run(self, steps: Sequence[Step], *, registry: Registry, emit: Emit | None = None) -> dict[Hashable, Finished]:
        check_order(steps)
        emit = emit or (lambda _ev: None)
        if self.stack:  # every run before the runs that need it, so that more seeds are ready together
            steps = by_depth(steps)
        done: dict[Hashable, Finished] = {}
        for i, s in enumerate(steps):
            if s.key in done:  # ran in an earlier step's stack
                continue
            job = s.make({k: done[k].artefact_id for k in s.after})
            meta = job.registered(registry)
            if meta is not None:
                done[s.key] = Finished(meta.id, True)
                emit(RunEvent("done", s.key, s.label, steps=s.steps, total=s.steps, artefact_id=meta.id, reused=True))
                continue
            group = [(s, job)] + (self._stackmates(job, steps[i + 1:], done, registry) if self.stack else [])
            for t, _ in group:
                emit(RunEvent("start", t.key, t.label, total=t.steps))

            def progress(_i: int, _n: int, steps: int, stats: dict[str, float], group=group) -> None:
                for t, _ in group:
                    emit(RunEvent("progress", t.key, t.label, steps=steps, total=t.steps, stats=dict(stats)))

            if len(group) == 1:
                metas = [job.run(registry, progress=progress, resume=True)]
            else:
                from bcirl_cli.runs.side_by_side import run_stack

                metas = run_stack([j for _, j in group], registry=registry, progress=progress)
            for (t, _), meta in zip(group, metas):
                done[t.key] = Finished(meta.id, False)
                emit(RunEvent("done", t.key, t.label, steps=t.steps, total=t.steps, artefact_id=meta.id, reused=False))
        return done

    @staticmethod
    def _stackmates(job: Job, later: Sequence[Step], done: Mapping[Hashable, Finished],
                    registry: Registry) -> list[tuple[Step, Job]]:
        """The later steps, ready now and not registered, whose jobs can share ``job``'s stack."""
        from bcirl_cli.runs.side_by_side import stack_key

        key = stack_key(job, registry)
        if key is None:
            return []
        mates, seeds = [], {job.seed}  # type: ignore[attr-defined]
        for t in later:
            if t.key in done or any(a not in done for a in t.after):
                continue
            other = t.make({k: done[k].artefact_id for k in t.after})
            if stack_key(other, registry) == key and other.seed not in seeds and other.registered(registry) is None:
                mates.append((t, other))
                seeds.add(other.seed)
        return mates


def make_backend(name: str, *, address: str | None = None, num_cpus: int | None = None, stack: bool = False) -> Any:
    """The backend called ``name``; BcirlError (before any run) when it cannot be had."""
    if name not in BACKENDS:
        raise BcirlError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}", field="backend")
    if name == "serial":
        if address is not None or num_cpus is not None:
            raise BcirlError("--address and --num-cpus go with the ray backend", field="backend")
        return SerialBackend(stack=stack)
    if stack:
        raise BcirlError("seeds side by side (--stack) run on the serial backend; a Ray task runs one seed",
                         field="stack")
    if num_cpus is not None and num_cpus < 1:
        raise BcirlError(f"must be at least 1, got {num_cpus}", field="num_cpus")
    if address is not None and num_cpus is not None:
        raise BcirlError("an existing cluster (--address) has the CPUs it has", field="num_cpus")
    try:
        import ray  # noqa: F401
    except ImportError:
        raise BcirlError("ray is not installed; install the extra: pip install 'bcirl[ray]'", field="backend") from None
    from bcirl_cli.runs.ray_backend import RayBackend

    return RayBackend(address=address, num_cpus=num_cpus)

"""Runs as values: jobs, the steps a backend schedules, and the events it reports.

A *job* is one run, described by value so it can be sent to another machine: a reward-learning
run (``LearnJob``) or a transfer (``TransferJob``). ``job.registered(registry)`` finds the artefact
an earlier run of it registered (so a killed sweep or reproduction resumes), and
``job.run(registry)`` runs it and registers what it makes. The backends schedule *steps*: a job
made once the steps it depends on (``after``) are registered (a transfer needs its reward's id).

The backends that execute them (``backends.py``: serial, side by side, Ray) import this module;
it imports none of them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Hashable, Iterable, Mapping, Protocol, Sequence

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.loop import Progress


class Job(Protocol):
    #: a file the run reads, by the path its lineage records (a worker gets a copy); None: none
    @property
    def demos_path(self) -> Path | None: ...

    @property
    def seed(self) -> int: ...

    def registered(self, registry: Registry) -> ArtefactMeta | None: ...

    def inputs(self, registry: Registry) -> tuple[str, ...]: ...

    def run(
        self,
        registry: Registry,
        *,
        progress: Progress | None = None,
        demos_file: Path | None = None,
        resume: bool = False,
    ) -> ArtefactMeta: ...


@dataclass(frozen=True)
class LearnJob:
    """A reward-learning run of a fully built config (``learn.prepare_learn`` checked it)."""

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

        hits = [
            m
            for m in registry.find(
                method_spec(self.method).produces, env=self.env_id, method=self.method, config=self.cfg, seed=self.seed
            )
            if m.demos_sha256 == self.demos_sha256 and m.info.get("backend", "torch") == self.backend
        ]
        return hits[-1] if hits else None

    def inputs(self, registry: Registry) -> tuple[str, ...]:
        return ()

    def plan(self, demos_file: Path | None = None) -> Any:
        """The run's ``LearnPlan``; ``demos_file``: a local copy of ``demos_path`` (on a worker),
        while the lineage names the original."""
        from bcirl_cli.runs import learn

        plan = learn.prepare_learn(
            env_id=self.env_id,
            method=self.method,
            demos_path=demos_file or self.demos_path,
            seed=self.seed,
            cfg=self.cfg,
            backend=self.backend,
        )
        if plan.demo_set.sha256 != self.demos_sha256:
            raise BcirlError(f"demos file {self.demos_path} changed since the run was planned", field="demos")
        return dataclasses.replace(plan, demos_path=self.demos_path)

    def run(
        self,
        registry: Registry,
        *,
        progress: Progress | None = None,
        demos_file: Path | None = None,
        resume: bool = False,
    ) -> ArtefactMeta:
        from bcirl_cli.runs import learn

        plan = self.plan(demos_file)
        return learn.learn_reward(plan, registry=registry, progress=progress, resume=resume).meta


@dataclass(frozen=True)
class TransferJob:
    """A transfer of a registered reward (or its policy), as ``transfer_plan.prepare_transfer`` takes it."""

    reward_id: str
    dist: str
    mode: str
    steps: int | None
    episodes: int
    eval_backend: str
    seed: int
    demos_path: None = None

    def plan(self, registry: Registry) -> Any:
        from bcirl_cli.runs.transfer_plan import prepare_transfer

        return prepare_transfer(
            registry=registry,
            reward_id=self.reward_id,
            dist=self.dist,
            mode=self.mode,
            steps=self.steps,
            episodes=self.episodes,
            eval_backend=self.eval_backend,
        )

    def registered(self, registry: Registry) -> ArtefactMeta | None:
        from bcirl_cli.runs.transfer import find_transfer

        plan = self.plan(registry)
        return find_transfer(registry, reward_id=self.reward_id, env_id=plan.env_id, config=plan.config, seed=self.seed)

    def inputs(self, registry: Registry) -> tuple[str, ...]:
        """The artefacts the run reads: its reward, and the policy of a twin run it evaluates."""
        from bcirl_cli.runs.transfer import trained_twin

        twin = trained_twin(self.plan(registry), registry, self.seed)
        return (self.reward_id,) + (() if twin is None else (twin.id,))

    def run(
        self,
        registry: Registry,
        *,
        progress: Progress | None = None,
        demos_file: Path | None = None,
        resume: bool = False,
    ) -> ArtefactMeta:
        from bcirl_cli.runs.transfer import transfer

        return transfer(self.plan(registry), registry=registry, seed=self.seed, progress=progress, resume=resume).meta


@dataclass(frozen=True)
class Step:
    """One run of a sweep or a reproduction: ``make`` builds its job from the ids of ``after``."""

    key: Hashable
    label: str
    steps: int  # env steps the run takes (for progress)
    make: Callable[[Mapping[Hashable, str]], Job]
    after: tuple[Hashable, ...] = ()


def ready(job: Job) -> Callable[[Mapping[Hashable, str]], Job]:
    """``Step.make`` of a job that needs no earlier run's id."""
    return lambda _ids: job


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
    return RunsFailed(
        f"{len(failed)} run(s) failed; the finished ones are registered and a rerun resumes; "
        f"first: {labels[first]}: {failed[first]}"
    )

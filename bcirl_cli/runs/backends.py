"""Where runs execute: one after another in this process (``SerialBackend``, optionally with runs
that differ only in their seed side by side, ``side_by_side.py``), or as Ray tasks
(``ray_backend.py``). Each takes the steps of ``jobs.py`` and returns what they registered.

The serial backend runs each job straight into the user's registry. The Ray backend runs each
job in a worker, into a temporary registry of the worker's own, and registers the files the
worker sends back (``Registry.ingest``): no shared filesystem is needed, and the registry holds
the same artefacts, byte for byte, as a serial run would make.
"""

from __future__ import annotations

from typing import Any, Hashable, Mapping, Sequence

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.jobs import Emit, Finished, Job, RunEvent, Step, by_depth, check_order

BACKENDS = ("serial", "ray")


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
            group = [(s, job)] + (self._stackmates(job, steps[i + 1 :], done, registry) if self.stack else [])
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
    def _stackmates(
        job: Job, later: Sequence[Step], done: Mapping[Hashable, Finished], registry: Registry
    ) -> list[tuple[Step, Job]]:
        """The later steps, ready now and not registered, whose jobs can share ``job``'s stack."""
        from bcirl_cli.runs.side_by_side import stack_key

        key = stack_key(job, registry)
        if key is None:
            return []
        mates, seeds = [], {job.seed}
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
        raise BcirlError(
            "seeds side by side (--stack) run on the serial backend; a Ray task runs one seed", field="stack"
        )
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

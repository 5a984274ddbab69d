"""The Ray backend: every run is a Ray task, on a local Ray (started here) or an existing cluster.

A task gets its job, the artefacts it reads and the demo file's bytes; it trains into a temporary
registry of its own and returns the new artefact as bytes (``backends.Packed``), which the driver
registers in the user's registry. So workers need bcirl installed, not a shared filesystem.
Workers report progress to a small actor that the driver polls while it waits for results.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any, Hashable, Sequence

import ray

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.jobs import Emit, Finished, Job, Packed, RunEvent, Step, check_order, failure, pack

#: seconds between a worker's progress reports, and between the driver's looks at them
REPORT_EVERY = 0.5


class ProgressBoard:
    """A Ray actor: the latest (env steps, stats) each running task reported, taken by the driver."""

    def __init__(self) -> None:
        self.latest: dict[int, tuple[int, dict[str, float]]] = {}

    def report(self, index: int, steps: int, stats: dict[str, float]) -> None:
        self.latest[index] = (steps, stats)

    def take(self) -> dict[int, tuple[int, dict[str, float]]]:
        latest, self.latest = self.latest, {}
        return latest


def run_in_worker(job: Job, inputs: Sequence[Packed], demos: bytes | None, board: Any, index: int) -> Packed:
    """One run on a worker: into a registry of its own (``inputs`` ingested under their ids)."""
    from bcirl_cli.runs import checks

    checks.set_determinism()  # one torch thread, as in a serial run: the same bytes
    folder = Path(tempfile.mkdtemp(prefix="bcirl-worker-"))
    board.report.remote(index, 0, {})  # running
    last = [time.monotonic()]

    def progress(_i: int, _n: int, steps: int, stats: dict[str, float]) -> None:
        if time.monotonic() - last[0] >= REPORT_EVERY:
            last[0] = time.monotonic()
            board.report.remote(index, steps, {k: float(v) for k, v in stats.items()})

    try:
        demos_file = None
        if demos is not None:
            demos_file = folder / "demos.h5"
            demos_file.write_bytes(demos)
        with Registry(folder / "registry") as registry:
            for p in inputs:
                registry.ingest(p.meta, p.files, keep_id=True)  # lineage names the driver's ids
            meta = job.run(registry, progress=progress, demos_file=demos_file)
            return pack(registry, meta.id)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


class RayBackend:
    """Runs on Ray: ``address`` of an existing cluster, else a local Ray of ``num_cpus`` CPUs
    (default: the machine's). Use as a context manager to start Ray once for several runs."""

    name = "ray"

    def __init__(self, *, address: str | None = None, num_cpus: int | None = None) -> None:
        self.address, self.num_cpus = address, num_cpus
        self._started = False

    def __enter__(self) -> "RayBackend":
        if self.address is not None:
            _check_reachable(self.address)
        if ray.is_initialized():  # a session the caller started (a test module's, a notebook's)
            return self
        try:
            # "local": a new Ray of our own, never one that RAY_ADDRESS or an earlier `ray start` left
            ray.init(
                address=self.address or "local",
                num_cpus=None if self.address else self.num_cpus or os.cpu_count(),
                include_dashboard=False,
                log_to_driver=False,
                logging_level=logging.ERROR,
            )
        except (ConnectionError, RuntimeError, ValueError) as e:
            where = f"cluster at {self.address}" if self.address else "a local Ray"
            raise BcirlError(
                f"cannot start or reach {where}: {str(e).splitlines()[0]}",
                field="address" if self.address else "backend",
            ) from None
        self._started = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._started:
            ray.shutdown()
            self._started = False

    def run(self, steps: Sequence[Step], *, registry: Registry, emit: Emit | None = None) -> dict[Hashable, Finished]:
        check_order(steps)
        with self:
            return _schedule(steps, registry=registry, emit=emit or (lambda _ev: None))


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """A HOST:PORT cluster address answers a TCP connection (ray.init would retry for minutes)."""
    import socket

    host, sep, port = address.rpartition(":")
    if "://" in address or not sep or not port.isdigit():
        return  # ray://..., auto: left to Ray
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as e:
        raise BcirlError(f"no Ray cluster answers at {address}: {e.strerror or e}", field="address") from None


def _schedule(steps: Sequence[Step], *, registry: Registry, emit: Emit) -> dict[Hashable, Finished]:
    """Submit each step once those it needs are registered; register results as they come."""
    task = ray.remote(num_cpus=1, max_retries=0)(run_in_worker)
    # an actor handle (Any: ray's stubs type the handle's methods as the class's plain functions)
    board: Any = ray.remote(num_cpus=0)(ProgressBoard).remote()
    by_index = dict(enumerate(steps))
    done: dict[Hashable, Finished] = {}
    failed: dict[Hashable, str] = {}
    running: dict[Any, int] = {}  # ObjectRef -> index of its step
    started: set[int] = set()
    demos_refs: dict[Path, Any] = {}
    waiting = list(by_index)
    for s in steps:
        emit(RunEvent("queued", s.key, s.label, total=s.steps))

    def submit_ready() -> None:
        while True:
            ready = [i for i in waiting if all(a in done or a in failed for a in by_index[i].after)]
            if not ready:
                return
            for i in ready:
                waiting.remove(i)
                s = by_index[i]
                if any(a in failed for a in s.after):
                    failed[s.key] = "a run it needs failed"
                    emit(RunEvent("failed", s.key, s.label, total=s.steps, error=failed[s.key]))
                    continue
                job = s.make({k: done[k].artefact_id for k in s.after})
                meta = job.registered(registry)
                if meta is not None:
                    done[s.key] = Finished(meta.id, True)
                    emit(
                        RunEvent("done", s.key, s.label, steps=s.steps, total=s.steps, artefact_id=meta.id, reused=True)
                    )
                    continue
                demos = None
                if job.demos_path is not None:
                    if job.demos_path not in demos_refs:  # one copy in the object store for all runs
                        demos_refs[job.demos_path] = ray.put(Path(job.demos_path).read_bytes())
                    demos = demos_refs[job.demos_path]
                inputs = [pack(registry, aid) for aid in job.inputs(registry)]
                running[task.remote(job, inputs, demos, board, i)] = i

    try:
        submit_ready()
        while running:
            finished, _ = ray.wait(list(running), num_returns=1, timeout=REPORT_EVERY)
            for i, (n, stats) in ray.get(board.take.remote()).items():
                s = by_index[i]
                if i not in running.values() or s.key in done:
                    continue  # a late report of a finished run
                if i not in started:
                    started.add(i)
                    emit(RunEvent("start", s.key, s.label, total=s.steps))
                emit(RunEvent("progress", s.key, s.label, steps=n, total=s.steps, stats=stats))
            for ref in finished:
                s = by_index[running.pop(ref)]
                try:
                    packed: Packed = ray.get(ref)
                except ray.exceptions.RayError as e:
                    cause = getattr(e, "cause", None) or e
                    failed[s.key] = (str(cause).strip().splitlines() or [type(cause).__name__])[-1]
                    emit(RunEvent("failed", s.key, s.label, total=s.steps, error=failed[s.key]))
                    continue
                meta = registry.ingest(packed.meta, packed.files)
                done[s.key] = Finished(meta.id, False)
                emit(RunEvent("done", s.key, s.label, steps=s.steps, total=s.steps, artefact_id=meta.id))
            submit_ready()
    finally:
        for ref in running:  # interrupted: nothing half-registered; finished runs stay registered
            ray.cancel(ref, force=True)
        ray.kill(board)
    if failed:
        raise failure(failed, steps)
    return done

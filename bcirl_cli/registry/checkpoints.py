"""Training checkpoints on disk: one folder per run, so concurrent runs never share a file.

    <registry>/checkpoints/<key>/<run-uuid>/latest.pt   the last snapshot (``rl.resume``)
    <registry>/checkpoints/<key>/<run-uuid>/lock        flock'ed by the live run that owns it

``key`` names what determines the result (env, backend, method, seed, config hash, demos hash), so
only a run that would compute the same thing may continue a checkpoint. A run takes a new folder,
or with ``resume`` the folder of a dead run with the same key (its lock is free) and its last
snapshot. The folder is deleted once the result is registered: checkpoints are not artefacts. A
run that ends otherwise removes its lock, and its folder too when it holds no snapshot; a
SIGKILLed run's snapshot-less folder goes at the next run of its key.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import time
import uuid
from pathlib import Path
from typing import Any

import torch

from bcirl_cli.errors import BcirlError
from bcirl_cli.faults import fault_point
from bcirl_cli.rl.resume import Checkpoint, Snapshot

LATEST = "latest.pt"
LOCK = "lock"
#: a checkpoint at least this often (``rl.resume.Checkpoint.seconds``) where a run sets none
SECONDS = 60.0
#: a folder without a snapshot whose lock is free is a dead run's once it is this old
_STALE_SECONDS = 10.0


class RunCheckpoints:
    """The checkpoint folder of one live run (see the module docstring)."""

    def __init__(self, folder: Path, fd: int, key: str, before: list[float] | None = None) -> None:
        self.folder, self.key = folder, key
        self._fd: int | None = fd
        #: wall seconds of the killed runs this one continues, each up to its snapshot
        self.before: list[float] = list(before or [])
        self.started = time.perf_counter()

    def wall_parts(self, seconds: float | None = None) -> list[float]:
        """The wall seconds of every part of the run: the killed ones', then this one's so far
        (or ``seconds``); their sum is what the result took, counting no redone work."""
        return [*self.before, time.perf_counter() - self.started if seconds is None else seconds]

    @staticmethod
    def _lock(folder: Path) -> int | None:
        """Our lock on ``folder``, or None when a live run holds it. A run removes its lock file as
        it ends, so a lock taken on a file that was removed meanwhile is no lock: try again."""
        for _ in range(3):
            fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                return None
            try:
                if os.stat(folder / LOCK).st_ino == os.fstat(fd).st_ino:
                    return fd
            except FileNotFoundError:
                pass
            os.close(fd)
        return None

    @classmethod
    def _sweep(cls, parent: Path) -> None:
        """Remove the folders of dead runs that left no snapshot (a SIGKILL before the first)."""
        for folder in parent.iterdir():
            try:  # a young folder may be a starting run's, between its mkdir and its lock
                if (folder / LATEST).exists() or time.time() - folder.stat().st_mtime < _STALE_SECONDS:
                    continue
            except OSError:
                continue
            fd = cls._lock(folder)
            if fd is not None:
                (folder / LOCK).unlink(missing_ok=True)
                shutil.rmtree(folder, ignore_errors=True)
                os.close(fd)

    @classmethod
    def open(cls, base: Path, key: str, *, resume: bool) -> tuple["RunCheckpoints", Snapshot | None]:
        """A folder for this run and, with ``resume``, the snapshot of a dead run to continue."""
        parent = base / key
        try:
            parent.mkdir(parents=True, exist_ok=True)
            cls._sweep(parent)
            if resume:
                for folder, saved in cls._dead_runs(parent, key):
                    fd = cls._lock(folder)
                    if fd is not None:
                        return cls(folder, fd, key, saved.get("wall_parts")), saved["loop"]
            folder = parent / uuid.uuid4().hex
            folder.mkdir()
            fd = cls._lock(folder)
        except OSError as e:
            raise BcirlError(f"checkpoint folder {parent} is not writable: {e}") from None
        assert fd is not None
        return cls(folder, fd, key), None

    @staticmethod
    def _dead_runs(parent: Path, key: str) -> list[tuple[Path, dict[str, Any]]]:
        """Readable snapshot files of this key (``write``'s dicts), the furthest first."""
        found = []
        for latest in parent.glob(f"*/{LATEST}"):
            try:
                state = torch.load(latest, weights_only=True)
            except Exception:  # noqa: BLE001 - a torn or foreign file is just not resumable
                continue
            if isinstance(state, dict) and state.get("key") == key:
                found.append((int(state["iteration"]), latest.parent, state))
        return [(f, s) for _, f, s in sorted(found, key=lambda x: -x[0])]

    @staticmethod
    def pending(base: Path, key: str) -> int | None:
        """The iteration of the furthest snapshot a killed run of ``key`` left, if any."""
        found = RunCheckpoints.furthest(base, key)
        return None if found is None else found[0]

    @staticmethod
    def furthest(base: Path, key: str) -> tuple[int, Path] | None:
        """(iteration, file) of the snapshot a ``resume`` of ``key`` would continue, if any."""
        parent = base / key
        runs = RunCheckpoints._dead_runs(parent, key) if parent.is_dir() else []
        return (int(runs[0][1]["iteration"]), runs[0][0] / LATEST) if runs else None

    def checkpoint(self, every: int, state: Snapshot | None, *, seconds: float | None = SECONDS) -> Checkpoint:
        return Checkpoint(every=every, sink=self.write, state=state, seconds=seconds)

    def write(self, snap: Snapshot) -> None:
        tmp = self.folder / f"{LATEST}.tmp"
        saved = {"key": self.key, "iteration": snap["iteration"], "loop": snap, "wall_parts": self.wall_parts()}
        torch.save(saved, tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / LATEST)
        fault_point("checkpoint-written")

    def finish(self) -> None:
        """The result is registered: the checkpoints are no longer needed."""
        shutil.rmtree(self.folder, ignore_errors=True)
        self.release()
        try:
            self.folder.parent.rmdir()  # only when no other run of this key has a folder
        except OSError:
            pass

    def release(self) -> None:
        """The run ended before its result was registered: its snapshot stays for a resume, its
        lock goes (and the whole folder, when there is no snapshot to resume)."""
        if self._fd is None:
            return
        if (self.folder / LATEST).exists():
            (self.folder / LOCK).unlink(missing_ok=True)  # while held: a taker checks the inode
        else:
            shutil.rmtree(self.folder, ignore_errors=True)
            try:
                self.folder.parent.rmdir()
            except OSError:
                pass
        os.close(self._fd)
        self._fd = None


def run_key(*, env: str, backend: str, method: str, seed: int, config_hash: str, demos_sha256: str | None) -> str:
    return f"{env}-{backend}-{method}-s{seed}-{config_hash[:12]}-{(demos_sha256 or 'none')[:12]}"

"""Training checkpoints on disk: one folder per run, so concurrent runs never share a file.

    <registry>/checkpoints/<key>/<run-uuid>/latest.pt   the last snapshot (``rl.resume``)
    <registry>/checkpoints/<key>/<run-uuid>/lock        flock'ed by the live run that owns it
    <registry>/checkpoints/<key>/<run-uuid>/registered.json  the id and time its result was given

``registered.json`` is written inside the registration's transaction, before the artefact's folder
takes its id: a run killed at any later step (rename, insert, COMMIT, the folder's deletion) is
found registered by ``settle`` (its folder adopted if need be) and never trained again.

``key`` names what determines the result (env, backend, method, seed, config hash, demos hash), so
only a run that would compute the same thing may continue a checkpoint. A run takes a new folder,
or with ``resume`` the folder of a dead run with the same key (its lock is free) and its last
snapshot. The folder is deleted once the result is registered: checkpoints are not artefacts.
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path

import torch

from bcirl_cli.errors import BcirlError
from bcirl_cli.faults import fault_point
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.rl.resume import Checkpoint, Snapshot

LATEST = "latest.pt"
LOCK = "lock"
REGISTERED = "registered.json"


class RunCheckpoints:
    """The checkpoint folder of one live run (see the module docstring)."""

    def __init__(self, folder: Path, fd: int, key: str) -> None:
        self.folder, self.key = folder, key
        self._fd: int | None = fd

    @staticmethod
    def _lock(folder: Path) -> int | None:
        fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        return fd

    @classmethod
    def open(cls, base: Path, key: str, *, resume: bool) -> tuple["RunCheckpoints", Snapshot | None]:
        """A folder for this run and, with ``resume``, the snapshot of a dead run to continue."""
        parent = base / key
        try:
            parent.mkdir(parents=True, exist_ok=True)
            if resume:
                for folder, state in cls._dead_runs(parent, key):
                    fd = cls._lock(folder)
                    if fd is not None:
                        return cls(folder, fd, key), state
            folder = parent / uuid.uuid4().hex
            folder.mkdir()
            fd = cls._lock(folder)
        except OSError as e:
            raise BcirlError(f"checkpoint folder {parent} is not writable: {e}") from None
        assert fd is not None
        return cls(folder, fd, key), None

    @staticmethod
    def _dead_runs(parent: Path, key: str) -> list[tuple[Path, Snapshot]]:
        """Readable snapshots of this key, the furthest first."""
        found = []
        for latest in parent.glob(f"*/{LATEST}"):
            try:
                state = torch.load(latest, weights_only=True)
            except Exception:  # noqa: BLE001 - a torn or foreign file is just not resumable
                continue
            if isinstance(state, dict) and state.get("key") == key:
                found.append((int(state["iteration"]), latest.parent, state["loop"]))
        return [(f, s) for _, f, s in sorted(found, key=lambda x: -x[0])]

    @classmethod
    def settle(cls, base: Path, key: str, registered: Callable[[str, str], ArtefactMeta | None]) -> list[ArtefactMeta]:
        """The artefacts dead runs of ``key`` registered before they were killed (``registered``
        tells, from the id and creation time each claimed); their folders are deleted. A claim
        the registry does not hold (killed before the artefact's folder took the id) is dropped,
        and that run's snapshots stay resumable."""
        parent = base / key
        found: list[ArtefactMeta] = []
        for marker in sorted(parent.glob(f"*/{REGISTERED}")) if parent.is_dir() else []:
            fd = cls._lock(marker.parent)
            if fd is None:  # a live run, registering now
                continue
            try:
                try:
                    claim = json.loads(marker.read_text())
                    meta = registered(str(claim["id"]), str(claim["created_at"]))
                except (OSError, ValueError, KeyError, TypeError):
                    meta = None
                if meta is None:
                    marker.unlink(missing_ok=True)
                    continue
                found.append(meta)
                shutil.rmtree(marker.parent, ignore_errors=True)
            finally:
                os.close(fd)
        try:
            parent.rmdir()
        except OSError:
            pass
        return found

    def claim(self, meta: ArtefactMeta) -> None:
        """Inside the registration's transaction: this run's result takes ``meta.id``."""
        tmp = self.folder / f"{REGISTERED}.tmp"
        with open(tmp, "w") as f:
            json.dump({"id": meta.id, "created_at": meta.created_at}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / REGISTERED)
        fault_point("checkpoint-claimed")

    @staticmethod
    def pending(base: Path, key: str) -> int | None:
        """The iteration of the furthest snapshot a killed run of ``key`` left, if any."""
        parent = base / key
        if not parent.is_dir():
            return None
        runs = RunCheckpoints._dead_runs(parent, key)
        return int(runs[0][1]["iteration"]) if runs else None

    def checkpoint(self, every: int, state: Snapshot | None) -> Checkpoint:
        return Checkpoint(every=every, sink=self.write, state=state)

    def write(self, snap: Snapshot) -> None:
        tmp = self.folder / f"{LATEST}.tmp"
        torch.save({"key": self.key, "iteration": snap["iteration"], "loop": snap}, tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / LATEST)
        fault_point("checkpoint-written")

    def finish(self) -> None:
        """The result is registered: the checkpoints are no longer needed."""
        self.release()
        shutil.rmtree(self.folder, ignore_errors=True)
        try:
            self.folder.parent.rmdir()  # only when no other run of this key has a folder
        except OSError:
            pass

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def run_key(*, env: str, backend: str, method: str, seed: int, config_hash: str, demos_sha256: str | None) -> str:
    return f"{env}-{backend}-{method}-s{seed}-{config_hash[:12]}-{(demos_sha256 or 'none')[:12]}"

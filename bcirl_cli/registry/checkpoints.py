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
snapshot. The folder is deleted once the result is registered: checkpoints are not artefacts. A
run that ends otherwise removes its lock, and its folder too when it holds no snapshot; a
SIGKILLed run's snapshot-less folder goes at the next run of its key.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import shutil
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from bcirl_cli.errors import BcirlError
from bcirl_cli.faults import fault_point
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.rl.resume import Checkpoint, Snapshot

LATEST = "latest.pt"
LOCK = "lock"
#: a checkpoint at least this often (``rl.resume.Checkpoint.seconds``) where a run sets none
SECONDS = 60.0
#: a folder without a snapshot whose lock is free is a dead run's once it is this old
_STALE_SECONDS = 10.0
MAGIC = b"bcirl-checkpoint sha256="
REGISTERED = "registered.json"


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
    def _dead_runs(parent: Path, key: str, *, strict: bool = True) -> list[tuple[Path, dict[str, Any]]]:
        """Snapshot files of this key (``write``'s dicts), the furthest first. A damaged one (its
        sha256 does not match, it is cut short, or it is of another run) is a one-line BcirlError
        naming it (``strict``: a resume never continues, nor silently skips, a damaged snapshot),
        else left out."""
        found = []
        for latest in parent.glob(f"*/{LATEST}"):
            try:
                state = read_snapshot(latest, key)
            except BcirlError:
                if strict:
                    raise
                continue
            found.append((int(state["iteration"]), latest.parent, state))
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
    def pending(base: Path, key: str, *, strict: bool = False) -> int | None:
        """The iteration of the furthest snapshot a killed run of ``key`` left, if any (``strict``:
        a damaged one is a BcirlError naming it)."""
        found = RunCheckpoints.furthest(base, key, strict=strict)
        return None if found is None else found[0]

    @staticmethod
    def furthest(base: Path, key: str, *, strict: bool = False) -> tuple[int, Path] | None:
        """(iteration, file) of the snapshot a ``resume`` of ``key`` would continue, if any."""
        parent = base / key
        runs = RunCheckpoints._dead_runs(parent, key, strict=strict) if parent.is_dir() else []
        return (int(runs[0][1]["iteration"]), runs[0][0] / LATEST) if runs else None

    @classmethod
    def stale(cls, base: Path) -> list[Path]:
        """Checkpoint folders of dead runs that hold no snapshot (killed before their first, or
        left by a failed one): nothing to resume, safe to delete."""
        found = []
        for folder in sorted(base.glob("*/*")) if base.is_dir() else []:
            if not folder.is_dir() or (folder / LATEST).exists() or (folder / REGISTERED).exists():
                continue
            fd = cls._lock(folder) if (folder / LOCK).exists() else None
            if (folder / LOCK).exists() and fd is None:  # its run is alive
                continue
            if fd is not None:
                os.close(fd)
            found.append(folder)
        return found

    def checkpoint(self, every: int, state: Snapshot | None, *, seconds: float | None = SECONDS) -> Checkpoint:
        return Checkpoint(every=every, sink=self.write, state=state, seconds=seconds)

    def write(self, snap: Snapshot) -> None:
        tmp = self.folder / f"{LATEST}.tmp"
        saved = {"key": self.key, "iteration": snap["iteration"], "loop": snap, "wall_parts": self.wall_parts()}
        buf = io.BytesIO()
        torch.save(saved, buf)
        body = buf.getvalue()
        try:
            with open(tmp, "wb") as f:  # its own sha256 first: a flipped byte or a cut is seen on reading
                f.write(MAGIC + hashlib.sha256(body).hexdigest().encode() + b"\n" + body)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.folder / LATEST)
        except OSError as e:  # a full disk: the last whole checkpoint stays, this one goes
            with contextlib.suppress(OSError):
                tmp.unlink()
            kept = "the one before it is kept to resume from" if (self.folder / LATEST).exists() else "none is on disk"
            raise BcirlError(
                f"checkpoint {tmp}: {e.strerror or e} (iteration {snap['iteration']}); the run stopped and "
                f"nothing was registered; {kept}"
            ) from None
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


def read_snapshot(path: Path, key: str) -> dict:
    """A checkpoint file checked against the sha256 it carries and the run it belongs to."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise BcirlError(
            f"checkpoint {path} cannot be read ({e.strerror or e}); {_FRESH.format(path.parent)}"
        ) from None
    head, body = data[: len(MAGIC) + 65], data[len(MAGIC) + 65 :]
    if not head.startswith(MAGIC) or not head.endswith(b"\n"):
        why = "it is not a bcirl checkpoint with a sha256 (cut short, or from an older version)"
    elif hashlib.sha256(body).hexdigest().encode() != head[len(MAGIC) : -1]:
        why = "it is damaged (sha256 mismatch)"
    else:
        try:
            state = torch.load(io.BytesIO(body), weights_only=True)
        except Exception as e:  # noqa: BLE001 - its hash matched: written so by a broken run
            why = f"it does not load ({type(e).__name__})"
        else:
            if isinstance(state, dict) and state.get("key") == key and "iteration" in state:
                return state
            why = "it belongs to another run"
    raise BcirlError(f"checkpoint {path}: {why}; nothing was run: {_FRESH.format(path.parent)}")


_FRESH = "delete {} to run from the start"


def run_key(*, env: str, backend: str, method: str, seed: int, config_hash: str, demos_sha256: str | None) -> str:
    return f"{env}-{backend}-{method}-s{seed}-{config_hash[:12]}-{(demos_sha256 or 'none')[:12]}"

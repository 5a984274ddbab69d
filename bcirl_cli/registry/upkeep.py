"""The registry's upkeep: removing artefacts, copying them out, checking every file against the
index, and recovering from a kill (adopting a complete folder without a row, finishing a removal).

A mixin of ``bcirl_cli.registry.core.Registry``, whose transactions and reads it uses; the guarantees
it keeps are listed there.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import uuid
from contextlib import AbstractContextManager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bcirl_cli.errors import BcirlError
from bcirl_cli.faults import fault_point
from bcirl_cli.registry.artefacts import (
    META_FILE,
    REMOVAL_COMMITTED,
    REMOVAL_PENDING,
    REWARD_PT2,
    ArtefactMeta,
    Problem,
    fsync,
    id_number,
    parse_id,
    sha256_file,
)
from bcirl_cli.registry.index import DB_FILE, artefact_folders, check_folder, index_row, owner_alive, sqlite_errors

log = logging.getLogger("bcirl.registry")


class Upkeep:
    """Removal, export, verification and recovery over a ``Registry``'s index and folders."""

    root: Path
    db: Any

    if TYPE_CHECKING:  # what it uses of Registry (core.py) and its Reading mixin, for the type checker

        def _transaction(self) -> AbstractContextManager[None]: ...
        def _row(self, artefact_id: str) -> dict[str, Any] | None: ...
        def _require_row(self, artefact_id: str) -> dict[str, Any]: ...
        def get(self, artefact_id: str) -> ArtefactMeta: ...
        def path(self, artefact_id: str, name: str, *, verify: bool = True) -> Path: ...
        def children(self, artefact_id: str) -> list[str]: ...

    def _adopt_orphans(self) -> tuple[list[str], list[Problem]]:
        """Inside a write transaction: index every complete, verified artefact folder without a row
        (a registration killed between its rename and its COMMIT), finish interrupted removals, and
        return the adopted ids and a problem for each id folder that is not a complete artefact."""
        adopted, problems = [], []
        for folder in artefact_folders(self.root):
            aid = folder.name
            if self._row(aid) is not None:
                (self.root / f".removing-{aid}").unlink(missing_ok=True)  # a removal that rolled back
                continue
            if (self.root / f".removing-{aid}").exists():  # its row was deleted: finish the removal
                self._trash(aid, folder)
                continue
            meta, why = check_folder(self.root, aid)
            if meta is None:
                problems.append(
                    Problem(
                        severity="error",
                        id=aid,
                        message=(f"folder {folder} has no index row and is not a complete artefact: {why}"),
                    )
                )
                continue
            if not self._unallocated(aid):  # not a killed registration's: verify reports it, nobody adopts it
                continue
            num = id_number(aid)
            self.db["artefacts"].insert(index_row(meta, sha256_file(folder / META_FILE)))
            last = list(self.db["counters"].rows_where("kind = ?", [meta.kind]))
            self.db["counters"].upsert({"kind": meta.kind, "last": max(num, last[0]["last"] if last else 0)}, pk="kind")
            adopted.append(aid)
            log.warning("adopted %s: a complete artefact whose registration was interrupted", aid)
        for marker in self.root.glob(".removing-*"):  # a removal killed after its folder went
            if not (self.root / marker.name.removeprefix(".removing-")).exists():
                marker.unlink(missing_ok=True)
        return adopted, problems

    def _unallocated(self, aid: str) -> bool:
        """Whether ``aid``'s folder may be adopted: not one ``reindex`` refused (``.refused-<id>``:
        its meta.json is not the one the old index registered)."""
        return not (self.root / f".refused-{aid}").exists()

    def _mark_removal(self, aid: str, state: bytes) -> None:
        """``.removing-<id>`` says ``pending`` (written inside the removal's transaction: the index
        row decides) or ``committed`` (after its COMMIT: the removal happened, whatever the index).
        ``reindex``, which replaces the index, reads it so a rolled-back removal is never a deletion."""
        marker = self.root / f".removing-{aid}"
        tmp = self.root / f".removing-{aid}.tmp"
        with open(tmp, "wb") as f:
            f.write(state)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, marker)
        fsync(self.root)

    def _trash(self, aid: str, folder: Path) -> None:
        trash = self.root / f".trash-{aid}-{uuid.uuid4().hex}"
        try:
            os.rename(folder, trash)
        except OSError as e:  # the index no longer lists it; verify reports the leftover folder
            log.warning("removed %s from the index but could not move %s away: %s", aid, folder, e)
            return
        fault_point("remove-trashed")
        (self.root / f".removing-{aid}").unlink(missing_ok=True)
        shutil.rmtree(trash, ignore_errors=True)

    @sqlite_errors
    def registered_as(self, artefact_id: str, created_at: str) -> ArtefactMeta | None:
        """The artefact a registration that claimed ``artefact_id`` at ``created_at`` made, if it
        holds that id now; a complete folder it left without a row is adopted first."""
        if parse_id(artefact_id) is None:
            return None
        if self._row(artefact_id) is None and (self.root / artefact_id).is_dir():
            with self._transaction():
                self._adopt_orphans()
        if self._row(artefact_id) is None:
            return None
        meta = self.get(artefact_id)
        return meta if meta.created_at == created_at else None

    @sqlite_errors
    def remove(self, artefact_id: str, *, force: bool = False) -> list[str]:
        """Delete an artefact; refuses one that has children unless ``force``. Returns the children.

        A marker ``.removing-<id>`` (``pending``) is written before the row goes and turned
        ``committed`` after the COMMIT, so a kill after the COMMIT leaves a folder that is finished
        off (not re-adopted) by the next write, and a kill before it leaves the artefact as it was."""
        if ":" in artefact_id and parse_id(artefact_id.rpartition(":")[2]) is not None:
            raise BcirlError(f"{artefact_id} is a shipped artefact and read-only; nothing was changed")
        marker = self.root / f".removing-{artefact_id}"
        with self._transaction():
            row = self._require_row(artefact_id)
            kids = self.children(artefact_id)
            if kids and not force:
                raise BcirlError(f"{artefact_id} has children {', '.join(kids)}; remove them first or use --force")
            self._mark_removal(artefact_id, REMOVAL_PENDING)
            fault_point("remove-marked")
            self.db["artefacts"].delete(artefact_id)
        fault_point("remove-committed")
        self._mark_removal(artefact_id, REMOVAL_COMMITTED)
        folder = self.root / row["path"]  # the row is gone: the folder is now just garbage
        if folder.exists():
            self._trash(artefact_id, folder)
        marker.unlink(missing_ok=True)
        return kids

    def export(self, artefact_id: str, dest: str | Path) -> Path:
        """Copy the artefact's folder to ``dest`` (into it, if it is a folder), or its reward.pt2
        when ``dest`` ends with ``.pt2``. Verifies every file copied. Returns the path written."""
        dest = Path(dest)
        meta = self.get(artefact_id)
        if dest.suffix == ".pt2":
            if meta.kind != "reward":
                raise BcirlError(f"artefact {artefact_id} is a {meta.kind}; only rewards have a {REWARD_PT2}")
            sources = {dest.name: self.path(artefact_id, REWARD_PT2)}
            target = dest
        else:
            target = dest / artefact_id if dest.is_dir() else dest
            sources = {name: self.path(artefact_id, name) for name in meta.files}
            sources[META_FILE] = self.root / artefact_id / META_FILE
        if target.exists():
            raise BcirlError(f"export: {target} already exists")
        if not target.parent.is_dir():
            raise BcirlError(f"export: folder {target.parent} does not exist")
        tmp = target.parent / f".tmp-export-{uuid.uuid4().hex}"
        try:
            if dest.suffix == ".pt2":
                shutil.copyfile(sources[dest.name], tmp)
            else:
                for name, src in sources.items():
                    (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(src, tmp / name)
            os.rename(tmp, target)
        except OSError as e:
            raise BcirlError(f"export: cannot write {target}: {e.strerror or e}") from None
        finally:
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
            elif tmp.exists():
                tmp.unlink()
        return target

    # -- checking ---------------------------------------------------------------------------
    @sqlite_errors
    def verify(self, *, clean: bool = False) -> list[Problem]:
        """Re-hash every file of every artefact; report damaged or missing files, rows without
        folders, folders without rows and abandoned temporary folders. With ``clean``: adopt the
        complete folders without rows, delete incomplete ones and the abandoned temporary folders."""
        problems: list[Problem] = []
        damage = [str(r[0]) for r in self.db.execute("PRAGMA integrity_check").fetchall()]
        if damage != ["ok"]:  # reported before anything else is read or cleaned
            return [
                Problem(
                    severity="error",
                    file=DB_FILE,
                    message=(
                        f"the index is damaged (integrity_check: {'; '.join(damage[:2])}); nothing was cleaned: "
                        f"rebuild it from the artefacts with `bcirl --registry {self.root} rewards reindex`"
                    ),
                )
            ]
        if clean:
            with self._transaction():
                adopted, broken = self._adopt_orphans()
                for p in broken:
                    self._trash(p.id or "", self.root / (p.id or ""))
            problems += [
                Problem(severity="warning", id=a, message="complete artefact without an index row: adopted")
                for a in adopted
            ]
            problems += [
                Problem(severity="warning", id=p.id, message=p.message.split(": ", 1)[-1] + "; deleted") for p in broken
            ]
        rows = {r["id"]: r for r in self.db["artefacts"].rows_where(order_by="kind, num")}
        for aid in rows:
            try:
                meta = self.get(aid)
            except BcirlError as e:
                problems.append(Problem(severity="error", id=aid, message=str(e)))
                continue
            folder = self.root / aid
            for name, sha in meta.files.items():
                p = folder / name
                if not p.is_file():
                    problems.append(Problem(severity="error", id=aid, file=name, message="file is missing"))
                elif sha256_file(p) != sha:
                    problems.append(
                        Problem(severity="error", id=aid, file=name, message="file is damaged (sha256 mismatch)")
                    )
            for p in sorted(folder.rglob("*")):
                name = p.relative_to(folder).as_posix()
                if p.is_file() and name != META_FILE and name not in meta.files:
                    problems.append(
                        Problem(severity="warning", id=aid, file=name, message="file is not listed in meta.json")
                    )
            if meta.parent and meta.parent not in rows and ":" not in meta.parent:  # reach:r1 is a shipped one
                problems.append(
                    Problem(severity="warning", id=aid, message=f"parent {meta.parent} is no longer registered")
                )
        for entry in sorted(self.root.iterdir()):
            if parse_id(entry.name) and entry.is_dir() and entry.name not in rows:
                if (self.root / f".removing-{entry.name}").exists():
                    problems.append(
                        Problem(
                            severity="warning",
                            id=entry.name,
                            message=("left by an interrupted removal; `rewards verify --clean` finishes it"),
                        )
                    )
                    continue
                adoptable, why = check_folder(self.root, entry.name)
                if adoptable is not None and not self._unallocated(entry.name):
                    problems.append(
                        Problem(
                            severity="error",
                            id=entry.name,
                            message="folder without an index row whose id the index had given (`rewards reindex` "
                            "refused it: its meta.json is not the one registered); kept, never adopted: check it",
                        )
                    )
                    continue
                problems.append(
                    Problem(
                        severity="warning",
                        id=entry.name,
                        message=(
                            "complete artefact without an index row (an interrupted registration); "
                            "`rewards verify --clean` adopts it"
                            if adoptable is not None
                            else f"folder without an index row that is not a complete artefact ({why}); "
                            "`rewards verify --clean` deletes it"
                        ),
                    )
                )
            elif entry.name.startswith(f".{DB_FILE}.reindex-"):  # a killed reindex's half-built index
                if clean:
                    entry.unlink(missing_ok=True)
                problems.append(
                    Problem(
                        severity="warning",
                        file=entry.name,
                        message="left by an interrupted `rewards reindex` "
                        + (
                            "; deleted"
                            if clean
                            else "(harmless; `rewards verify --clean` or the next reindex deletes it)"
                        ),
                    )
                )
            elif entry.name.startswith((".tmp-", ".trash-")) and entry.is_dir():
                if entry.name.startswith(".tmp-") and owner_alive(entry):
                    continue  # a registration in progress
                size = sum(p.stat().st_size for p in entry.rglob("*") if p.is_file())
                if clean:
                    shutil.rmtree(entry, ignore_errors=True)
                problems.append(
                    Problem(
                        severity="warning",
                        file=entry.name,
                        message=(
                            f"abandoned temporary folder ({size} bytes, from an interrupted run) "
                            + ("deleted" if clean else "(harmless; `rewards verify --clean` deletes it)")
                        ),
                    )
                )
        return problems + self._stale_checkpoints(clean)

    def _stale_checkpoints(self, clean: bool) -> list[Problem]:
        """Checkpoint folders of dead runs without a snapshot (``checkpoints.RunCheckpoints.stale``)."""
        from bcirl_cli.registry.checkpoints import RunCheckpoints

        out = []
        for folder in RunCheckpoints.stale(self.root / "checkpoints"):
            if clean:
                shutil.rmtree(folder, ignore_errors=True)
                with contextlib.suppress(OSError):
                    folder.parent.rmdir()
            out.append(
                Problem(
                    severity="warning",
                    file=str(folder.relative_to(self.root)),
                    message="checkpoint folder of a killed run with no snapshot (nothing to resume) "
                    + ("; deleted" if clean else "(`rewards verify --clean` deletes it)"),
                )
            )
        return out

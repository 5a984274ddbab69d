"""Rebuild a registry's SQLite index from the artefact folders themselves (``bcirl rewards reindex``).

Each ``<id>/meta.json`` holds everything its index row needs, and the sha256 of every file, so the
index is derived data. A folder is indexed only when its meta is valid and every file it lists
matches its hash; any other is reported and left in place untouched. The new index is built
beside the old one and renamed over it; an old index file is kept as
``registry.db.before-reindex-<stamp>`` (a damaged one is never deleted). Run it while no other
bcirl process uses the registry.
"""

from __future__ import annotations

import os
import sqlite3
import uuid
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import sqlite_utils

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import META_FILE, REMOVAL_COMMITTED, Problem, parse_id, sha256_file
from bcirl_cli.registry.index import DB_FILE, artefact_folders, check_folder, create_tables, index_row, shipped_layer


@dataclass
class ReindexOutcome:
    indexed: list[str] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)
    previous: Path | None = None  # where the old index file was kept


def _old_counters(db_path: Path) -> dict[str, int]:
    """The old index's id counters, when it is still readable (ids never go back)."""
    try:
        conn = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
        try:
            return {k: int(v) for k, v in conn.execute("SELECT kind, last FROM counters")}
        finally:
            conn.close()
    except (sqlite3.Error, ValueError, TypeError):
        return {}


def _old_ids(db_path: Path) -> dict[str, str] | None:
    """The ids the old index lists, each with the sha256 of its meta.json, or None when it
    cannot be read."""
    try:
        conn = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
        try:
            return {str(r[0]): str(r[1]) for r in conn.execute("SELECT id, meta_sha256 FROM artefacts")}
        finally:
            conn.close()
    except sqlite3.Error:
        return None


def _removal_happened(root: Path, aid: str, old_ids: dict[str, str] | None) -> bool | None:
    """For a folder with a ``.removing-<id>`` marker: whether its removal committed (True), rolled
    back (False: the old index still lists it), or cannot be told (None: no readable old index)."""
    try:
        state = (root / f".removing-{aid}").read_bytes()
    except OSError:
        return None
    if state == REMOVAL_COMMITTED:
        return True
    if old_ids is None:
        return None
    return aid not in old_ids


def reindex(root: Path) -> ReindexOutcome:
    root = Path(root)
    if not root.is_dir():
        raise BcirlError(f"no registry at {root}")
    if shipped_layer(root):
        raise BcirlError(f"registry {root} is a shipped one and read-only; nothing was changed")
    out = ReindexOutcome()
    db_path = root / DB_FILE
    counters = _old_counters(db_path) if db_path.is_file() else {}
    old_ids = _old_ids(db_path) if db_path.is_file() else None
    for left in root.glob(f".{DB_FILE}.reindex-*"):  # a killed reindex's half-built index: never kept
        left.unlink(missing_ok=True)
    new_path = root / f".{DB_FILE}.reindex-{uuid.uuid4().hex}"
    rolled_back: list[Path] = []
    refused: list[Path] = []
    try:
        db = sqlite_utils.Database(sqlite3.connect(new_path, isolation_level=None), execute_plugins=False)
        db.execute("BEGIN")
        create_tables(db)
        for folder in artefact_folders(root):
            aid = folder.name
            removing = (root / f".removing-{aid}").exists()
            happened = _removal_happened(root, aid, old_ids) if removing else False
            if happened:
                out.problems.append(
                    Problem(
                        severity="warning",
                        id=aid,
                        message="removed by an interrupted `rewards rm`: not indexed (`verify --clean` finishes it)",
                    )
                )
                continue
            meta, why = check_folder(root, aid)
            meta_sha = sha256_file(folder / META_FILE) if meta is not None else ""
            if meta is not None and old_ids and aid in old_ids and old_ids[aid] != meta_sha:
                meta, why = None, f"its {META_FILE} is not the one registered (sha256 differs from the old index's)"
                refused.append(root / f".refused-{aid}")  # never adopted by verify --clean either
            if meta is None:
                out.problems.append(Problem(severity="error", id=aid, message=f"not indexed: {why}"))
                continue
            if removing:  # a rolled-back (or untellable) removal is never a deletion: kept
                rolled_back.append(root / f".removing-{aid}")
                out.problems.append(
                    Problem(
                        severity="warning",
                        id=aid,
                        message=(
                            "an interrupted `rewards rm` that never committed: kept"
                            if happened is False
                            else "an interrupted `rewards rm` the old index cannot confirm: kept (remove it again)"
                        ),
                    )
                )
            db.table("artefacts").insert(index_row(meta, meta_sha))
            parsed = parse_id(aid)
            assert parsed is not None  # artefact_folders yields id-named folders only
            kind, num = parsed
            counters[kind] = max(counters.get(kind, 0), num)
            out.indexed.append(aid)
        for kind, last in counters.items():
            db.table("counters").upsert({"kind": kind, "last": last}, pk="kind")
        db.execute("COMMIT")
        db.close()
        with open(new_path, "rb") as f:
            os.fsync(f.fileno())
        if db_path.exists():
            stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
            out.previous = root / f"{DB_FILE}.before-reindex-{stamp}-{uuid.uuid4().hex[:6]}"
            os.rename(db_path, out.previous)
            for suffix in ("-journal", "-wal", "-shm"):  # a hot journal belongs to the old file
                side = root / f"{DB_FILE}{suffix}"
                if side.exists():
                    os.rename(side, Path(f"{out.previous}{suffix}"))
        os.rename(new_path, db_path)
        for marker in rolled_back:  # the new index lists them: their removal is over
            marker.unlink(missing_ok=True)
        for marker in refused:
            marker.write_bytes(b"")
    except (OSError, sqlite3.Error) as e:
        raise BcirlError(f"registry {root}: cannot rebuild the index: {e}") from None
    finally:
        if new_path.exists():
            new_path.unlink()
    return out

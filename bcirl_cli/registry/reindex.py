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
from bcirl_cli.registry.artefacts import META_FILE, Problem, parse_id, sha256_file
from bcirl_cli.registry.index import DB_FILE, artefact_folders, check_folder, create_tables, index_row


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


def reindex(root: Path) -> ReindexOutcome:
    root = Path(root)
    if not root.is_dir():
        raise BcirlError(f"no registry at {root}")
    out = ReindexOutcome()
    db_path = root / DB_FILE
    counters = _old_counters(db_path) if db_path.is_file() else {}
    new_path = root / f".{DB_FILE}.reindex-{uuid.uuid4().hex}"
    try:
        db = sqlite_utils.Database(sqlite3.connect(new_path, isolation_level=None), execute_plugins=False)
        db.execute("BEGIN")
        create_tables(db)
        for folder in artefact_folders(root):
            aid = folder.name
            if (root / f".removing-{aid}").exists():
                out.problems.append(
                    Problem(
                        severity="warning",
                        id=aid,
                        message=("an interrupted removal: not indexed (`rewards verify --clean` finishes it)"),
                    )
                )
                continue
            meta, why = check_folder(root, aid)
            if meta is None:
                out.problems.append(Problem(severity="error", id=aid, message=f"not indexed: {why}"))
                continue
            db.table("artefacts").insert(index_row(meta, sha256_file(folder / META_FILE)))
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
    except (OSError, sqlite3.Error) as e:
        raise BcirlError(f"registry {root}: cannot rebuild the index: {e}") from None
    finally:
        if new_path.exists():
            new_path.unlink()
    return out

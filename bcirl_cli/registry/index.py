"""The SQLite index of a registry, as derived data: its tables, the row an artefact's meta.json
gives, the artefact folders beside it, and one-line advice for any SQLite error.

``Registry`` (registry.py) keeps the index in step with the folders; ``reindex`` (reindex.py)
rebuilds it from them. Both use these helpers, so a row means the same thing in each.
"""

from __future__ import annotations

import fcntl
import functools
import json
import os
import sqlite3
from pathlib import Path
from typing import Any

import sqlite_utils
from pydantic import ValidationError

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import (
    INDEX_COLUMNS,
    META_FILE,
    ArtefactMeta,
    first_error,
    id_number,
    parse_id,
    sha256_file,
)

DB_FILE = "registry.db"


def sqlite_advice(root: Path, e: BaseException) -> str:
    """One line: which registry's index failed, how, and what to do about it."""
    text = str(e)
    low = text.lower()
    if "malformed" in low or "not a database" in low or "corrupt" in low:
        todo = f"rebuild it from the artefacts with `bcirl --registry {root} rewards reindex`"
    elif "readonly" in low or "read-only" in low or "permission" in low:
        todo = f"make {root} and its {DB_FILE} writable (nothing was registered)"
    elif "locked" in low or "busy" in low:
        todo = "another bcirl process holds it; retry when that one finishes"
    else:
        todo = f"check the disk, then `bcirl --registry {root} rewards verify`"
    return f"registry {root}: index {root / DB_FILE} failed ({text}); {todo}"


def shipped_layer(root: Path) -> bool:
    """Whether ``root`` is (inside) a shipped registry: the package's study, or ``$BCIRL_SHIPPED``.
    ``BCIRL_SHIPPED_WRITABLE=1`` lets a maintainer rebuild one."""
    if os.environ.get("BCIRL_SHIPPED_WRITABLE") == "1":
        return False
    from bcirl_cli.util import shipped_data

    bases = [shipped_data("study")]
    env = os.environ.get("BCIRL_SHIPPED")
    if env is not None and env.strip().lower() not in ("", "none"):
        bases.append(Path(env))
    here = Path(root).resolve()
    return any(here == b.resolve() or b.resolve() in here.parents for b in bases if b.is_dir())


def artefact_folders(root: Path) -> list[Path]:
    """Folders under ``root`` named like an artefact id, in (kind, number) order."""
    if not root.is_dir():
        return []
    found = [(parse_id(p.name), p) for p in root.iterdir() if p.is_dir()]
    return [p for key, p in sorted((k, p) for k, p in found if k is not None)]


def check_folder(root: Path, aid: str) -> tuple[ArtefactMeta | None, str]:
    """(meta, "") for a complete artefact folder whose files all match meta.json, else (None, why)."""
    folder = root / aid
    try:
        meta = ArtefactMeta.model_validate_json((folder / META_FILE).read_bytes())
    except FileNotFoundError:
        return None, f"it has no {META_FILE}"
    except (OSError, ValidationError, ValueError) as e:
        why = first_error(e) if isinstance(e, ValidationError) else str(e)
        return None, f"its {META_FILE} is invalid ({why})"
    if meta.id != aid:
        return None, f"its {META_FILE} describes {meta.id}"
    for name, sha in meta.files.items():
        p = folder / name
        if not p.is_file():
            return None, f"file {name} is missing"
        if sha256_file(p) != sha:
            return None, f"file {name} is damaged (sha256 mismatch)"
    return meta, ""


def index_row(meta: ArtefactMeta, meta_sha: str) -> dict[str, Any]:
    return {
        "id": meta.id,
        "kind": meta.kind,
        "num": id_number(meta.id),
        "env": meta.env,
        "method": meta.method,
        "seed": meta.seed,
        "created_at": meta.created_at,
        "parent": meta.parent,
        "config_hash": meta.config_hash,
        "metrics": json.dumps(meta.metrics),
        "path": meta.id,
        "meta_sha256": meta_sha,
    }


def create_tables(db: sqlite_utils.Database) -> None:
    artefacts, counters = db.table("artefacts"), db.table("counters")
    artefacts.create(INDEX_COLUMNS, pk="id", if_not_exists=True)
    counters.create({"kind": str, "last": int}, pk="kind", if_not_exists=True)
    artefacts.create_index(["parent"], if_not_exists=True)
    artefacts.create_index(["kind", "env", "method"], if_not_exists=True)


def owner_alive(folder: Path) -> bool:
    """Whether a live process holds the flock a registration takes on its temporary folder."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except BlockingIOError:
        return True
    finally:
        os.close(fd)


def sqlite_errors(fn: Any) -> Any:
    """Turn any SQLite error, or a file the disk refuses (a read-only or full file system), inside
    a registry method into a one-line BcirlError naming the file and the cause."""

    @functools.wraps(fn)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return fn(self, *args, **kwargs)
        except sqlite3.Error as e:
            raise BcirlError(sqlite_advice(self.root, e)) from None
        except OSError as e:
            where = f"{e.filename}: " if e.filename else ""
            raise BcirlError(
                f"registry {self.root}: {where}{e.strerror or e}; check the disk and its permissions, "
                f"then `bcirl --registry {self.root} rewards verify`"
            ) from None

    return wrapper

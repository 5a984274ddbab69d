"""The versioned artefact registry: a SQLite index (sqlite-utils) over one folder per artefact.

The on-disk format is described in ``bcirl_cli.registry.artefacts``. Guarantees:

* an artefact is visible (has an index row) only when complete: its files are written and hashed
  in ``<root>/.tmp-<uuid>/``; then, inside one ``BEGIN IMMEDIATE`` transaction, the id is
  allocated, ``meta.json`` written, the folder renamed to ``<root>/<id>/`` and the row inserted;
* concurrent registrations (several processes) serialise on that transaction, so ids are distinct;
* every read of a file an artefact lists checks its sha256 first; any problem is a one-line
  ``BcirlError`` naming the id and the file;
* a kill at any step leaves the artefact registered or invisible: a ``.tmp-*`` folder (its owner
  holds a flock on it while alive; ``verify`` reports abandoned ones, ``--clean`` deletes them), or
  a complete ``<id>/`` folder without a row, which the next registration (or ``verify --clean``)
  adopts after checking its hashes;
* the index can always be rebuilt from the folders (``reindex``, in ``bcirl_cli.registry.reindex``); a
  missing or empty index beside artefact folders is refused, never silently started afresh;
* every SQLite error is a one-line ``BcirlError`` naming the registry and what to do.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
import os
import shutil
import sqlite3
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import sqlite_utils
from pydantic import BaseModel, ValidationError

from bcirl_cli.errors import BcirlError
from bcirl_cli.faults import fault_point
from bcirl_cli.registry.artefacts import (
    META_FILE,
    PREFIX,
    REWARD_FILES,
    ArtefactMeta,
    FileSource,
    Kind,
    check_name,
    check_writable,
    clean_metrics,
    config_hash,
    first_error,
    fsync,
    git_revision,
    id_number,
    json_data,
    package_version,
    parse_id,
    sha256_file,
    utc_now,
    write_file,
    write_reward,
)
from bcirl_cli.registry.index import (  # noqa: F401 - DB_FILE is part of this module's interface
    DB_FILE,
    artefact_folders,
    create_tables,
    index_row,
    shipped_layer,
    sqlite_advice,
    sqlite_errors,
)
from bcirl_cli.registry.reading import Reading
from bcirl_cli.registry.upkeep import Upkeep

if TYPE_CHECKING:  # torch comes in only when a reward is written or read
    from bcirl_cli.rl.nets import RewardNet

log = logging.getLogger("bcirl.registry")


def default_root() -> Path:
    """``$BCIRL_HOME`` if set, else ``./rewards``."""
    return Path(os.environ.get("BCIRL_HOME") or "rewards")


class Registry(Reading, Upkeep):
    """Artefacts (rewards, transfer runs, policies) under ``root``; see the module docstring."""

    def __init__(self, root: str | Path | None = None, *, create: bool = True) -> None:
        self.root = Path(root) if root is not None else default_root()
        #: a parent in a read-only layer under this registry (layers.py: study:r12) is allowed
        self._external: Any = lambda _parent: False
        db_path = self.root / DB_FILE
        has_index = db_path.is_file() and db_path.stat().st_size > 0
        if not has_index and artefact_folders(self.root):
            self._refuse_missing_index(
                "missing" if not db_path.exists() else "a folder" if db_path.is_dir() else "empty"
            )
        if not create and not db_path.is_file():
            raise BcirlError(f"no registry at {self.root} (nothing registered yet? use --registry DIR or BCIRL_HOME)")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(db_path, timeout=60.0, isolation_level=None)
            self.db = sqlite_utils.Database(conn, execute_plugins=False)
            if not {"artefacts", "counters"} <= set(self.db.table_names()):
                if artefact_folders(self.root):
                    self.db.close()
                    self._refuse_missing_index("empty")
                with self._transaction():
                    create_tables(self.db)
        except sqlite3.Error as e:
            raise BcirlError(sqlite_advice(self.root, e)) from None
        except OSError as e:
            raise BcirlError(f"registry {self.root} cannot be created: {e}") from None

    def _check_writable(self) -> None:
        """Every write starts here: a shipped layer (``rewards/study/*``, ``$BCIRL_SHIPPED``) is
        read-only however it is opened, by path included."""
        if shipped_layer(self.root):
            raise BcirlError(
                f"registry {self.root} is a shipped one and read-only; nothing was changed: "
                "your runs go to --registry DIR (its artefacts are read as LAYER:ID)"
            )

    def _refuse_missing_index(self, state: str) -> None:
        n = len(artefact_folders(self.root))
        raise BcirlError(
            f"registry {self.root}: its index {DB_FILE} is {state} but {n} artefact folder(s) are beside it; "
            f"nothing was changed: run `bcirl --registry {self.root} rewards reindex` to rebuild the index from them"
        )

    @sqlite_errors
    def preflight(self, *, also_writable: Sequence[Path] = (), need_bytes: int = 0) -> None:
        """Before a long run: the index passes ``PRAGMA quick_check`` and takes a write (rolled
        back), the registry folder (and ``also_writable``) accept a new file, and its disk has
        ``need_bytes`` free (what the run is expected to write)."""
        self._check_writable()
        check = self.db.execute("PRAGMA quick_check").fetchone()[0]
        if check != "ok":
            raise BcirlError(
                sqlite_advice(self.root, sqlite3.DatabaseError(f"database disk image is malformed: {check}"))
            )
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.execute("INSERT OR REPLACE INTO counters (kind, last) VALUES ('.preflight', 0)")
        finally:
            if self.db.conn.in_transaction:  # a full disk rolls it back itself: its error is the one to tell
                self.db.execute("ROLLBACK")
        for folder in (self.root, *also_writable):
            check_writable(folder, f"registry {self.root}")
        free = shutil.disk_usage(self.root).free
        if free < need_bytes:
            raise BcirlError(
                f"registry {self.root}: its disk has {free / 1e6:.2f} MB free and this run writes up to about "
                f"{need_bytes / 1e6:.1f} MB (its artefact and checkpoints); nothing was run: free some space "
                "or use a registry on another disk"
            )

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> "Registry":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- transactions -----------------------------------------------------------------------
    @contextmanager
    def _transaction(self) -> Iterator[None]:
        """A write transaction holding SQLite's write lock from the start (BEGIN IMMEDIATE)."""
        self._check_writable()
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as e:
            if "full" in str(e):
                raise BcirlError(sqlite_advice(self.root, e)) from None
            raise BcirlError(f"registry {self.root} is busy or read-only: {e}") from None
        try:
            yield
            self.db.execute("COMMIT")
        except BaseException:
            if self.db.conn.in_transaction:  # a full disk may have rolled it back already
                self.db.execute("ROLLBACK")
            raise

    def _next_num(self, kind: str) -> int:
        counter = list(self.db["counters"].rows_where("kind = ?", [kind]))
        top = self.db.execute("SELECT max(num) FROM artefacts WHERE kind = ?", [kind]).fetchone()[0]
        n = max(counter[0]["last"] if counter else 0, top or 0) + 1
        while (self.root / f"{PREFIX[kind]}{n}").exists():  # an orphan folder: never reuse its id
            n += 1
        return n

    # -- writing ----------------------------------------------------------------------------
    @sqlite_errors
    def register(
        self,
        kind: Kind,
        *,
        env: str,
        method: str,
        config: BaseModel | Mapping[str, Any],
        seed: int | None = None,
        metrics: Mapping[str, float | None] | None = None,
        curve: Sequence[Mapping[str, Any]] = (),
        parent: str | None = None,
        demos: str | Path | None = None,
        demos_sha256: str | None = None,
        info: Mapping[str, Any] | None = None,
        reward: RewardNet | None = None,  # required for (and only for) kind="reward"
        files: Mapping[str, FileSource] | None = None,
        claim: Callable[[ArtefactMeta], None] | None = None,
    ) -> ArtefactMeta:
        """Store a new artefact and return its metadata (with the allocated id). ``claim`` is told
        the id and creation time before the folder takes them (a run's checkpoint records them, so
        a run killed at any later step is found registered, never trained again)."""
        if kind not in PREFIX:
            raise BcirlError(f"unknown artefact kind {kind!r}; choose one of {', '.join(PREFIX)}")
        if (kind == "reward") != (reward is not None):
            raise BcirlError(
                "a reward artefact needs reward=RewardNet"
                if kind == "reward"
                else f"a {kind} artefact cannot hold a reward network; register a reward"
            )
        files = dict(files or {})
        for name in files:
            check_name(name)
            if reward is not None and name in REWARD_FILES:
                raise BcirlError(f"file name {name!r} is reserved for the reward network")
        cfg = config.model_dump(mode="json") if isinstance(config, BaseModel) else json_data(dict(config), "config")
        if parent is not None and parse_id(parent) is None and not self._external(parent):
            raise BcirlError(f"parent {parent!r} is not an artefact id")
        if demos is not None and demos_sha256 is None:
            if not Path(demos).is_file():
                raise BcirlError(f"demos file {demos} does not exist")
            demos_sha256 = sha256_file(Path(demos))
        fields = dict(
            kind=kind,
            env=env,
            method=method,
            seed=seed,
            config=cfg,
            config_hash=config_hash(cfg),
            demos=None if demos is None else str(demos),
            demos_sha256=demos_sha256,
            package_version=package_version(),
            git_revision=git_revision(),
            metrics=clean_metrics(metrics or {}),
            curve=json_data([dict(c) for c in curve], "curve"),
            parent=parent,
            info=json_data(dict(info or {}), "info"),
        )
        try:  # validate everything before touching the disk
            ArtefactMeta(id=f"{PREFIX[kind]}1", created_at=utc_now(), files={}, **fields)
        except ValidationError as e:
            raise BcirlError(f"invalid {kind} metadata: {first_error(e)}") from None

        def write(tmp: Path) -> None:
            if reward is not None:
                write_reward(reward, tmp)
            for name, source in files.items():
                write_file(tmp / name, source, name)

        return self._store(kind, fields, write, claim=claim)

    @sqlite_errors
    def ingest(self, meta: ArtefactMeta, files: Mapping[str, bytes], *, keep_id: bool = False) -> ArtefactMeta:
        """Register an artefact made in another registry (a Ray worker's): its metadata and its
        files' bytes, checked against each other. It gets the next id here (its own with
        ``keep_id``, which must be free); everything else, lineage and creation time included, is kept."""
        if set(files) != set(meta.files):
            raise BcirlError(
                f"artefact {meta.id}: the files sent ({', '.join(sorted(files)) or 'none'}) are not "
                f"those its {META_FILE} lists ({', '.join(sorted(meta.files)) or 'none'})"
            )
        for name, data in files.items():
            check_name(name)
            if hashlib.sha256(data).hexdigest() != meta.files[name]:
                raise BcirlError(f"artefact {meta.id}: file {name} does not match its sha256")
        if config_hash(meta.config) != meta.config_hash:
            raise BcirlError(f"artefact {meta.id}: its config does not match its config_hash")
        if meta.parent is not None and parse_id(meta.parent) is None and not self._external(meta.parent):
            raise BcirlError(f"parent {meta.parent!r} is not an artefact id")

        def write(tmp: Path) -> None:
            for name, data in files.items():
                write_file(tmp / name, data, name)

        fields = meta.model_dump(exclude={"format", "id", "created_at", "files"})
        return self._store(
            meta.kind, fields, write, num=id_number(meta.id) if keep_id else None, created_at=meta.created_at
        )

    def _store(
        self,
        kind: str,
        fields: dict[str, Any],
        write: Callable[[Path], None],
        *,
        num: int | None = None,
        created_at: str | None = None,
        claim: Callable[[ArtefactMeta], None] | None = None,
    ) -> ArtefactMeta:
        """Write an artefact's files with ``write`` into a private folder, hash them, then allocate
        its id (or take ``num``), write meta.json, rename and index it in one transaction."""
        self._check_writable()
        tmp = self.root / f".tmp-{uuid.uuid4().hex}"
        tmp.mkdir()
        owner = os.open(tmp, os.O_RDONLY)  # held while this process lives: verify leaves it alone
        fcntl.flock(owner, fcntl.LOCK_EX)
        try:
            try:
                write(tmp)
                hashes = {}
                for p in sorted(tmp.rglob("*")):
                    if p.is_file():
                        fsync(p)
                        hashes[p.relative_to(tmp).as_posix()] = sha256_file(p)
            except OSError as e:
                raise BcirlError(f"cannot write the files of a new {kind} in {tmp}: {e}") from None
            fault_point("register-files-written")
            final: Path | None = None
            parent = fields.get("parent")
            try:
                with self._transaction():
                    self._adopt_orphans()  # a killed registration's complete folder keeps its id
                    if parent is not None and self._row(parent) is None and not self._external(parent):
                        raise BcirlError(f"parent {parent} is not in the registry")
                    taken = num is not None and f"{PREFIX[kind]}{num}"
                    if taken and (self._row(taken) is not None or (self.root / taken).exists()):
                        raise BcirlError(f"{taken} is already in registry {self.root}")
                    n = self._next_num(kind) if num is None else num
                    meta = ArtefactMeta(
                        id=f"{PREFIX[kind]}{n}", created_at=created_at or utc_now(), files=hashes, **fields
                    )
                    if claim is not None:
                        claim(meta)
                    (tmp / META_FILE).write_text(meta.model_dump_json(indent=2) + "\n")
                    fsync(tmp / META_FILE)
                    meta_sha = sha256_file(tmp / META_FILE)
                    fault_point("register-meta-written")
                    os.rename(tmp, self.root / meta.id)
                    final = self.root / meta.id
                    fsync(self.root)
                    fault_point("register-renamed")
                    self.db["artefacts"].insert(index_row(meta, meta_sha))
                    last = list(self.db["counters"].rows_where("kind = ?", [kind]))
                    self.db["counters"].upsert(
                        {"kind": kind, "last": max(n, last[0]["last"] if last else 0)}, pk="kind"
                    )
                    fault_point("register-inserted")
                fault_point("register-committed")
            except BaseException:
                if final is not None and final.exists() and self._row(meta.id) is None:
                    os.rename(final, tmp)  # the row was rolled back: take the folder out of sight again
                raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
            os.close(owner)
        return meta

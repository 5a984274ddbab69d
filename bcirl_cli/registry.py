"""The versioned artefact registry: a SQLite index (sqlite-utils) over one folder per artefact.

The on-disk format is described in ``bcirl_cli.artefacts``. Guarantees:

* an artefact is visible (has an index row) only when complete: its files are written and hashed
  in ``<root>/.tmp-<uuid>/``; then, inside one ``BEGIN IMMEDIATE`` transaction, the id is
  allocated, ``meta.json`` written, the folder renamed to ``<root>/<id>/`` and the row inserted;
* concurrent registrations (several processes) serialise on that transaction, so ids are distinct;
* every read of a file an artefact lists checks its sha256 first; any problem is a one-line
  ``BcirlError`` naming the id and the file.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import sqlite3
import time
import uuid
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import sqlite_utils
from pydantic import BaseModel, ValidationError

from bcirl_cli.artefacts import (
    INDEX_COLUMNS, META_FILE, PREFIX, REWARD_FILES, REWARD_PT2, REWARD_SPEC, REWARD_WEIGHTS,
    ArtefactMeta, FileSource, Kind, Problem, check_name, clean_metrics, config_hash, first_error, fsync,
    git_revision, json_data, package_version, parse_id, sha256_file, utc_now, write_file, write_reward,
)
from bcirl_cli.errors import BcirlError
from bcirl_cli.rl.nets import RewardNet, RewardSpec

log = logging.getLogger("bcirl.registry")

DB_FILE = "registry.db"
STALE_AFTER = 3600.0  # seconds after which an unfinished .tmp folder counts as abandoned


def default_root() -> Path:
    """``$BCIRL_HOME`` if set, else ``./rewards``."""
    return Path(os.environ.get("BCIRL_HOME") or "rewards")


class Registry:
    """Artefacts (rewards, transfer runs, policies) under ``root``; see the module docstring."""

    def __init__(self, root: str | Path | None = None, *, create: bool = True) -> None:
        self.root = Path(root) if root is not None else default_root()
        db_path = self.root / DB_FILE
        if not create and not db_path.is_file():
            raise BcirlError(f"no registry at {self.root} (nothing registered yet? use --registry DIR or BCIRL_HOME)")
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(db_path, timeout=60.0, isolation_level=None)
            self.db = sqlite_utils.Database(conn, execute_plugins=False)
            if not {"artefacts", "counters"} <= set(self.db.table_names()):
                with self._transaction():
                    self.db["artefacts"].create(INDEX_COLUMNS, pk="id", if_not_exists=True)
                    self.db["counters"].create({"kind": str, "last": int}, pk="kind", if_not_exists=True)
                    self.db["artefacts"].create_index(["parent"], if_not_exists=True)
                    self.db["artefacts"].create_index(["kind", "env", "method"], if_not_exists=True)
        except sqlite3.DatabaseError as e:
            raise BcirlError(f"registry index {db_path} cannot be opened: {e}") from None
        except OSError as e:
            raise BcirlError(f"registry {self.root} cannot be created: {e}") from None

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
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as e:
            raise BcirlError(f"registry {self.root} is busy or read-only: {e}") from None
        try:
            yield
            self.db.execute("COMMIT")
        except BaseException:
            self.db.rollback()
            raise

    def _row(self, artefact_id: str) -> dict[str, Any] | None:
        rows = list(self.db["artefacts"].rows_where("id = ?", [artefact_id]))
        return rows[0] if rows else None

    def _next_num(self, kind: str) -> int:
        counter = list(self.db["counters"].rows_where("kind = ?", [kind]))
        top = self.db.execute("SELECT max(num) FROM artefacts WHERE kind = ?", [kind]).fetchone()[0]
        n = max(counter[0]["last"] if counter else 0, top or 0) + 1
        while (self.root / f"{PREFIX[kind]}{n}").exists():  # an orphan folder: never reuse its id
            n += 1
        return n

    # -- writing ----------------------------------------------------------------------------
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
    ) -> ArtefactMeta:
        """Store a new artefact and return its metadata (with the allocated id)."""
        if kind not in PREFIX:
            raise BcirlError(f"unknown artefact kind {kind!r}; choose one of {', '.join(PREFIX)}")
        if (kind == "reward") != (reward is not None):
            raise BcirlError("a reward artefact needs reward=RewardNet" if kind == "reward"
                             else f"a {kind} artefact cannot hold a reward network; register a reward")
        files = dict(files or {})
        for name in files:
            check_name(name)
            if reward is not None and name in REWARD_FILES:
                raise BcirlError(f"file name {name!r} is reserved for the reward network")
        cfg = config.model_dump(mode="json") if isinstance(config, BaseModel) else json_data(dict(config), "config")
        if parent is not None and parse_id(parent) is None:
            raise BcirlError(f"parent {parent!r} is not an artefact id")
        if demos is not None and demos_sha256 is None:
            if not Path(demos).is_file():
                raise BcirlError(f"demos file {demos} does not exist")
            demos_sha256 = sha256_file(Path(demos))
        fields = dict(
            kind=kind, env=env, method=method, seed=seed, config=cfg, config_hash=config_hash(cfg),
            demos=None if demos is None else str(demos), demos_sha256=demos_sha256,
            package_version=package_version(), git_revision=git_revision(),
            metrics=clean_metrics(metrics or {}),
            curve=json_data([dict(c) for c in curve], "curve"), parent=parent,
            info=json_data(dict(info or {}), "info"),
        )
        try:  # validate everything before touching the disk
            ArtefactMeta(id=f"{PREFIX[kind]}1", created_at=utc_now(), files={}, **fields)
        except ValidationError as e:
            raise BcirlError(f"invalid {kind} metadata: {first_error(e)}") from None

        tmp = self.root / f".tmp-{uuid.uuid4().hex}"
        tmp.mkdir()
        try:
            try:
                if reward is not None:
                    write_reward(reward, tmp)
                for name, source in files.items():
                    write_file(tmp / name, source, name)
                hashes = {}
                for p in sorted(tmp.rglob("*")):
                    if p.is_file():
                        fsync(p)
                        hashes[p.relative_to(tmp).as_posix()] = sha256_file(p)
            except OSError as e:
                raise BcirlError(f"cannot write the files of a new {kind} in {tmp}: {e}") from None
            final: Path | None = None
            try:
                with self._transaction():
                    if parent is not None and self._row(parent) is None:
                        raise BcirlError(f"parent {parent} is not in the registry")
                    num = self._next_num(kind)
                    meta = ArtefactMeta(id=f"{PREFIX[kind]}{num}", created_at=utc_now(), files=hashes, **fields)
                    (tmp / META_FILE).write_text(meta.model_dump_json(indent=2) + "\n")
                    fsync(tmp / META_FILE)
                    meta_sha = sha256_file(tmp / META_FILE)
                    os.rename(tmp, self.root / meta.id)
                    final = self.root / meta.id
                    self.db["artefacts"].insert(self._index_row(meta, num, meta_sha))
                    self.db["counters"].upsert({"kind": kind, "last": num}, pk="kind")
                    fsync(self.root)
            except BaseException:
                if final is not None:  # the row was rolled back: take the folder out of sight again
                    os.rename(final, tmp)
                raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return meta

    @staticmethod
    def _index_row(meta: ArtefactMeta, num: int, meta_sha: str) -> dict[str, Any]:
        return {
            "id": meta.id, "kind": meta.kind, "num": num, "env": meta.env, "method": meta.method,
            "seed": meta.seed, "created_at": meta.created_at, "parent": meta.parent,
            "config_hash": meta.config_hash, "metrics": json.dumps(meta.metrics), "path": meta.id,
            "meta_sha256": meta_sha,
        }

    def remove(self, artefact_id: str, *, force: bool = False) -> list[str]:
        """Delete an artefact; refuses one that has children unless ``force``. Returns the children."""
        with self._transaction():
            row = self._require_row(artefact_id)
            kids = self.children(artefact_id)
            if kids and not force:
                raise BcirlError(f"{artefact_id} has children {', '.join(kids)}; remove them first or use --force")
            self.db["artefacts"].delete(artefact_id)
        folder = self.root / row["path"]  # the row is gone: the folder is now just garbage
        if folder.exists():
            trash = self.root / f".trash-{artefact_id}-{uuid.uuid4().hex}"
            try:
                os.rename(folder, trash)
            except OSError as e:  # the index no longer lists it; verify reports the leftover folder
                log.warning("removed %s from the index but could not move %s away: %s", artefact_id, folder, e)
            else:
                shutil.rmtree(trash, ignore_errors=True)
        return kids

    # -- reading ----------------------------------------------------------------------------
    def _require_row(self, artefact_id: str) -> dict[str, Any]:
        if parse_id(artefact_id) is None:
            raise BcirlError(f"{artefact_id!r} is not an artefact id (ids look like r1, t2, p3)")
        row = self._row(artefact_id)
        if row is None:
            raise BcirlError(f"no artefact {artefact_id} in registry {self.root}")
        return row

    def get(self, artefact_id: str) -> ArtefactMeta:
        """The metadata of an artefact, checked against the index (BcirlError when damaged)."""
        row = self._require_row(artefact_id)
        folder = self.root / row["path"]
        meta_path = folder / META_FILE
        if not folder.is_dir():
            raise BcirlError(f"artefact {artefact_id}: folder {folder} is missing")
        if not meta_path.is_file():
            raise BcirlError(f"artefact {artefact_id}: {META_FILE} is missing from {folder}")
        if sha256_file(meta_path) != row["meta_sha256"]:
            raise BcirlError(f"artefact {artefact_id}: {META_FILE} is damaged (sha256 does not match the index)")
        try:
            meta = ArtefactMeta.model_validate_json(meta_path.read_bytes())
        except ValidationError as e:
            raise BcirlError(f"artefact {artefact_id}: {META_FILE} is invalid: {first_error(e)}") from None
        if meta.id != artefact_id:
            raise BcirlError(f"artefact {artefact_id}: {META_FILE} describes {meta.id}")
        return meta

    def path(self, artefact_id: str, name: str, *, verify: bool = True) -> Path:
        """Path of one file of an artefact, after checking its sha256 (unless ``verify=False``)."""
        meta = self.get(artefact_id)
        if name not in meta.files:
            have = ", ".join(sorted(meta.files)) or "none"
            raise BcirlError(f"artefact {artefact_id} has no file {name!r} (has: {have})")
        p = self.root / artefact_id / name
        if not p.is_file():
            raise BcirlError(f"artefact {artefact_id}: file {name} is missing")
        if verify and sha256_file(p) != meta.files[name]:
            raise BcirlError(f"artefact {artefact_id}: file {name} is damaged (sha256 mismatch)")
        return p

    def scan(
        self, kind: str | None = None, env: str | None = None, method: str | None = None, *,
        config_hash: str | None = None, seed: int | None = None,
    ) -> tuple[list[ArtefactMeta], list[Problem]]:
        """Artefacts matching the filters, and a problem for each matching one that cannot be read."""
        if kind is not None and kind not in PREFIX:
            raise BcirlError(f"unknown artefact kind {kind!r}; choose one of {', '.join(PREFIX)}")
        where, args = [], []
        for col, val in (("kind", kind), ("env", env), ("method", method), ("config_hash", config_hash), ("seed", seed)):
            if val is not None:
                where.append(f"{col} = ?")
                args.append(val)
        rows = self.db["artefacts"].rows_where(" and ".join(where) or None, args, order_by="kind, num")
        metas, problems = [], []
        for row in rows:
            try:
                metas.append(self.get(row["id"]))
            except BcirlError as e:
                problems.append(Problem(severity="error", id=row["id"], message=str(e)))
        return metas, problems

    def list(self, kind: str | None = None, env: str | None = None, method: str | None = None) -> list[ArtefactMeta]:
        """Readable artefacts matching the filters (damaged ones are skipped with a log warning)."""
        metas, problems = self.scan(kind, env, method)
        for p in problems:
            log.warning("skipping %s", p.message)
        return metas

    def find(
        self, kind: str, *, env: str | None = None, method: str | None = None,
        config: BaseModel | Mapping[str, Any] | None = None, config_hash: str | None = None, seed: int | None = None,
    ) -> list[ArtefactMeta]:
        """Artefacts of ``kind`` with the given env / method / config (or its hash) / seed."""
        if config is not None:
            config_hash = _config_hash(config if isinstance(config, BaseModel) else dict(config))
        return self.scan(kind, env, method, config_hash=config_hash, seed=seed)[0]

    def children(self, artefact_id: str) -> list[str]:
        rows = self.db["artefacts"].rows_where("parent = ?", [artefact_id], order_by="kind, num", select="id")
        return [r["id"] for r in rows]

    def lineage(self, artefact_id: str) -> list[str]:
        """``[id, parent, grandparent, ...]``; stops at a parent that is no longer registered."""
        chain, cur = [artefact_id], self._require_row(artefact_id)
        while cur["parent"] and cur["parent"] not in chain:
            chain.append(cur["parent"])
            nxt = self._row(cur["parent"])
            if nxt is None:
                break
            cur = nxt
        return chain

    def load_reward(self, artefact_id: str) -> RewardNet:
        """Rebuild the ``RewardNet`` of a reward artefact, verifying the files it reads."""
        from safetensors.torch import load_file

        meta = self.get(artefact_id)
        if meta.kind != "reward":
            raise BcirlError(f"artefact {artefact_id} is a {meta.kind}, not a reward")
        spec_path, weights_path = self.path(artefact_id, REWARD_SPEC), self.path(artefact_id, REWARD_WEIGHTS)
        try:
            net = RewardNet(RewardSpec.model_validate_json(spec_path.read_bytes()))
        except ValidationError as e:
            raise BcirlError(f"artefact {artefact_id}: file {REWARD_SPEC} is invalid: {first_error(e)}") from None
        except ValueError as e:  # a reward-input map this version does not have, or a size mismatch
            raise BcirlError(f"artefact {artefact_id}: file {REWARD_SPEC} is invalid: {e}") from None
        try:
            net.load_state_dict(load_file(weights_path), strict=True)
        except Exception as e:  # a mismatched or unreadable state dict
            raise BcirlError(f"artefact {artefact_id}: file {REWARD_WEIGHTS} cannot be loaded: {e}") from None
        return net.eval()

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
        finally:
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
            elif tmp.exists():
                tmp.unlink()
        return target

    # -- checking ---------------------------------------------------------------------------
    def verify(self, *, clean: bool = False, stale_after: float = STALE_AFTER) -> list[Problem]:
        """Re-hash every file of every artefact; report damaged or missing files, rows without
        folders, folders without rows and abandoned temporary folders (deleted when ``clean``)."""
        problems: list[Problem] = []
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
                    problems.append(Problem(severity="error", id=aid, file=name, message="file is damaged (sha256 mismatch)"))
            for p in sorted(folder.rglob("*")):
                name = p.relative_to(folder).as_posix()
                if p.is_file() and name != META_FILE and name not in meta.files:
                    problems.append(Problem(severity="warning", id=aid, file=name, message="file is not listed in meta.json"))
            if meta.parent and meta.parent not in rows:
                problems.append(Problem(severity="warning", id=aid, message=f"parent {meta.parent} is no longer registered"))
        now = time.time()
        for entry in sorted(self.root.iterdir()):
            if parse_id(entry.name) and entry.name not in rows:
                problems.append(Problem(severity="error", id=entry.name, message=(
                    f"folder {entry} has no index row (an interrupted registration or removal); delete it by hand")))
            elif entry.name.startswith((".tmp-", ".trash-")):
                try:
                    age = now - entry.stat().st_mtime
                except FileNotFoundError:
                    continue
                if entry.name.startswith(".tmp-") and age < stale_after:
                    continue  # probably a registration in progress
                if clean:
                    shutil.rmtree(entry, ignore_errors=True)
                problems.append(Problem(severity="warning", file=entry.name, message=(
                    "abandoned temporary folder " + ("deleted" if clean else "(harmless; --clean deletes it)"))))
        return problems


def _config_hash(config: BaseModel | dict[str, Any]) -> str:
    return config_hash(config if isinstance(config, BaseModel) else json_data(config, "config"))

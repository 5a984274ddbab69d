"""The registry's reads (a mixin of ``registry.core.Registry``): an artefact's metadata and files,
each checked against the index and its sha256 first; queries by kind, env, method, config and
seed; lineage; and a reward rebuilt from its files."""

from __future__ import annotations

import builtins  # a class here has a method named list: its annotations name the type so
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import BaseModel, ValidationError

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import (
    META_FILE,
    PREFIX,
    REWARD_SPEC,
    REWARD_WEIGHTS,
    ArtefactMeta,
    Problem,
    config_hash,
    first_error,
    json_data,
    parse_id,
    sha256_file,
)
from bcirl_cli.registry.index import artefact_folders, sqlite_errors

if TYPE_CHECKING:  # torch comes in only when a reward is read: listing and reporting stay light
    from bcirl_cli.rl.nets import RewardNet

log = logging.getLogger("bcirl.registry")


class Reading:
    """What ``Registry`` reads; it provides ``root``, ``db`` and ``_row``."""

    root: Path
    db: Any

    def _row(self, artefact_id: str) -> dict[str, Any] | None:
        rows = list(self.db["artefacts"].rows_where("id = ?", [artefact_id]))
        return rows[0] if rows else None

    def _require_row(self, artefact_id: str) -> dict[str, Any]:
        if parse_id(artefact_id) is None:
            raise BcirlError(f"{artefact_id!r} is not an artefact id (ids look like r1, t2, p3)")
        row = self._row(artefact_id)
        if row is None:
            raise BcirlError(f"no artefact {artefact_id} in registry {self.root}")
        return row

    @sqlite_errors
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
        return self.file(self.get(artefact_id), name, verify=verify)

    def file(self, meta: ArtefactMeta, name: str, *, verify: bool = True) -> Path:
        """``path`` for an artefact whose metadata was already read (and checked) by ``get``."""
        if name not in meta.files:
            have = ", ".join(sorted(meta.files)) or "none"
            raise BcirlError(f"artefact {meta.id} has no file {name!r} (has: {have})")
        p = self.root / meta.id / name
        if not p.is_file():
            raise BcirlError(f"artefact {meta.id}: file {name} is missing")
        if verify and sha256_file(p) != meta.files[name]:
            raise BcirlError(f"artefact {meta.id}: file {name} is damaged (sha256 mismatch)")
        return p

    @sqlite_errors
    def scan(
        self,
        kind: str | None = None,
        env: str | None = None,
        method: str | None = None,
        *,
        config_hash: str | None = None,
        seed: int | None = None,
    ) -> tuple[list[ArtefactMeta], list[Problem]]:
        """Artefacts matching the filters, and a problem for each matching one that cannot be read."""
        if kind is not None and kind not in PREFIX:
            raise BcirlError(f"unknown artefact kind {kind!r}; choose one of {', '.join(PREFIX)}")
        where, args = [], []
        for col, val in (
            ("kind", kind),
            ("env", env),
            ("method", method),
            ("config_hash", config_hash),
            ("seed", seed),
        ):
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
        self,
        kind: str,
        *,
        env: str | None = None,
        method: str | None = None,
        config: BaseModel | Mapping[str, Any] | None = None,
        config_hash: str | None = None,
        seed: int | None = None,
    ) -> builtins.list[ArtefactMeta]:
        """Artefacts of ``kind`` with the given env / method / config (or its hash) / seed."""
        if config is not None:
            config_hash = _config_hash(config if isinstance(config, BaseModel) else dict(config))
        return self.scan(kind, env, method, config_hash=config_hash, seed=seed)[0]

    @sqlite_errors
    def unindexed(self) -> builtins.list[str]:
        """Ids of artefact folders the index has no row for (``verify`` says what each one is)."""
        return [p.name for p in artefact_folders(self.root) if self._row(p.name) is None]

    @sqlite_errors
    def children(self, artefact_id: str) -> builtins.list[str]:
        rows = self.db["artefacts"].rows_where("parent = ?", [artefact_id], order_by="kind, num", select="id")
        return [r["id"] for r in rows]

    @sqlite_errors
    def lineage(self, artefact_id: str) -> builtins.list[str]:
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

        from bcirl_cli.rl.nets import RewardNet, RewardSpec

        meta = self.get(artefact_id)
        if meta.kind != "reward":
            raise BcirlError(f"artefact {artefact_id} is a {meta.kind}, not a reward")
        spec_path, weights_path = self.file(meta, REWARD_SPEC), self.file(meta, REWARD_WEIGHTS)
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


def _config_hash(config: BaseModel | dict[str, Any]) -> str:
    return config_hash(config if isinstance(config, BaseModel) else json_data(config, "config"))

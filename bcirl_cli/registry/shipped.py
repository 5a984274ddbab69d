"""The shipped registry as a read-only layer under the user's own.

The study's artefacts ship in the repository under ``rewards/study/`` (tracked in git), and in the
wheel as package data (``util.shipped_data``), so an install finds them from any folder. They are
read through a layer: ``report`` and ``transfer`` see the user's registry and the shipped ones
together, the shipped artefacts under ids with the layer's name (``reach:r12``), and nothing is
ever written there. A transfer of a shipped reward is registered in the user's registry, its
parent (its lineage) naming the shipped id. The index is opened ``immutable`` (no lock or journal
file is created beside a tracked file).

One layer per registry folder under ``rewards/study/`` (``rewards/study/reach`` -> ids
``reach:r12``). ``BCIRL_SHIPPED`` names another folder; ``BCIRL_SHIPPED=none`` turns them off.
"""

from __future__ import annotations

import builtins  # a class here has a method named list: its annotations name the type so
import os
import sqlite3
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable

import sqlite_utils

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.index import DB_FILE, artefact_folders
from bcirl_cli.util import shipped_data

SHIPPED = shipped_data("study")


def shipped_roots() -> dict[str, Path]:
    """The shipped registries by layer name: each folder with an index under ``$BCIRL_SHIPPED``
    (default: the shipped study, ``rewards/study`` of a checkout), named by the folder
    (``study/reach`` -> ``reach:r12``)."""
    env = os.environ.get("BCIRL_SHIPPED")
    if env is not None and env.strip().lower() in ("", "none"):
        return {}
    base = Path(env) if env is not None else SHIPPED
    if (base / DB_FILE).is_file():  # one registry given directly
        return {base.name: base}
    return {p.name: p for p in sorted(base.glob("*")) if (p / DB_FILE).is_file()}


class ReadOnlyRegistry(Registry):
    """A registry read through an immutable SQLite connection; every write is refused."""

    def __init__(self, root: str | Path) -> None:  # noqa: D107 - no Registry.__init__: it may write
        self.root = Path(root)
        db_path = (self.root / DB_FILE).absolute()
        if not db_path.is_file():
            raise BcirlError(f"no shipped registry at {self.root} (no {DB_FILE}); set BCIRL_SHIPPED=none to go without")
        conn = sqlite3.connect(f"file:{db_path}?mode=ro&immutable=1", uri=True, isolation_level=None)
        self.db = sqlite_utils.Database(conn, execute_plugins=False)
        self._external = lambda _p: False

    def _read_only(self, *_: Any, **__: Any) -> Any:
        raise BcirlError(f"registry {self.root} is the shipped one and read-only; your runs go to --registry DIR")

    register = remove = preflight = _read_only


def _local(artefact_id: str) -> tuple[str | None, str]:
    layer, sep, local = artefact_id.partition(":")
    return (layer, local) if sep else (None, artefact_id)


if TYPE_CHECKING:  # it reads as a Registry: every method not defined here is the user's (__getattr__)
    _ReadsAsRegistry = Registry
else:
    _ReadsAsRegistry = object


class LayeredRegistry(_ReadsAsRegistry):
    """The user's registry (writes, and everything not listed here) over read-only layers."""

    def __init__(self, user: Registry | None, layers: dict[str, ReadOnlyRegistry]) -> None:
        self.user, self.layers = user, layers
        if user is not None:
            user._external = lambda parent: self._layer_of(parent) is not None and self._has(parent)

    # -- plumbing
    def _layer_of(self, artefact_id: str) -> ReadOnlyRegistry | None:
        name, _ = _local(artefact_id)
        return self.layers.get(name) if name is not None else None

    def _has(self, artefact_id: str) -> bool:
        layer, (_, local) = self._layer_of(artefact_id), _local(artefact_id)
        return layer is not None and layer._row(local) is not None

    def _layer(self, artefact_id: str) -> tuple[ReadOnlyRegistry, str] | None:
        name, local = _local(artefact_id)
        if name is None:
            return None
        if name not in self.layers:
            have = ", ".join(self.layers) or "none"
            raise BcirlError(f"{artefact_id!r}: no shipped registry {name!r} (have: {have})")
        return self.layers[name], local

    @staticmethod
    def _named(name: str, meta: ArtefactMeta) -> ArtefactMeta:
        return meta.model_copy(
            update={"id": f"{name}:{meta.id}", "parent": f"{name}:{meta.parent}" if meta.parent else None}
        )

    def _need_user(self) -> Registry:
        if self.user is None:
            raise BcirlError("no registry of your own yet (nothing registered; use --registry DIR or BCIRL_HOME)")
        return self.user

    def __getattr__(self, name: str) -> Any:  # register, preflight, root, verify, ...: the user's
        return getattr(self._need_user(), name)

    def __enter__(self) -> "LayeredRegistry":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        for reg in [*self.layers.values(), *([self.user] if self.user is not None else [])]:
            reg.close()

    # -- reads, through every layer
    def get(self, artefact_id: str) -> ArtefactMeta:
        hit = self._layer(artefact_id)
        if hit is None:
            return self._need_user().get(artefact_id)
        return self._named(_local(artefact_id)[0] or "", hit[0].get(hit[1]))

    def path(self, artefact_id: str, name: str, *, verify: bool = True) -> Path:
        hit = self._layer(artefact_id)
        if hit is None:
            return self._need_user().path(artefact_id, name, verify=verify)
        return hit[0].path(hit[1], name, verify=verify)

    def file(self, meta: ArtefactMeta, name: str, *, verify: bool = True) -> Path:
        """A file of an artefact read by ``get`` (a shipped policy for rollouts, say)."""
        hit = self._layer(meta.id)
        if hit is None:
            return self._need_user().file(meta, name, verify=verify)
        return hit[0].file(meta.model_copy(update={"id": hit[1]}), name, verify=verify)

    def load_reward(self, artefact_id: str) -> Any:
        hit = self._layer(artefact_id)
        return self._need_user().load_reward(artefact_id) if hit is None else hit[0].load_reward(hit[1])

    def _all(self, fn: str, *args: Any, **kwargs: Any) -> list[ArtefactMeta]:
        out: list[ArtefactMeta] = []
        for name, reg in self.layers.items():
            out += [self._named(name, m) for m in getattr(reg, fn)(*args, **kwargs)]
        if self.user is not None:
            out += getattr(self.user, fn)(*args, **kwargs)
        return out

    def find(self, kind: str, **filters: Any) -> list[ArtefactMeta]:
        return self._all("find", kind, **filters)

    def list(self, *args: Any, **kwargs: Any) -> list[ArtefactMeta]:
        return self._all("list", *args, **kwargs)

    def children(self, artefact_id: str) -> builtins.list[str]:
        """Those derived from it: in its own layer, and in the user's registry (a user's transfer
        of a shipped reward names the shipped id as its parent)."""
        hit = self._layer(artefact_id)
        shipped = [] if hit is None else [f"{_local(artefact_id)[0]}:{c}" for c in hit[0].children(hit[1])]
        if hit is None:
            return self._need_user().children(artefact_id)
        return shipped + (self.user.children(artefact_id) if self.user is not None else [])

    def folder(self, artefact_id: str) -> Path:
        hit = self._layer(artefact_id)
        return self._need_user().root / artefact_id if hit is None else hit[0].root / hit[1]

    def export(self, artefact_id: str, dest: str | Path) -> Path:
        hit = self._layer(artefact_id)
        return self._need_user().export(artefact_id, dest) if hit is None else hit[0].export(hit[1], dest)

    def lineage(self, artefact_id: str) -> builtins.list[str]:
        hit = self._layer(artefact_id)
        if hit is not None:
            name = _local(artefact_id)[0]
            return [f"{name}:{a}" for a in hit[0].lineage(hit[1])]
        chain = self._need_user().lineage(artefact_id)  # ends at a shipped parent, if it has one
        return chain[:-1] + self.lineage(chain[-1]) if self._has(chain[-1]) else chain


def open_layered(root: Path, *, create: bool) -> LayeredRegistry:
    """The user's registry at ``root`` (None if it does not exist and ``create`` is False) over
    the shipped ones (except ``root`` itself, when it is one of them)."""
    layers = {name: ReadOnlyRegistry(p) for name, p in shipped_roots().items() if p.resolve() != Path(root).resolve()}
    if not create and not (Path(root) / DB_FILE).is_file():
        if not layers or artefact_folders(Path(root)):  # artefacts without an index: refused, naming reindex
            Registry(root, create=False)  # the usual one-line error
        return LayeredRegistry(None, layers)
    return LayeredRegistry(Registry(root, create=create), layers)


def with_shipped(registry: Registry | LayeredRegistry, *artefact_ids: str) -> Registry | LayeredRegistry:
    """``registry``, with the shipped layers under it when an id names one (``reach:r1``) and it
    has none yet: so the library's functions take every id the CLI takes."""
    if isinstance(registry, LayeredRegistry) or all(_local(i)[0] is None for i in artefact_ids):
        return registry
    return LayeredRegistry(
        registry,
        {name: ReadOnlyRegistry(p) for name, p in shipped_roots().items() if p.resolve() != registry.root.resolve()},
    )


def ids(metas: Iterable[ArtefactMeta]) -> list[str]:
    return [m.id for m in metas]

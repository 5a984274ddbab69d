"""What the registry stores on disk: the pydantic models and the helpers that write the files.

A registry is a directory::

    <root>/registry.db          SQLite index (one row per artefact, see ``INDEX_COLUMNS``)
    <root>/<id>/meta.json       an ``ArtefactMeta``: provenance, config, metrics, curve, file hashes
    <root>/<id>/...             the files listed in ``meta.files`` (name -> sha256)
    <root>/.tmp-<uuid>/         a registration in progress (or interrupted: harmless, never indexed)
    <root>/.trash-<id>-<uuid>/  an artefact being deleted after its row left the index
    <root>/.removing-<id>       marks a removal in progress: ``pending`` (the index row decides) or
                                ``committed`` (its folder must not be re-adopted)

Ids are a kind prefix and a per-kind counter that never goes back: ``r1, r2, ...`` for rewards,
``t1, ...`` for transfer runs (a policy trained from scratch on a reward), ``p1, ...`` for policies.

A reward artefact holds ``reward.safetensors`` (the ``RewardNet`` weights), ``spec.json`` (its
``RewardSpec``) and ``reward.pt2``: a ``torch.export`` program, so
``torch.export.load(path).module()(states)`` maps float32 or float64 states, (N, obs_dim) or one
(obs_dim,), to rewards with plain torch (``portable.py``; artefacts written before it take (N,
obs_dim) float32 only).
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import os
import re
import shutil
import subprocess
from collections.abc import Callable, Mapping
from datetime import datetime
from pathlib import Path
from typing import Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from bcirl_cli.errors import BcirlError
from bcirl_cli.util import package_version, sha256_file, utc_now  # noqa: F401 (re-exported)

FORMAT_VERSION = 1

Kind = Literal["reward", "transfer", "policy"]
PREFIX: dict[str, str] = {"reward": "r", "transfer": "t", "policy": "p"}
KIND_OF_PREFIX: dict[str, str] = {v: k for k, v in PREFIX.items()}
ID_RE = re.compile(r"([rtp])([1-9][0-9]*)")

META_FILE = "meta.json"
REWARD_WEIGHTS = "reward.safetensors"
REWARD_SPEC = "spec.json"
REWARD_PT2 = "reward.pt2"
REWARD_FILES = (REWARD_WEIGHTS, REWARD_SPEC, REWARD_PT2)

REMOVAL_PENDING = b"pending"
REMOVAL_COMMITTED = b"committed"

_SHA_RE = re.compile(r"^[0-9a-f]{64}$")


def parse_id(artefact_id: str) -> tuple[str, int] | None:
    """``"r12" -> ("reward", 12)``; None when the string is not an artefact id."""
    m = ID_RE.fullmatch(artefact_id) if isinstance(artefact_id, str) else None  # "r1\n" is not r1
    return (KIND_OF_PREFIX[m.group(1)], int(m.group(2))) if m else None


def id_number(artefact_id: str) -> int:
    """``"r12" -> 12``, for an id already known to be one (ValueError if it is not)."""
    parsed = parse_id(artefact_id)
    if parsed is None:
        raise ValueError(f"not an artefact id: {artefact_id!r}")
    return parsed[1]


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def config_hash(config: BaseModel | dict[str, Any], *, observing: bool = False) -> str:
    """sha256 of the canonical JSON of a config: equal configs give equal hashes.

    A run's identity leaves out the settings that only observe it (``config.OBSERVING_KEYS``, the
    reward probe): runs that differ in them learn the same bytes, so either is found and reused as
    the other. ``observing=True`` hashes them too (a checkpoint resumes only the same curve), all
    but when checkpoints are taken (``config.UNSEEN_KEYS``).
    """
    from bcirl_cli.config import OBSERVING_KEYS, UNSEEN_KEYS

    data = config.model_dump(mode="json") if isinstance(config, BaseModel) else config
    left_out = UNSEEN_KEYS if observing else OBSERVING_KEYS
    data = {k: v for k, v in data.items() if k not in left_out}
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


# -- writing artefact files (used by bcirl_cli.registry.core) -----------------------------------------
FileSource = Union[bytes, Path, Callable[[Path], None]]
"""Contents of an extra artefact file: raw bytes, a file to copy, or a function writing the path."""

_NAME_PART = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@functools.lru_cache(maxsize=1)
def git_revision() -> str | None:
    """Best effort: the commit of the package's source tree, None when it is not a git checkout."""
    pkg = Path(__file__).resolve().parents[1]  # the bcirl_cli package folder
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # read-only: never touch the git index

    def git(*args: str) -> str:
        out = subprocess.run(["git", "-C", str(pkg), *args], capture_output=True, text=True, timeout=10, env=env)
        if out.returncode:
            raise OSError(out.stderr)
        return out.stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() / pkg.name != pkg:
            return None  # installed inside some other repository's tree
        rev = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".")
        return rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def check_name(name: str) -> str:
    parts = name.split("/")
    if len(name) > 200 or not all(_NAME_PART.match(p) for p in parts) or name == META_FILE:
        raise BcirlError(f"invalid artefact file name {name!r} (use letters, digits, '.', '_', '-' and '/')")
    return name


def fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError:  # some filesystems cannot fsync directories
        pass
    finally:
        os.close(fd)


def check_writable(folder: Path, what: str) -> None:
    """``folder`` exists (or can be made) and takes a new file: checked before a long run, not after."""
    import uuid

    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise BcirlError(f"folder {folder} is not writable ({e.strerror or e}); nothing was run", field=what) from None


def json_data(value: Any, what: str) -> Any:
    try:
        return json.loads(canonical_json(value))
    except (TypeError, ValueError) as e:
        raise BcirlError(f"{what} is not JSON-serialisable: {e}") from None


def clean_metrics(metrics: Mapping[str, Any]) -> dict[str, float | None]:
    """Numbers (python, numpy or 0-d tensors) as floats; NaN and infinities as None."""
    out: dict[str, float | None] = {}
    for k, v in metrics.items():
        try:
            x = None if v is None else float(v)
        except (TypeError, ValueError):
            raise BcirlError(f"metric {k!r} is not a number: {v!r}") from None
        out[str(k)] = x if x is None or math.isfinite(x) else None
    return out


def write_reward(reward: Any, folder: Path) -> None:
    """reward.safetensors + spec.json + reward.pt2 (torch.export, any batch: portable.py)."""
    import torch
    from safetensors.torch import save

    from bcirl_cli.registry.portable import export_reward
    from bcirl_cli.rl.nets import RewardNet

    if not isinstance(reward, RewardNet):
        raise BcirlError(f"reward must be a bcirl_cli.rl.nets.RewardNet, got {type(reward).__name__}")
    net = copy.deepcopy(reward).to("cpu", torch.float32).eval()
    # bytes written here, not safetensors' save_file, which creates the file 0600 whatever the umask
    (folder / REWARD_WEIGHTS).write_bytes(save({k: v.detach().contiguous() for k, v in net.state_dict().items()}))
    (folder / REWARD_SPEC).write_text(net.spec.model_dump_json(indent=2) + "\n")
    export_reward(net, obs_dim=net.spec.obs_dim, path=folder / REWARD_PT2)


def write_file(path: Path, source: FileSource, name: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(source, (bytes, bytearray, memoryview)):
        path.write_bytes(bytes(source))
    elif isinstance(source, Path):
        if not source.is_file():
            raise BcirlError(f"artefact file {name!r}: {source} does not exist")
        shutil.copyfile(source, path)
    elif callable(source):
        source(path)
        if not path.is_file():
            raise BcirlError(f"artefact file {name!r}: the writer did not create it")
    else:
        raise BcirlError(f"artefact file {name!r}: expected bytes, a Path or a callable, got {type(source).__name__}")


def first_error(e: ValidationError) -> str:
    err = e.errors()[0]
    loc = ".".join(str(x) for x in err["loc"])
    return f"{loc + ': ' if loc else ''}{err['msg']}"


class ArtefactMeta(BaseModel):
    """``<root>/<id>/meta.json``: everything known about one artefact."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    format: int = FORMAT_VERSION
    id: str
    kind: Kind
    env: str = Field(min_length=1)
    method: str = Field(min_length=1)
    created_at: str  # ISO 8601, UTC
    seed: int | None = None
    config: dict[str, Any] = {}  # the full pydantic config, dumped to JSON types
    config_hash: str  # config_hash(config); lets ``reproduce`` find runs with the same config
    demos: str | None = None  # demonstrations used (path as given)
    demos_sha256: str | None = None
    package_version: str
    git_revision: str | None = None  # of the package source, "+dirty" when it had local edits
    metrics: dict[str, float | None] = {}  # non-finite values are stored as None
    curve: list[dict[str, Any]] = []  # e.g. [{"step": 1280, "distance": 0.9}, ...]
    parent: str | None = None  # transfer -> its reward; reward -> e.g. the policy it came from
    info: dict[str, Any] = {}  # free-form JSON details (e.g. the test distribution of a transfer)
    files: dict[str, str] = {}  # file name (relative, "/"-separated) -> sha256

    @field_validator("metrics", mode="before")
    @classmethod
    def _finite(cls, v: Any) -> Any:
        if isinstance(v, dict):
            return {k: (None if isinstance(x, float) and not math.isfinite(x) else x) for k, x in v.items()}
        return v

    @field_validator("created_at")
    @classmethod
    def _iso(cls, v: str) -> str:
        t = datetime.fromisoformat(v)
        offset = t.utcoffset()
        if offset is None or offset.total_seconds() != 0:
            raise ValueError(f"created_at must be an ISO time in UTC, got {v!r}")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> "ArtefactMeta":
        parsed = parse_id(self.id)
        if parsed is None or parsed[0] != self.kind:
            raise ValueError(f"id {self.id!r} is not a valid id for a {self.kind} (prefix {PREFIX[self.kind]!r})")
        # reach:r1: a shipped parent (shipped.py)
        if self.parent is not None and parse_id(self.parent.rpartition(":")[2]) is None:
            raise ValueError(f"parent {self.parent!r} is not an artefact id")
        for sha in [*self.files.values(), self.config_hash, *([self.demos_sha256] if self.demos_sha256 else [])]:
            if not _SHA_RE.match(sha):
                raise ValueError(f"{sha!r} is not a sha256 hex digest")
        return self


class Problem(BaseModel):
    """One finding of ``Registry.verify``."""

    model_config = ConfigDict(frozen=True)
    severity: Literal["error", "warning"]
    id: str | None = None
    file: str | None = None
    message: str

    def __str__(self) -> str:
        where = ": ".join(x for x in (self.id, self.file) if x)
        return f"{self.severity}: {where + ': ' if where else ''}{self.message}"


# Columns of the SQLite ``artefacts`` table (the index; meta.json is the full record).
INDEX_COLUMNS: dict[str, type] = {
    "id": str,
    "kind": str,
    "num": int,  # the counter part of the id, for ordering
    "env": str,
    "method": str,
    "seed": int,
    "created_at": str,
    "parent": str,
    "config_hash": str,
    "metrics": str,  # JSON
    "path": str,  # folder, relative to the registry root
    "meta_sha256": str,  # of meta.json, so a damaged meta is detected too
}

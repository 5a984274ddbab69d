"""Expert demonstrations on disk: one HDF5 file per demo set (format ``bcirl-demos``, version 1).

Layout::

    /                      attributes: format, format_version, env_id, dist, seed, expert_metric,
                           expert_metric_name, package_version, created_at, num_episodes, obs_dim,
                           act_dim, action_handling, optional expert (JSON)
    /episodes/000000/      observations (T, obs_dim) f32, actions (T, act_dim) f32,
                           next_observations (T, obs_dim) f32, rewards (T,) f32, terminals (T,) bool,
                           policy_means (T, act_dim) f32
    /episodes/000001/ ...

``actions`` are what the environment executed: the deterministic expert's command clipped to the
action box [-1, 1]. The expert's unclipped Gaussian mean is kept apart in ``policy_means``, so a
behaviour-cloning loss on ``actions`` compares like with like (the authors' release stored raw means
up to 2.7 while the env clipped them to 1). :func:`read_demos` rejects any action outside [-1, 1].
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from bcirl_cli.errors import BcirlError
from bcirl_cli.util import package_version, sha256_file, utc_now

FORMAT = "bcirl-demos"
FORMAT_VERSION = 1
ACTION_HANDLING = "clipped-to-action-space"
ACTION_LOW, ACTION_HIGH = -1.0, 1.0
#: bounds checked before any dataset is read, so a file's size claims cannot exhaust memory
MAX_EPISODES = 100_000
#: no state, reward or action of these tasks comes near this; larger values are damage
MAX_ABS_VALUE = 1e6

#: per-episode datasets: name -> (kind, trailing shape key); kind "float" is stored as float32
EPISODE_DATASETS: dict[str, tuple[str, str | None]] = {
    "observations": ("float", "obs_dim"),
    "actions": ("float", "act_dim"),
    "next_observations": ("float", "obs_dim"),
    "rewards": ("float", None),
    "terminals": ("bool", None),
    "policy_means": ("float", "act_dim"),
}


class DemoAttrs(BaseModel):
    """File-level attributes of a demo set."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    format: Literal["bcirl-demos"] = FORMAT
    format_version: Literal[1] = FORMAT_VERSION
    env_id: str
    dist: str
    seed: int
    #: the expert's mean task metric on these episodes (e.g. mean final distance)
    expert_metric: float
    expert_metric_name: str = "final distance"
    package_version: str = Field(default_factory=package_version)
    created_at: str = Field(default_factory=utc_now)  # ISO-8601, UTC
    num_episodes: int  # checked against the episodes (at least one)
    obs_dim: int = Field(ge=1)
    act_dim: int = Field(ge=1)
    action_handling: str = ACTION_HANDLING
    #: how the expert was trained (stored in the file as a JSON string)
    expert: dict[str, Any] | None = None


def _as_tensor(x: Any, dtype: torch.dtype) -> torch.Tensor:
    if isinstance(x, torch.Tensor):
        return x.detach().to(device="cpu", dtype=dtype)
    return torch.as_tensor(np.asarray(x)).to(dtype)


@dataclass(frozen=True)
class Episode:
    """One expert episode; arrays (numpy or torch) are stored as CPU tensors, float32 / bool."""

    observations: torch.Tensor  # (T, obs_dim)
    actions: torch.Tensor  # (T, act_dim), clipped to [-1, 1]: what the env executed
    next_observations: torch.Tensor  # (T, obs_dim)
    rewards: torch.Tensor  # (T,)
    terminals: torch.Tensor  # (T,) bool
    policy_means: torch.Tensor  # (T, act_dim), the expert's unclipped Gaussian mean

    def __post_init__(self) -> None:
        for name, (kind, _) in EPISODE_DATASETS.items():
            dtype = torch.bool if kind == "bool" else torch.float32
            object.__setattr__(self, name, _as_tensor(getattr(self, name), dtype))

    def __len__(self) -> int:
        return int(self.observations.shape[0])


@dataclass(frozen=True)
class DemoSet:
    """Episodes plus file attributes; ``path`` and ``sha256`` are set by :func:`read_demos`."""

    episodes: tuple[Episode, ...]
    attrs: DemoAttrs
    path: Path | None = field(default=None, compare=False)
    sha256: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "episodes", tuple(self.episodes))
        problem = _find_problem(self.episodes, self.attrs, self.attrs.obs_dim, self.attrs.act_dim)
        if problem is not None:
            raise ValueError(f"inconsistent demo set: {problem}")

    @classmethod
    def build(
        cls,
        episodes: list[Episode] | tuple[Episode, ...],
        *,
        env_id: str,
        dist: str,
        seed: int,
        expert_metric: float,
        expert_metric_name: str = "final distance",
        expert: dict[str, Any] | None = None,
    ) -> DemoSet:
        """A demo set whose counts and sizes are taken from the episodes themselves."""
        episodes = tuple(episodes)
        if not episodes:
            raise ValueError("a demo set needs at least one episode")
        attrs = DemoAttrs(
            env_id=env_id,
            dist=dist,
            seed=seed,
            expert_metric=expert_metric,
            expert_metric_name=expert_metric_name,
            num_episodes=len(episodes),
            obs_dim=int(episodes[0].observations.shape[-1]),
            act_dim=int(episodes[0].actions.shape[-1]),
            expert=expert,
        )
        return cls(episodes=episodes, attrs=attrs)

    @property
    def num_transitions(self) -> int:
        return sum(len(ep) for ep in self.episodes)

    def transitions(self) -> dict[str, torch.Tensor]:
        """All episodes concatenated: obs, actions, next_obs, rewards, terminals."""
        cat = lambda name: torch.cat([getattr(ep, name) for ep in self.episodes])  # noqa: E731
        return {
            "obs": cat("observations"),
            "actions": cat("actions"),
            "next_obs": cat("next_observations"),
            "rewards": cat("rewards"),
            "terminals": cat("terminals"),
        }


def _episode_name(i: int) -> str:
    return f"{i:06d}"


# -- validation shared by reader and writer ---------------------------------------------------
def _find_problem(
    episodes: tuple[Episode, ...], attrs: DemoAttrs, obs_dim: int, act_dim: int
) -> str | None:
    """First thing wrong with a demo set, as a short phrase, or None."""
    if not episodes:
        return "it holds no episodes"
    if attrs.num_episodes != len(episodes):
        return f"attribute num_episodes is {attrs.num_episodes} but it holds {len(episodes)} episodes"
    if attrs.obs_dim != obs_dim:
        return f"observations have size {attrs.obs_dim}, expected {obs_dim} for env {attrs.env_id!r}"
    if attrs.act_dim != act_dim:
        return f"actions have size {attrs.act_dim}, expected {act_dim} for env {attrs.env_id!r}"
    if not math.isfinite(attrs.expert_metric):
        return f"attribute expert_metric is {attrs.expert_metric}"
    dims = {"obs_dim": obs_dim, "act_dim": act_dim}
    for i, ep in enumerate(episodes):
        where = f"episode {_episode_name(i)}"
        length = len(ep)
        if ep.observations.ndim != 2 or length < 1:
            return f"{where}: observations must have shape (T, {obs_dim}) with T >= 1"
        for name, (kind, dim_key) in EPISODE_DATASETS.items():
            x = getattr(ep, name)
            want = (length,) if dim_key is None else (length, dims[dim_key])
            if tuple(x.shape) != want:
                noun = "observation" if dim_key == "obs_dim" else "action"
                if x.ndim == 2 and x.shape[0] == length and dim_key is not None:
                    return f"{where}: {name} have {noun} size {x.shape[1]}, expected {dims[dim_key]}"
                return f"{where}: {name} has shape {tuple(x.shape)}, expected {want} (inconsistent lengths)"
            if kind == "float" and not bool(torch.isfinite(x).all()):
                bad = "NaN" if bool(torch.isnan(x).any()) else "inf"
                return f"{where}: {name} contains {bad}"
        a = ep.actions
        if bool(((a < ACTION_LOW) | (a > ACTION_HIGH)).any()):
            return (
                f"{where}: actions must lie in the action space [{ACTION_LOW:g}, {ACTION_HIGH:g}] "
                f"(found {float(a.min()):.4g} .. {float(a.max()):.4g}); store the clipped actions "
                "the env executed, not the raw policy means"
            )
    return None


# -- writing ------------------------------------------------------------------------------------
def write_demos(path: Path, demo_set: DemoSet) -> None:
    """Write ``demo_set`` to ``path`` atomically (temp file in the same folder, then rename)."""
    import h5py

    path = Path(path)
    attrs = demo_set.attrs
    problem = _find_problem(demo_set.episodes, attrs, attrs.obs_dim, attrs.act_dim)
    if problem is not None:
        raise BcirlError(f"refusing to write demos {path}: {problem}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with h5py.File(tmp, "w") as f:
            for key, value in attrs.model_dump().items():
                if key == "expert":
                    if value is not None:
                        f.attrs["expert"] = json.dumps(value, sort_keys=True)
                    continue
                f.attrs[key] = value
            group = f.create_group("episodes")
            for i, ep in enumerate(demo_set.episodes):
                g = group.create_group(_episode_name(i))
                for name, (kind, _) in EPISODE_DATASETS.items():
                    dtype = np.bool_ if kind == "bool" else np.float32
                    g.create_dataset(name, data=getattr(ep, name).numpy().astype(dtype))
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; demo files are ordinary data
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


# -- reading ------------------------------------------------------------------------------------
#: every attribute but ``expert`` must be present in a file (defaults apply only in memory)
_REQUIRED_ATTRS = tuple(name for name in DemoAttrs.model_fields if name != "expert")


def _plain(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _read_attrs(f: Any, where: str) -> DemoAttrs:
    raw = {key: _plain(f.attrs[key]) for key in f.attrs.keys()}
    fmt = raw.get("format")
    if fmt is None:
        raise BcirlError(f"{where} is not a bcirl demos file: it has no 'format' attribute")
    if fmt != FORMAT:
        raise BcirlError(f"{where} is not a bcirl demos file: format is {fmt!r}, expected {FORMAT!r}")
    version = raw.get("format_version")
    if type(version) is not int or version != FORMAT_VERSION:  # 1.0 or True is not version 1
        raise BcirlError(
            f"{where}: unsupported format_version {version!r} (this bcirl reads version {FORMAT_VERSION})"
        )
    missing = [name for name in _REQUIRED_ATTRS if name not in raw]
    if missing:
        raise BcirlError(f"{where} is malformed: missing attribute(s) {', '.join(missing)}")
    if "expert" in raw:
        try:
            raw["expert"] = json.loads(raw["expert"])
        except (TypeError, ValueError):
            raise BcirlError(f"{where} is malformed: attribute 'expert' is not valid JSON") from None
    known = set(DemoAttrs.model_fields)  # attributes added by later writers are ignored
    try:
        return DemoAttrs.model_validate({k: v for k, v in raw.items() if k in known})
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"]) or "attributes"
        raise BcirlError(f"{where} is malformed: attribute {loc}: {err['msg']}") from None


def _read_episodes(f: Any, where: str, *, obs_dim: int, act_dim: int, horizon: int | None) -> tuple[Episode, ...]:
    """Every episode, after checking each dataset's shape and type against the layout (and the env's
    horizon) from its header alone: nothing is read that the layout does not allow."""
    import h5py

    group = f.get("episodes")
    if group is None:
        raise BcirlError(f"{where} is malformed: it has no 'episodes' group")
    if not isinstance(group, h5py.Group):
        raise BcirlError(f"{where} is malformed: 'episodes' is not a group")
    if len(group) > MAX_EPISODES:
        raise BcirlError(f"{where} is malformed: {len(group)} episodes, more than the {MAX_EPISODES} allowed")
    names = sorted(group.keys())
    expected = [_episode_name(i) for i in range(len(names))]
    if names != expected:
        odd = next(n for n, e in zip(names, expected) if n != e)
        raise BcirlError(
            f"{where} is malformed: episode groups must be named 000000, 000001, ...; found {odd!r}"
        )
    episodes = []
    for name in names:
        g = group[name]
        if not isinstance(g, h5py.Group):
            raise BcirlError(f"{where} is malformed: episodes/{name} is not a group")
        arrays: dict[str, np.ndarray] = {}
        for ds_name, (kind, _) in EPISODE_DATASETS.items():
            ds = g.get(ds_name)
            if ds is None or not isinstance(ds, h5py.Dataset):
                raise BcirlError(f"{where} is malformed: episode {name} has no dataset {ds_name!r}")
            dim = EPISODE_DATASETS[ds_name][1]
            length = ds.shape[0] if len(ds.shape) >= 1 else None
            if horizon is not None and length != horizon:
                got = "a scalar" if length is None else f"{length} steps"
                raise BcirlError(f"{where} is malformed: episode {name} {ds_name} has {got}, expected {horizon} "
                                 "(inconsistent lengths: every episode lasts exactly the env's horizon)")
            want = (length,) if dim is None else (length, obs_dim if dim == "obs_dim" else act_dim)
            if len(ds.shape) == 2 and dim is not None and ds.shape[0] == length and ds.shape != want:
                noun = "observation" if dim == "obs_dim" else "action"
                raise BcirlError(f"{where} is malformed: episode {name} {ds_name} have {noun} size {ds.shape[1]}, "
                                 f"expected {want[1]}")
            if ds.shape != want or length is None or not 1 <= length <= 1_000_000:
                raise BcirlError(f"{where} is malformed: episode {name} {ds_name} has shape {ds.shape}, "
                                 f"expected {want}")
            if kind == "float" and (ds.dtype.kind != "f" or ds.dtype.itemsize > 8):
                raise BcirlError(f"{where} is malformed: episode {name} {ds_name} has type {ds.dtype}, "
                                 "expected float32 (the layout's float type)")
            data = np.asarray(ds[()])
            if kind == "bool":
                if data.dtype.kind not in "biu" or (data.dtype.kind != "b" and not np.isin(data, (0, 1)).all()):
                    raise BcirlError(f"{where} is malformed: episode {name} {ds_name} must be boolean")
                data = data.astype(np.bool_)
            else:
                if data.dtype.kind not in "fiu":
                    raise BcirlError(
                        f"{where} is malformed: episode {name} {ds_name} has non-numeric type {data.dtype}"
                    )
                with np.errstate(all="ignore"):
                    big = np.isfinite(data) & (np.abs(data) > MAX_ABS_VALUE)
                if big.any():
                    raise BcirlError(f"{where} is malformed: episode {name} {ds_name} holds {data[big].flat[0]:.3g}; "
                                     f"values beyond +-{MAX_ABS_VALUE:g} are not plausible for any task here")
                data = data.astype(np.float32)
            arrays[ds_name] = data
        episodes.append(Episode(**arrays))
    return tuple(episodes)


def read_demos(path: Path, *, env: str | None = None) -> DemoSet:
    """Read and validate a demo file; any problem raises :class:`BcirlError` naming the file.

    With ``env``, the file must hold demos of that env and match its observation and action sizes.
    """
    import h5py

    path = Path(path)
    where = f"demos file {path}"
    if not path.exists():
        raise BcirlError(f"{where} does not exist")
    if not path.is_file():
        raise BcirlError(f"{where} is not a file")
    from bcirl_cli.envs import ENVS, env_class

    expected = env_class(env) if env is not None else None
    try:
        is_hdf5 = h5py.is_hdf5(path)
    except OSError:
        is_hdf5 = False
    if not is_hdf5:
        raise BcirlError(f"{where} is not an HDF5 file")
    try:
        with h5py.File(path, "r") as f:
            attrs = _read_attrs(f, where)
            if expected is not None and attrs.env_id != expected.env_id:
                raise BcirlError(f"{where} holds demos for env {attrs.env_id!r}, not {expected.env_id!r}")
            cls = expected or ENVS.get(attrs.env_id)  # the layout's bounds come from the env
            if cls is not None:
                for what, have, want in (("observations", attrs.obs_dim, cls.obs_dim), ("actions", attrs.act_dim, cls.act_dim)):
                    if have != want:
                        raise BcirlError(f"{where}: {what} have size {have}, expected {want} for env {cls.env_id!r}")
            episodes = _read_episodes(f, where, obs_dim=cls.obs_dim if cls else attrs.obs_dim,
                                      act_dim=cls.act_dim if cls else attrs.act_dim,
                                      horizon=cls.horizon if cls and not getattr(cls, "variable_length", False)
                                      else None)
    except BcirlError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise BcirlError(f"{where} could not be read as HDF5: {exc}") from None
    obs_dim = expected.obs_dim if expected is not None else attrs.obs_dim
    act_dim = expected.act_dim if expected is not None else attrs.act_dim
    problem = _find_problem(episodes, attrs, obs_dim, act_dim)
    if problem is not None:
        raise BcirlError(f"{where}: {problem}")
    return DemoSet(episodes=episodes, attrs=attrs, path=path, sha256=sha256_file(path))


__all__ = [
    "ACTION_HANDLING",
    "FORMAT",
    "FORMAT_VERSION",
    "DemoAttrs",
    "DemoSet",
    "Episode",
    "read_demos",
    "sha256_file",
    "write_demos",
]

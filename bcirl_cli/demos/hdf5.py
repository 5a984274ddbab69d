"""Expert demonstrations on disk: one HDF5 file per demo set (format ``bcirl-demos``, version 1).

Layout::

    /                      attributes: format, format_version, env_id, dist, seed, expert_metric,
                           expert_metric_name, package_version, created_at, num_episodes, obs_dim,
                           act_dim, action_handling, optional expert (JSON)
    /episodes/000000/      observations (T, obs_dim) f32, actions (T, act_dim) f32,
                           next_observations (T, obs_dim) f32, rewards (T,) f32, terminals (T,) bool,
                           policy_means (T, act_dim) f32
    /episodes/000001/ ...

What a valid demo set is (attributes, episodes, the checks) is in ``demos/layout.py``; this
module reads and writes the file, atomically, checking both ways. :func:`read_demos` rejects any
action outside [-1, 1].
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from bcirl_cli.demos.layout import (
    ACTION_HANDLING,
    EPISODE_DATASETS,
    FORMAT,
    FORMAT_VERSION,
    MAX_ABS_VALUE,
    MAX_ATTR_BYTES,
    MAX_ATTRS,
    MAX_EPISODES,
    DemoAttrs,
    DemoSet,
    Episode,
    episode_name,
    find_problem,
)
from bcirl_cli.errors import BcirlError
from bcirl_cli.util import sha256_file


# -- writing ------------------------------------------------------------------------------------
def write_demos(path: Path, demo_set: DemoSet) -> None:
    """Write ``demo_set`` to ``path`` atomically (temp file in the same folder, then rename)."""
    import h5py

    path = Path(path)
    attrs = demo_set.attrs
    problem = find_problem(demo_set.episodes, attrs, attrs.obs_dim, attrs.act_dim)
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
                g = group.create_group(episode_name(i))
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


def _read_attr(f: Any, key: str, where: str) -> Any:
    """One attribute, bounded: a fixed-size one by its stored size before it is read, a string
    (variable-length: its size is known only once read) before it is parsed."""
    import h5py

    size = h5py.h5a.open(f.id, key.encode()).get_storage_size()
    value = _plain(f.attrs[key]) if size <= MAX_ATTR_BYTES else None
    if value is None or (isinstance(value, str) and len(value.encode()) > MAX_ATTR_BYTES):
        size = size if value is None else len(value.encode())
        raise BcirlError(
            f"{where} is malformed: attribute {key!r} holds {size:,} bytes, more than the {MAX_ATTR_BYTES:,} allowed"
        )
    return value


def _read_attrs(f: Any, where: str) -> DemoAttrs:
    keys = list(f.attrs.keys())
    if len(keys) > MAX_ATTRS:
        raise BcirlError(f"{where} is malformed: {len(keys)} attributes, more than the {MAX_ATTRS} allowed")
    raw = {key: _read_attr(f, key, where) for key in keys}
    fmt = raw.get("format")
    if fmt is None:
        raise BcirlError(f"{where} is not a bcirl demos file: it has no 'format' attribute")
    if fmt != FORMAT:
        raise BcirlError(f"{where} is not a bcirl demos file: format is {fmt!r}, expected {FORMAT!r}")
    version = raw.get("format_version")
    if type(version) is not int or version != FORMAT_VERSION:  # 1.0 or True is not version 1
        raise BcirlError(f"{where}: unsupported format_version {version!r} (this bcirl reads version {FORMAT_VERSION})")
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


def _open(gid: Any, name: str, kind: type, what: str, where: str) -> Any:
    """The object ``name`` of the group ``gid``, refused unless it is a ``kind`` (low-level h5py: no
    high-level wrapper object for each of a many-episode file's datasets)."""
    import h5py

    key = name.encode()
    obj = h5py.h5o.open(gid, key) if key in gid else None
    if not isinstance(obj, kind):
        raise BcirlError(f"{where} is malformed: {what}")
    return obj


def _read_episodes(
    f: Any, where: str, *, obs_dim: int, act_dim: int, horizon: int | None, obs_bound: float | None
) -> tuple[Episode, ...]:
    """Every episode, after checking each dataset's shape and type against the layout (and the env's
    horizon) from its header alone: nothing is read that the layout does not allow. The datasets'
    types are exactly the layout's (float32, bool): another type is a writer the layout does not know."""
    import h5py

    if b"episodes" not in f.id:
        raise BcirlError(f"{where} is malformed: it has no 'episodes' group")
    group = _open(f.id, "episodes", h5py.h5g.GroupID, "'episodes' is not a group", where)
    count = group.get_num_objs()
    if count > MAX_EPISODES:
        raise BcirlError(f"{where} is malformed: {count} episodes, more than the {MAX_EPISODES} allowed")
    names = sorted(group.get_objname_by_idx(i).decode("utf-8", errors="replace") for i in range(count))
    expected = [episode_name(i) for i in range(len(names))]
    if names != expected:
        odd = next(n for n, e in zip(names, expected) if n != e)
        raise BcirlError(f"{where} is malformed: episode groups must be named 000000, 000001, ...; found {odd!r}")
    episodes = []
    for name in names:
        g = _open(group, name, h5py.h5g.GroupID, f"episodes/{name} is not a group", where)
        arrays: dict[str, np.ndarray] = {}
        for ds_name, (kind, dim) in EPISODE_DATASETS.items():
            ds = _open(g, ds_name, h5py.h5d.DatasetID, f"episode {name} has no dataset {ds_name!r}", where)
            shape = tuple(ds.shape)
            length = shape[0] if len(shape) >= 1 else None
            if horizon is not None and length != horizon:
                got = "a scalar" if length is None else f"{length} steps"
                raise BcirlError(
                    f"{where} is malformed: episode {name} {ds_name} has {got}, expected {horizon} "
                    "(inconsistent lengths: every episode lasts exactly the env's horizon)"
                )
            want: tuple[int | None, ...] = (
                (length,) if dim is None else (length, obs_dim if dim == "obs_dim" else act_dim)
            )
            if len(shape) == 2 and dim is not None and shape[0] == length and shape != want:
                noun = "observation" if dim == "obs_dim" else "action"
                raise BcirlError(
                    f"{where} is malformed: episode {name} {ds_name} have {noun} size {shape[1]}, expected {want[1]}"
                )
            if shape != want or length is None or not 1 <= length <= 1_000_000:
                raise BcirlError(f"{where} is malformed: episode {name} {ds_name} has shape {shape}, expected {want}")
            dtype = ds.dtype
            layout = np.dtype(np.bool_) if kind == "bool" else np.dtype(np.float32)
            if dtype.kind != layout.kind or dtype.itemsize != layout.itemsize:  # any byte order
                raise BcirlError(
                    f"{where} is malformed: episode {name} {ds_name} has type {dtype}, expected {layout} "
                    "(the layout's type, as write_demos writes it)"
                )
            data = np.empty(shape, dtype=layout)
            ds.read(h5py.h5s.ALL, h5py.h5s.ALL, data)
            if kind == "float":
                bound = obs_bound if ds_name.endswith("observations") and obs_bound is not None else MAX_ABS_VALUE
                with np.errstate(all="ignore"):
                    big = np.isfinite(data) & (np.abs(data) > bound)
                if big.any():
                    why = (
                        f"outside the env's observations (+-{bound:g})"
                        if bound != MAX_ABS_VALUE
                        else f"values beyond +-{MAX_ABS_VALUE:g} are not plausible for any task here"
                    )
                    raise BcirlError(
                        f"{where} is malformed: episode {name} {ds_name} holds {data[big].flat[0]:.3g}; {why}"
                    )
            arrays[ds_name] = data
        episodes.append(Episode.of(**arrays))
    return tuple(episodes)


def read_demos(path: Path, *, env: str | None = None) -> DemoSet:
    """Read and validate a demo file; any problem raises :class:`BcirlError` naming the file.

    With ``env``, the file must hold demos of that env and match its observation and action sizes.
    """
    import h5py

    path = Path(path)
    where = f"demos file {path}"
    try:
        path.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise BcirlError(f"{where} is a loop of symbolic links") from None
        if path.is_symlink():
            raise BcirlError(f"{where} is a symbolic link to {os.readlink(path)}, which does not exist") from None
        raise BcirlError(f"{where} does not exist") from None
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
                for what, have, want in (
                    ("observations", attrs.obs_dim, cls.obs_dim),
                    ("actions", attrs.act_dim, cls.act_dim),
                ):
                    if have != want:
                        raise BcirlError(f"{where}: {what} have size {have}, expected {want} for env {cls.env_id!r}")
            episodes = _read_episodes(
                f,
                where,
                obs_dim=cls.obs_dim if cls else attrs.obs_dim,
                act_dim=cls.act_dim if cls else attrs.act_dim,
                horizon=cls.horizon if cls and not cls.variable_length else None,
                obs_bound=cls.obs_bound if cls else None,
            )
    except BcirlError:
        raise
    except (OSError, KeyError, ValueError, TypeError) as exc:
        raise BcirlError(f"{where} could not be read as HDF5: {exc}") from None
    obs_dim = expected.obs_dim if expected is not None else attrs.obs_dim
    act_dim = expected.act_dim if expected is not None else attrs.act_dim
    problem = find_problem(episodes, attrs, obs_dim, act_dim)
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

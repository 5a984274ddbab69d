"""Demos to and from Minari, the Farama datasets format (optional extra: ``pip install -e '.[minari]'``).

Only datasets already on this machine are read (``minari.load_dataset(..., download=False)``,
under ``MINARI_DATASETS_PATH`` or ``~/.minari/datasets``). The mapping is one to one:

==========================  ==============================================================
Minari episode              bcirl-demos episode
==========================  ==============================================================
observations (T+1, ...)     observations = [:-1], next_observations = [1:] (flattened)
actions (T, ...)            actions, mapped from the env's box onto [-1, 1] (float64 math)
rewards, terminations       rewards, terminals
truncations                 implied: an episode that does not terminate was truncated
==========================  ==============================================================

``policy_means`` (which Minari does not have) are the actions on import. Imported demos pass the
layout's checks (shapes, finite values, actions within the env's box); export writes raw arrays
(no JPEG encoding) so an import of an export returns the same arrays.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from bcirl_cli.demos.layout import DemoSet, Episode
from bcirl_cli.errors import BcirlError
from bcirl_cli.util import GYM_PREFIX

PREFIX = "minari:"


def _minari():
    try:
        import minari
    except ImportError:
        raise BcirlError("Minari demos need the minari package: pip install -e '.[minari]'") from None
    return minari


def is_minari(ref: str | Path | None) -> bool:
    return ref is not None and str(ref).startswith(PREFIX)


def dataset_id(ref: str | Path) -> str:
    did = str(ref).removeprefix(PREFIX).strip()
    if not did:
        raise BcirlError(f"{ref}: expected minari:DATASET_ID, e.g. minari:mujoco/pusher/expert-v0", field="demos")
    return did


def cache_path(root: Path, did: str) -> Path:
    """Where a learn run keeps the HDF5 it converted a dataset to (inside the registry root)."""
    return Path(root) / "demos" / f"minari-{re.sub(r'[^A-Za-z0-9._-]+', '-', did).strip('-')}.h5"


def materialise(root: Path, ref: str, *, env: str) -> Path:
    """The HDF5 file (in ``root``/demos) holding dataset ``ref`` for ``env``; written only when missing or
    different, so the same dataset keeps the same file (and sha256) from run to run."""
    from bcirl_cli.demos.hdf5 import read_demos, write_demos

    did = dataset_id(ref)
    demo_set, _ = import_minari(did, env=env)
    path = cache_path(root, did)
    if path.is_file():
        try:
            old = read_demos(path, env=env)
        except BcirlError:
            old = None
        if old is not None and _same(old, demo_set):
            return path
    write_demos(path, demo_set)
    return path


def _same(a: DemoSet, b: DemoSet) -> bool:
    import torch

    return len(a.episodes) == len(b.episodes) and all(
        torch.equal(getattr(x, f), getattr(y, f))
        for x, y in zip(a.episodes, b.episodes)
        for f in ("observations", "actions", "next_observations", "rewards", "terminals", "policy_means")
    )


def load_local(did: str):
    """The locally installed dataset ``did``; a one-line error when it is not installed."""
    minari = _minari()
    from minari.storage import get_dataset_path

    where = get_dataset_path(did)
    if not (Path(where) / "data").exists():
        raise BcirlError(
            f"minari:{did}: no such dataset installed locally (looked in {where.parent}); "
            "bcirl reads only local datasets: `minari download` it or set MINARI_DATASETS_PATH",
            field="demos",
        )
    try:
        return minari.load_dataset(did, download=False)
    except Exception as e:  # noqa: BLE001 - a damaged dataset folder
        raise BcirlError(f"minari:{did}: cannot be read: {type(e).__name__}: {e}", field="demos") from None


def _dataset_env(ds: Any) -> str | None:
    """The bcirl env name (gym:ID[kwargs]) of the env a dataset was recorded on, if it says."""
    from bcirl_cli.envs.gym_env import env_name

    spec = getattr(ds, "env_spec", None) or getattr(getattr(ds, "spec", None), "env_spec", None)
    if spec is None:
        return None
    import gymnasium as gym

    try:
        defaults = gym.spec(spec.id).kwargs
    except gym.error.Error:
        defaults = {}
    kwargs = {k: v for k, v in (spec.kwargs or {}).items() if k != "render_mode" and defaults.get(k, object()) != v}
    return env_name(spec.id, kwargs)


def import_minari(did: str, *, env: str | None = None) -> tuple[DemoSet, dict[str, Any]]:
    """A DemoSet holding dataset ``did`` (checked), and a report of the conversion."""
    from bcirl_cli.envs import env_class
    from bcirl_cli.envs.gym_env import GymEnv

    ds = load_local(did)
    where = f"minari:{did}"
    recorded = _dataset_env(ds)
    env = env or recorded
    if env is None:
        raise BcirlError(f"{where}: the dataset names no env; give one (gym:ID)", field="env")
    cls = env_class(env)
    if recorded is not None and issubclass(cls, GymEnv) and recorded.split("[")[0] != f"{GYM_PREFIX}{cls.make_id}":
        raise BcirlError(f"{where} was recorded on {recorded}, not {env}", field="env")
    box = cls if issubclass(cls, GymEnv) else None  # a gym env acts in its own box; a task here in [-1, 1]
    episodes: list[Episode] = []
    returns, worst, rounding = [], 0.0, 0.0
    for i, ep in enumerate(ds.iterate_episodes()):
        name = f"{where} episode {i}"
        obs = np.asarray(ep.observations)
        act = np.asarray(ep.actions)
        if not isinstance(ep.observations, np.ndarray) or not isinstance(ep.actions, np.ndarray):
            raise BcirlError(f"{name}: only array (Box) observations and actions can be imported")
        t = len(ep.rewards)
        obs = obs.reshape(obs.shape[0], -1)
        act = act.reshape(act.shape[0], -1)
        if obs.shape != (t + 1, cls.obs_dim) or act.shape != (t, cls.act_dim):
            raise BcirlError(
                f"{name}: observations {obs.shape} / actions {act.shape}, expected "
                f"({t + 1}, {cls.obs_dim}) / ({t}, {cls.act_dim}) for env {cls.env_id}"
            )
        for what, x in (("observations", obs), ("actions", act), ("rewards", np.asarray(ep.rewards))):
            if not np.isfinite(x).all():
                raise BcirlError(f"{name}: {what} contain {'NaN' if np.isnan(x).any() else 'inf'}")
        term, trunc = np.asarray(ep.terminations, bool), np.asarray(ep.truncations, bool)
        if (term[:-1] | trunc[:-1]).any():
            raise BcirlError(f"{name}: it terminates or is truncated before its last step")
        if box is not None:
            low, high = box.action_low, box.action_high
            if ((act < low) | (act > high)).any():
                raise BcirlError(
                    f"{name}: actions outside the env's action box [{low.tolist()}, {high.tolist()}] "
                    f"(found {act.min():.4g} .. {act.max():.4g})"
                )
            norm = np.clip(box.from_env_action(act), -1.0, 1.0).astype(np.float32)
            back = box.to_env_action(norm).astype(np.float32)  # what an export writes back
            worst = max(worst, float(np.abs(back - act.astype(np.float32)).max(initial=0.0)))
        else:
            norm = act.astype(np.float32)
        for x in (obs, act, np.asarray(ep.rewards)):  # the layout stores float32
            rounding = max(rounding, float(np.abs(x.astype(np.float32).astype(np.float64) - x).max(initial=0.0)))
        episodes.append(
            Episode.of(
                observations=obs[:-1],
                actions=norm,
                next_observations=obs[1:],
                rewards=np.asarray(ep.rewards),
                terminals=term,
                policy_means=norm,
            )
        )
        returns.append(float(np.sum(ep.rewards)))
    if not episodes:
        raise BcirlError(f"{where}: the dataset holds no episodes")
    info = {
        "source": "minari",
        "dataset_id": did,
        "recorded_env": recorded,
        "minari_version": str(getattr(ds.spec, "minari_version", "")),
        "algorithm_name": getattr(ds.spec, "algorithm_name", None),
    }
    try:
        demo_set = DemoSet.build(
            episodes,
            env_id=cls.env_id,
            dist="train",
            seed=0,
            expert_metric=float(np.mean(returns)),
            expert_metric_name="episode return",
            expert=info,
        )
    except ValueError as e:
        raise BcirlError(f"{where}: {e}") from None
    return demo_set, {
        "episodes": len(episodes),
        "env": cls.env_id,
        "mean_return": float(np.mean(returns)),
        "action_roundtrip_max_error": worst,
        "float32_rounding_max_error": rounding,
    }


def export_minari(demo_set: DemoSet, did: str, *, author: str | None = None) -> Any:
    """Write ``demo_set`` as a new local Minari dataset ``did`` (namespace/name-vN); actions in the env's units."""
    import gymnasium as gym

    minari = _minari()
    from minari.data_collector import EpisodeBuffer
    from minari.storage import get_dataset_path

    from bcirl_cli.envs import env_class
    from bcirl_cli.envs.gym_env import GymEnv

    if (Path(get_dataset_path(did)) / "data").exists():
        raise BcirlError(f"{did}: a local Minari dataset of that id exists already; choose another id", field="id")
    cls = env_class(demo_set.attrs.env_id)
    scale = getattr(cls, "to_env_action", None)
    buffers = []
    for i, ep in enumerate(demo_set.episodes):
        obs = np.concatenate([ep.observations.numpy(), ep.next_observations[-1:].numpy()])
        act = ep.actions.numpy()
        if scale is not None:
            act = scale(act).astype(np.float32)
        term = ep.terminals.numpy().astype(bool)
        trunc = np.zeros_like(term)
        trunc[-1] = not term[-1]
        buffers.append(
            EpisodeBuffer(
                id=i,
                observations=obs,
                actions=act,
                rewards=ep.rewards.numpy().tolist(),
                terminations=term.tolist(),
                truncations=trunc.tolist(),
            )
        )
    env: gym.Env | str  # a gym env made from its id, or a built-in task's gymnasium registration
    if issubclass(cls, GymEnv):
        env = gym.make(cls.make_id, **cls.base_kwargs)
        spaces: dict[str, Any] = {}
    else:  # a built-in task: its gymnasium registration and its [-1, 1] box
        env = cls.gym_id
        spaces = {
            "observation_space": gym.spaces.Box(-np.inf, np.inf, (cls.obs_dim,), np.float32),
            "action_space": gym.spaces.Box(-1.0, 1.0, (cls.act_dim,), np.float32),
        }
    import warnings

    algorithm = (demo_set.attrs.expert or {}).get("algorithm_name") or "bcirl expert"
    description = f"bcirl demos of {demo_set.attrs.env_id} (sha256 {demo_set.sha256 or 'unsaved'})"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # minari's advice on permalinks and emails
            return minari.create_dataset_from_buffers(
                did,
                buffers,
                env=env,
                algorithm_name=algorithm,
                author=author or "bcirl",
                description=description,
                jpeg_encoding=False,
                **spaces,
            )
    except ValueError as e:
        raise BcirlError(f"{did}: minari refused it: {e}", field="id") from None

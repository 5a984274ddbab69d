"""A demo set in memory and what makes it valid (format ``bcirl-demos``, version 1): the file's
attributes, its episodes, and the checks the reader and the writer (``demos/hdf5.py``) share.

``actions`` are what the environment executed: the deterministic expert's command clipped to the
action box [-1, 1]. The expert's unclipped Gaussian mean is kept apart in ``policy_means``, so a
behaviour-cloning loss on ``actions`` compares like with like (the authors' release stored raw means
up to 2.7 while the env clipped them to 1). Any action outside [-1, 1] is an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from bcirl_cli.util import package_version, utc_now

FORMAT: Final = "bcirl-demos"
FORMAT_VERSION: Final = 1
ACTION_HANDLING = "clipped-to-action-space"
ACTION_LOW, ACTION_HIGH = -1.0, 1.0
#: bounds checked before any dataset is read, so a file's size claims cannot exhaust memory; reading
#: is linear in the episodes (bench/demos_read.py: under 2 ms each, so the largest file in under a minute)
MAX_EPISODES = 20_000
#: no state, reward or action of these tasks comes near this; larger values are damage (an env
#: with bounded observations, ``obs_bound``, bounds its own more tightly)
MAX_ABS_VALUE = 1e6
#: a file's attributes, in number and in bytes each (the expert's training config is the largest,
#: under 2 KB); bounded so that a file cannot make its reader parse megabytes
MAX_ATTRS = 64
MAX_ATTR_BYTES = 64 * 1024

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

    @classmethod
    def of(cls, **arrays: Any) -> Episode:
        """An episode from numpy arrays or tensors, one per dataset of the layout (a reader's)."""
        return cls(
            **{
                name: _as_tensor(arrays[name], torch.bool if kind == "bool" else torch.float32)
                for name, (kind, _) in EPISODE_DATASETS.items()
            }
        )


@dataclass(frozen=True)
class DemoSet:
    """Episodes plus file attributes; ``path`` and ``sha256`` are set by :func:`read_demos`."""

    episodes: tuple[Episode, ...]
    attrs: DemoAttrs
    path: Path | None = field(default=None, compare=False)
    sha256: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "episodes", tuple(self.episodes))
        problem = find_problem(self.episodes, self.attrs, self.attrs.obs_dim, self.attrs.act_dim)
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


def episode_name(i: int) -> str:
    return f"{i:06d}"


def find_problem(episodes: tuple[Episode, ...], attrs: DemoAttrs, obs_dim: int, act_dim: int) -> str | None:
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
        where = f"episode {episode_name(i)}"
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
                f"(found {float(a.min()):.6g} .. {float(a.max()):.6g}); store the clipped actions "
                "the env executed, not the raw policy means"
            )
    return None

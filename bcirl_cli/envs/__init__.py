"""Environment registry: names used on the command line -> batched env classes."""

from __future__ import annotations

from typing import Any

from bcirl_cli.envs.base import BatchedEnv, SingleEnv, StepResult
from bcirl_cli.envs.fetch import FetchReachEnv
from bcirl_cli.envs.pointmass import PointMassEnv, PointMassObstacleEnv
from bcirl_cli.envs.trifinger import TriFingerReachEnv
from bcirl_cli.errors import BcirlError
from bcirl_cli.util import is_gym

ENVS: dict[str, type[BatchedEnv]] = {
    cls.env_id: cls for cls in (PointMassEnv, PointMassObstacleEnv, FetchReachEnv, TriFingerReachEnv)
}


def env_class(name: str) -> type[BatchedEnv]:
    if is_gym(name):  # any gymnasium id with Box spaces (envs/gym_env.py)
        from bcirl_cli.envs.gym_env import gym_env_class

        return gym_env_class(name)
    try:
        return ENVS[name]
    except KeyError:
        raise BcirlError(
            f"unknown env {name!r}; choose one of {', '.join(sorted(ENVS))} or gym:ID (a gymnasium env)", field="env"
        ) from None


def make_env(
    name: str, *, num_envs: int, dist: str = "train", seed: int | None = None, backend: str = "torch"
) -> BatchedEnv:
    return env_class(name)(num_envs=num_envs, dist=dist, seed=seed, backend=backend)


def make_single(env: str, dist: str = "train", backend: str = "torch", seed: int | None = None, **_: Any) -> SingleEnv:
    """gymnasium's entry point for ``bcirl/...`` ids (``bcirl_cli.GYM_IDS``)."""
    return SingleEnv(env_class(env)(num_envs=1, dist=dist, seed=seed, backend=backend))


def make_vector(
    env: str, num_envs: int = 1, dist: str = "train", backend: str = "torch", seed: int | None = None, **_: Any
) -> BatchedEnv:
    """gymnasium's vector entry point: the batched env itself is a ``VectorEnv``."""
    return env_class(env)(num_envs=num_envs, dist=dist, seed=seed, backend=backend)


__all__ = ["ENVS", "BatchedEnv", "SingleEnv", "StepResult", "env_class", "make_env", "make_single", "make_vector"]

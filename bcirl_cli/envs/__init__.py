"""Environment registry: names used on the command line -> batched env classes."""

from __future__ import annotations

import gymnasium as gym

from bcirl_cli.envs.base import BatchedEnv, SingleEnv, StepResult
from bcirl_cli.envs.pointmass import PointMassEnv, PointMassObstacleEnv
from bcirl_cli.errors import BcirlError

ENVS: dict[str, type[BatchedEnv]] = {
    PointMassEnv.env_id: PointMassEnv,
    PointMassObstacleEnv.env_id: PointMassObstacleEnv,
}


def register_env(cls: type[BatchedEnv]) -> None:
    """Add an env class to the CLI registry and to gymnasium (as ``cls.gym_id``)."""
    ENVS[cls.env_id] = cls
    if cls.gym_id not in gym.registry:
        gym.register(id=cls.gym_id, entry_point=_single_entry(cls), vector_entry_point=_vector_entry(cls))


def env_class(name: str) -> type[BatchedEnv]:
    if name.startswith("gym:"):  # any gymnasium id with Box spaces (envs/gym_env.py)
        from bcirl_cli.envs.gym_env import gym_env_class

        return gym_env_class(name)
    try:
        return ENVS[name]
    except KeyError:
        raise BcirlError(f"--env: unknown env {name!r}; choose one of {', '.join(sorted(ENVS))} "
                         "or gym:ID (a gymnasium env)") from None


def make_env(
    name: str, *, num_envs: int, dist: str = "train", seed: int | None = None, backend: str = "torch"
) -> BatchedEnv:
    return env_class(name)(num_envs=num_envs, dist=dist, seed=seed, backend=backend)


def _single_entry(cls: type[BatchedEnv]):
    def make(dist: str = "train", backend: str = "torch", seed: int | None = None, **_: object) -> SingleEnv:
        return SingleEnv(cls(num_envs=1, dist=dist, seed=seed, backend=backend))

    return make


def _vector_entry(cls: type[BatchedEnv]):
    def make(num_envs: int = 1, dist: str = "train", backend: str = "torch", seed: int | None = None, **_: object):
        return cls(num_envs=num_envs, dist=dist, seed=seed, backend=backend)

    return make


for _cls in list(ENVS.values()):
    register_env(_cls)

__all__ = ["ENVS", "BatchedEnv", "SingleEnv", "StepResult", "env_class", "make_env", "register_env"]

# Fetch and TriFinger reach (torch kinematic models + pybullet backends)
from bcirl_cli.envs.fetch import FetchReachEnv  # noqa: E402
from bcirl_cli.envs.trifinger import TriFingerReachEnv  # noqa: E402

register_env(FetchReachEnv)
register_env(TriFingerReachEnv)

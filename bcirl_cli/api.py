"""The library API for using a learned reward elsewhere.

import gymnasium, bcirl_cli
reward = bcirl_cli.load_reward("r3")                  # (N, obs_dim) states -> (N,) rewards; or "reach:r1"
env = bcirl_cli.LearnedRewardWrapper(gymnasium.make("bcirl/PointMass-v0"), "r3")
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import default_root
from bcirl_cli.registry.shipped import open_layered


def load_reward(id: str, registry: str | Path | None = None) -> nn.Module:
    """The reward network of artefact ``id`` (files verified), in eval mode with frozen weights.

    ``id`` is any id the CLI takes: your own (``r3``) or a shipped one (``reach:r1``, read from the
    installed package, needing no registry of yours). ``registry`` defaults to ``$BCIRL_HOME``,
    else ``./rewards``. The module maps a float32 batch of states ``(N, obs_dim)`` to rewards
    ``(N,)``; the reward is of the state an action leads to.
    """
    with open_layered(Path(registry) if registry is not None else default_root(), create=False) as reg:
        net = reg.load_reward(id)
    return net.requires_grad_(False).eval()


class LearnedRewardWrapper(gym.Wrapper):
    """Replace a single env's reward with a learned reward of the next observation.

    ``reward`` is a module (e.g. from ``load_reward``) or a reward artefact id, as ``load_reward``
    takes it (``r3``, ``reach:r1``). The env's own reward stays available as ``info["task_reward"]``.
    """

    def __init__(self, env: gym.Env, reward: nn.Module | str, *, registry: str | Path | None = None) -> None:
        super().__init__(env)
        self.reward_fn = load_reward(reward, registry) if isinstance(reward, str) else reward
        shape = getattr(env.observation_space, "shape", None)
        spec = getattr(self.reward_fn, "spec", None)
        want = getattr(spec, "obs_dim", None)
        if want is not None and shape is not None and int(np.prod(shape)) != want:
            raise BcirlError(f"the reward takes {want}-D states but the env observes shape {tuple(shape)}")

    def learned_reward(self, obs: Any) -> float:
        states = torch.as_tensor(np.asarray(obs), dtype=torch.float32).reshape(1, -1)
        with torch.no_grad():
            return float(self.reward_fn(states).reshape(-1)[0])

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, task_reward, terminated, truncated, info = self.env.step(action)
        info = {**info, "task_reward": float(task_reward)}
        return obs, self.learned_reward(obs), terminated, truncated, info

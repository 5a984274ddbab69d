"""Hand-made Pendulum demos for the gym tests: an energy-pumping swing-up with a PD catch at the top.

It needs no training (mean return about -130 over seeds 0-9, as good as a 400k-step PPO expert),
so a test can make demos in well under a second.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from bcirl_cli.demos.hdf5 import DemoSet, Episode, write_demos
from bcirl_cli.envs import make_env

ENV = "gym:Pendulum-v1"


def pendulum_expert(obs: torch.Tensor) -> torch.Tensor:
    """Torque in the adapter's [-1, 1] units (x 2 N m): pump energy until near the top, then hold."""
    c, s, w = obs[:, 0], obs[:, 1], obs[:, 2]
    theta = torch.atan2(s, c)
    energy = w**2 / 3.0 + 10.0 * (c - 1.0)  # 0 at rest upright, negative below it
    pump = torch.sign(-energy * w + 1e-9)
    hold = (-(12.0 * theta + 2.5 * w) / 2.0).clamp(-1.0, 1.0)
    return torch.where(c > 0.85, hold, pump)[:, None]


def pendulum_episodes(num: int, *, seed: int = 0, env: str = ENV) -> tuple[list[Episode], torch.Tensor]:
    batched = make_env(env, num_envs=num, seed=seed)
    obs = batched.reset_torch(seed)
    cols: dict[str, list[torch.Tensor]] = {k: [] for k in ("obs", "act", "next", "rew")}
    for _ in range(batched.horizon):
        act = pendulum_expert(obs)
        step = batched.step_torch(act)
        for k, v in zip(cols, (obs, act, step.obs, step.reward)):
            cols[k].append(v)
        obs = step.obs
    batched.close()
    st = {k: torch.stack(v, dim=1) for k, v in cols.items()}
    terminals = torch.zeros(batched.horizon, dtype=torch.bool)
    eps = [
        Episode(
            observations=st["obs"][i],
            actions=st["act"][i],
            next_observations=st["next"][i],
            rewards=st["rew"][i],
            terminals=terminals,
            policy_means=st["act"][i],
        )
        for i in range(num)
    ]
    return eps, step.info["distance"]


def write_pendulum_demos(path: Path, num: int = 4, *, seed: int = 0) -> Path:
    eps, returns = pendulum_episodes(num, seed=seed)
    ds = DemoSet.build(
        eps,
        env_id=ENV,
        dist="train",
        seed=seed,
        expert_metric=float(returns.mean()),
        expert_metric_name="episode return",
        expert={"scripted": "energy pump + PD"},
    )
    write_demos(path, ds)
    return path


def as_numpy(x: torch.Tensor) -> np.ndarray:
    return x.detach().numpy()

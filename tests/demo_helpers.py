"""Hand-made demo files for tests (a module, not conftest: tests/methods has a conftest of its own)."""

from __future__ import annotations

from pathlib import Path

import torch

from bcirl_cli.demos.hdf5 import DemoSet, Episode, write_demos
from bcirl_cli.envs import make_env


def write_proportional_demos(path: Path, num: int = 4) -> Path:
    """Proportional-controller demos through the real point-mass env (one per train start)."""
    env = make_env("pointmass", num_envs=num, dist="train", seed=0)
    env.stratified = True
    obs, rows = env.reset_torch(0), []
    while True:
        mean = -3.0 * obs
        step = env.step_torch(mean.clamp(-1, 1))
        rows.append((obs, mean.clamp(-1, 1), step.obs, step.reward, mean))
        obs = step.obs
        if step.done:
            break
    term = torch.zeros(len(rows), dtype=torch.bool)
    term[-1] = True
    col = lambda k, i: torch.stack([r[k][i] for r in rows])  # noqa: E731
    eps = [
        Episode(
            observations=col(0, i),
            actions=col(1, i),
            next_observations=col(2, i),
            rewards=col(3, i),
            terminals=term,
            policy_means=col(4, i),
        )
        for i in range(num)
    ]
    write_demos(
        path, DemoSet.build(eps, env_id="pointmass", dist="train", seed=0, expert_metric=float(obs.norm(dim=-1).mean()))
    )
    return path

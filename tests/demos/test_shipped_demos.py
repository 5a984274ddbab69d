"""The shipped point-mass demo sets: documented layout, one episode per train start, at the goal."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import torch

from bcirl_cli.demos.hdf5 import read_demos

DEMOS = Path(__file__).resolve().parents[2] / "demos"


def test_pointmass_demos_layout_and_outcome():
    path = DEMOS / "pointmass.h5"
    ds = read_demos(path, env="pointmass")
    assert ds.attrs.num_episodes == 4 and ds.num_transitions == 20
    with h5py.File(path, "r") as f:
        for key in (
            "format",
            "format_version",
            "env_id",
            "dist",
            "seed",
            "expert_metric",
            "package_version",
            "created_at",
            "action_handling",
        ):
            assert key in f.attrs
        assert set(f["episodes/000000"]) == {
            "observations",
            "actions",
            "next_observations",
            "rewards",
            "terminals",
            "policy_means",
        }
    starts = torch.stack([ep.observations[0] for ep in ds.episodes])
    angles = sorted(math.degrees(math.atan2(float(y), float(x))) % 360 for x, y in starts)
    for got, want in zip(angles, (45, 135, 225, 315)):
        assert abs(got - want) < math.degrees(0.05) + 1e-3
    for ep in ds.episodes:
        assert float(ep.next_observations[-1].norm()) < 0.05
        assert ep.actions.abs().max() <= 1.0 and bool(ep.terminals[-1]) and not bool(ep.terminals[:-1].any())
    # the expert commanded more than the env executes: stored actions are the clipped commands
    means = torch.cat([ep.policy_means for ep in ds.episodes])
    acts = torch.cat([ep.actions for ep in ds.episodes])
    assert torch.allclose(acts, means.clamp(-1, 1))


def test_obstacle_demos_reach_the_goal_around_the_wall():
    ds = read_demos(DEMOS / "pointmass-obstacle.h5", env="pointmass-obstacle")
    assert ds.attrs.num_episodes == 100
    final = torch.stack([ep.next_observations[-1].norm() for ep in ds.episodes])
    assert final.max() < 0.05
    # no demo passes through the wall: the expert goes around it
    from bcirl_cli.envs.pointmass import inside_obstacle

    for ep in ds.episodes:
        assert not inside_obstacle(ep.next_observations).any()

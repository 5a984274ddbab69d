"""Point-mass dynamics, distributions and the gymnasium API."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.envs.pointmass import ARENA, PointMassEnv, inside_obstacle
from bcirl_cli.errors import BcirlError


def _angles(obs: torch.Tensor) -> torch.Tensor:
    return torch.atan2(obs[:, 1], obs[:, 0])


@pytest.mark.parametrize("dist, centres", [("train", (45, 135, 225, 315)), ("test", (0, 90, 180, 270))])
def test_start_angles_within_noise_of_their_centres(dist, centres):
    env = make_env("pointmass", num_envs=4000, dist=dist, seed=0)
    obs = env.reset_torch()
    assert torch.allclose(obs.norm(dim=1), torch.ones(4000), atol=1e-6)
    ang = _angles(obs)
    c = torch.tensor(centres, dtype=torch.float32).deg2rad()
    # angular distance to the nearest centre, wrapped to [-pi, pi]
    diff = torch.remainder(ang[:, None] - c[None] + math.pi, 2 * math.pi) - math.pi
    nearest = diff.abs().min(dim=1).values
    assert nearest.max() <= 0.05 + 1e-5
    assert nearest.max() > 0.045  # the noise really is +-0.05 rad, not zero
    counts = torch.bincount(diff.abs().argmin(dim=1), minlength=4)
    assert counts.min() > 800  # every start used


def test_obstacle_test_distribution_is_wider():
    train = make_env("pointmass-obstacle", num_envs=4000, dist="train", seed=0).reset_torch()
    test = make_env("pointmass-obstacle", num_envs=4000, dist="test", seed=0).reset_torch()
    spread = lambda o: (_angles(o) - math.pi / 4).abs().max()  # noqa: E731
    assert spread(train) <= 0.05 + 1e-5
    assert 0.09 < spread(test) <= 0.1 + 1e-5


def test_actions_are_clipped_and_positions_stay_in_the_arena():
    env = make_env("pointmass", num_envs=2, seed=0)
    obs = env.reset_torch()
    step = env.step_torch(torch.tensor([[5.0, 0.0], [-0.4, 0.2]]))
    assert torch.allclose(step.obs - obs, torch.tensor([[0.25, 0.0], [-0.1, 0.05]]), atol=1e-6)
    for _ in range(PointMassEnv.horizon - 1):
        step = env.step_torch(torch.tensor([[1.0, 1.0], [1.0, 1.0]]))
    assert step.done and step.obs.abs().max() <= ARENA
    assert torch.allclose(step.info["distance"], step.obs.norm(dim=1))


def test_obstacle_rejects_steps_into_it():
    centre = torch.tensor([[0.5, 0.5]])
    assert inside_obstacle(centre).all()
    # the long axis runs along (1, -1): 0.2 along it is inside, 0.25 is outside
    along = torch.tensor([[1.0, -1.0]]) / math.sqrt(2)
    assert inside_obstacle(centre + 0.2 * along).all() and not inside_obstacle(centre + 0.25 * along).any()
    across = torch.tensor([[1.0, 1.0]]) / math.sqrt(2)
    assert inside_obstacle(centre + 0.04 * across).all() and not inside_obstacle(centre + 0.06 * across).any()

    env = make_env("pointmass-obstacle", num_envs=1, seed=0)
    env.reset_torch()
    env.state = torch.tensor([[0.56, 0.56]])  # just outside, on the start side
    step = env.step_torch(torch.tensor([[-1.0, -1.0]]))  # would land at 0.51: inside -> stay put
    assert torch.allclose(step.obs, torch.tensor([[0.56, 0.56]]))
    env.state = torch.tensor([[0.9, 0.2]])  # beside the wall: free to move
    step = env.step_torch(torch.tensor([[-1.0, 0.0]]))
    assert torch.allclose(step.obs, torch.tensor([[0.85, 0.2]]))


def test_straight_line_to_goal_blocked_by_obstacle():
    env = make_env("pointmass-obstacle", num_envs=64, seed=1)
    obs = env.reset_torch()
    while True:  # head straight for the goal at full speed
        step = env.step_torch(-obs / obs.norm(dim=1, keepdim=True))
        obs = step.obs
        if step.done:
            break
    assert step.info["distance"].min() > 0.3  # everyone is stuck behind the wall


def test_gymnasium_single_and_vector_api():
    env = gym.make("bcirl/PointMass-v0", dist="test")
    obs, _ = env.reset(seed=3)
    assert obs.shape == (2,) and obs.dtype == np.float32
    for _t in range(PointMassEnv.horizon):
        obs, reward, terminated, truncated, info = env.step(-obs)
    assert terminated and "distance" in info and reward == pytest.approx(-info["distance"], abs=1e-6)

    venv = make_env("pointmass", num_envs=8, seed=0)
    obs, _ = venv.reset(seed=0)
    for _ in range(PointMassEnv.horizon):
        obs, rew, term, trunc, info = venv.step(np.zeros((8, 2), dtype=np.float32))
    assert term.all() and rew.shape == (8,)
    obs2, *_ = venv.step(np.zeros((8, 2), dtype=np.float32))  # next-step autoreset
    assert np.allclose(np.linalg.norm(obs2, axis=1), 1.0, atol=1e-5)


def test_same_seed_same_starts():
    a = make_env("pointmass", num_envs=16, seed=5).reset_torch()
    b = make_env("pointmass", num_envs=16, seed=5).reset_torch()
    c = make_env("pointmass", num_envs=16, seed=6).reset_torch()
    assert torch.equal(a, b) and not torch.equal(a, c)


@pytest.mark.parametrize("kwargs, field", [({"dist": "sideways"}, "dist"), ({"backend": "mujoco"}, "backend")])
def test_bad_names_are_clear_errors_naming_the_field(kwargs, field):
    with pytest.raises(BcirlError, match=f"^{field}: ") as e:
        make_env("pointmass", num_envs=1, **kwargs)
    assert e.value.field == field and kwargs[field] in e.value.message
    with pytest.raises(BcirlError, match="^env: unknown env 'pointmas'"):
        make_env("pointmas", num_envs=1)

"""TriFinger reach: start distributions, position control, the scripted expert, both backends."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import bcirl_cli.envs  # noqa: F401  (registers the gymnasium ids)
from bcirl_cli.envs import make_env
from bcirl_cli.envs.experts import run_expert
from bcirl_cli.envs.trifinger import GOAL_Q, GOALS, LOWER, S0_DEMO, TARGET_STEP, UPPER, TriFingerReachEnv, fingertips
from bcirl_cli.errors import BcirlError


def test_class_attributes_and_goals():
    assert TriFingerReachEnv.metric_name == "final distance"
    assert TriFingerReachEnv.horizon == 5 and TriFingerReachEnv.obs_dim == 9 and TriFingerReachEnv.act_dim == 9
    assert TriFingerReachEnv.distributions == ("train", "easy", "medium", "hard")
    assert fingertips(torch.tensor([GOAL_Q])).flatten().tolist() == pytest.approx(GOALS, abs=1e-6)
    env = TriFingerReachEnv(num_envs=1)
    d0 = (fingertips(torch.tensor([S0_DEMO])) - torch.tensor(GOALS).view(3, 3)).norm(dim=-1)[0]
    assert (d0 > 0.05).all() and d0.max() - d0.min() > 0.03  # every finger must move, by different amounts
    assert env.distance(torch.tensor([GOAL_Q])).item() < 1e-6


@pytest.mark.parametrize(("dist", "delta"), [("easy", 0.01), ("medium", 0.03), ("hard", 0.05)])
def test_start_noise_has_the_stated_std(dist, delta):
    n = 20000
    q = TriFingerReachEnv(num_envs=n, dist=dist, seed=0).reset_torch(0)
    dev = q - torch.tensor(S0_DEMO)
    std = dev.std(dim=0)
    # the sample std of n normal draws has relative standard error 1/sqrt(2n) ~ 0.5%
    assert torch.allclose(std, torch.full((9,), delta), rtol=0.03)
    assert dev.mean(dim=0).abs().max().item() < 4 * delta / n**0.5
    kurt = ((dev / std) ** 4).mean(dim=0)
    assert torch.allclose(kurt, torch.full((9,), 3.0), atol=0.15)  # Gaussian, not uniform (1.8)


def test_train_starts_exactly_at_the_demo_start():
    q = TriFingerReachEnv(num_envs=10, dist="train", seed=1).reset_torch(1)
    assert torch.equal(q, torch.tensor(S0_DEMO).expand(10, 9))


def test_position_control_and_limits():
    env = TriFingerReachEnv(num_envs=4, seed=2)
    q0 = env.reset_torch(2)
    a = torch.linspace(-1, 1, 9).expand(4, 9)
    q1 = env.step_torch(a).obs
    assert torch.allclose(q1 - q0, a * TARGET_STEP, atol=1e-6)
    for _ in range(4):
        res = env.step_torch(torch.full((4, 9), 3.0))
    assert res.done
    assert (res.obs <= torch.tensor(UPPER * 3) + 1e-6).all() and (res.obs >= torch.tensor(LOWER * 3) - 1e-6).all()


@pytest.mark.parametrize("dist", TriFingerReachEnv.distributions)
def test_scripted_expert_reaches_the_goals(dist):
    env = TriFingerReachEnv(num_envs=500, dist=dist, seed=3)
    final = run_expert(env, seed=3)
    assert final.max().item() < env.success_threshold
    assert final.mean().item() < 1e-3


@pytest.mark.parametrize("dist", ["train", "hard"])
def test_pybullet_backend(dist):
    env = TriFingerReachEnv(num_envs=3, dist=dist, seed=4, backend="pybullet")
    ref = TriFingerReachEnv(num_envs=3, dist=dist, seed=4)
    q, q_ref = env.reset_torch(4), ref.reset_torch(4)
    assert torch.allclose(q, q_ref, atol=1e-5)
    tips = torch.as_tensor(env.bullet.tip_positions(), dtype=torch.float32)
    assert torch.allclose(tips, env.fingertips(q), atol=1e-5)  # pybullet links == torch FK
    g = torch.Generator().manual_seed(0)
    for _ in range(5):  # the position motors track the targets within a step
        a = torch.rand(3, 9, generator=g) * 2 - 1
        q, q_ref = env.step_torch(a).obs, ref.step_torch(a).obs
    assert (q - q_ref).abs().max().item() < 0.01
    final = run_expert(env, seed=5)
    assert (final < env.success_threshold).all()
    env.close()


def test_bad_names_raise_clear_errors():
    with pytest.raises(BcirlError, match="unknown distribution 'region-hard'.*train, easy, medium, hard"):
        TriFingerReachEnv(num_envs=1, dist="region-hard")
    with pytest.raises(BcirlError, match="no backend 'gpu'"):
        make_env("trifinger", num_envs=1, backend="gpu")


def test_gymnasium_make_and_render():
    env = gym.make("bcirl/TriFingerReach-v0", dist="medium", backend="pybullet")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (9,) and env.observation_space.contains(obs)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert terminated and reward == pytest.approx(-info["distance"], abs=1e-6)
    frame = env.render()
    assert frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 10
    env.close()
    frame2 = TriFingerReachEnv(num_envs=1, dist="train").render_rgb()  # torch backend
    assert frame2.std() > 10 and len(np.unique(frame2.reshape(-1, 3), axis=0)) > 50


def test_distance_of_a_rollout_shaped_batch_is_per_transition():
    """The hand-engineered reward labels whole rollouts, (T, N, 9) (transfer --reward gt-dense)."""
    env = TriFingerReachEnv(num_envs=4, seed=0)
    obs = torch.randn(5, 4, 9, generator=torch.Generator().manual_seed(0)) * 0.1 + torch.tensor(S0_DEMO)
    d = env.distance(obs)
    assert d.shape == (5, 4)
    assert torch.allclose(d[2], env.distance(obs[2]), atol=1e-7)  # same up to the gemm's rounding
    assert torch.equal(env.task_reward(obs), -d)

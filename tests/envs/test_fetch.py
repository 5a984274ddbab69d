"""Fetch reach: distributions, the scripted expert's success, both backends, gymnasium, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import bcirl_cli.envs  # noqa: F401  (registers the gymnasium ids)
from bcirl_cli.envs import make_env
from bcirl_cli.envs.experts import fetch_expert, run_expert
from bcirl_cli.envs.fetch import GOAL_CORNER, HOME, JOINT_STEP, OFFSET_SCALE, START_NOISE, TRAIN_SIDE, FetchReachEnv
from bcirl_cli.errors import BcirlError

DISTS = FetchReachEnv.distributions
G_MAX = {"train": 0.2, "easy": 0.25, "medium": 0.4, "hard": 0.55}


def test_class_attributes():
    assert FetchReachEnv.metric_name == "success rate"
    assert FetchReachEnv.success_threshold == 0.1
    assert FetchReachEnv.horizon == 20 and FetchReachEnv.act_dim == 7 and FetchReachEnv.obs_dim == 16
    assert FetchReachEnv.backends == ("torch", "pybullet")


@pytest.mark.parametrize("dist", DISTS)
def test_goal_and_start_distributions(dist):
    env = FetchReachEnv(num_envs=4000, dist=dist, seed=0)
    obs = env.reset_torch(0)
    goal = obs[:, env.GOAL]
    level = dist.removeprefix("region-")
    lo = torch.tensor(GOAL_CORNER)
    assert (goal >= lo - 1e-6).all() and (goal <= lo + G_MAX[level] + 1e-6).all()
    # the goals fill their cube (uniform): each coordinate spans nearly the whole side
    span = goal.amax(0) - goal.amin(0)
    assert (span > 0.95 * G_MAX[level]).all()
    in_train = ((goal >= lo) & (goal <= lo + TRAIN_SIDE)).all(dim=1)
    if dist.startswith("region-"):
        assert not in_train.any()
        assert (goal > lo + TRAIN_SIDE).any(dim=1).all()
    else:
        # a uniform sample lands in the training cube with probability (0.2 / g_max)^3
        assert in_train.float().mean().item() == pytest.approx((TRAIN_SIDE / G_MAX[level]) ** 3, abs=0.03)
    q = obs[:, env.Q]
    assert (q >= env.chain.lower - 1e-6).all() and (q <= env.chain.upper + 1e-6).all()
    dev = (q - torch.tensor(HOME)).abs()
    assert (dev <= START_NOISE[level] + 1e-6).all()
    assert dev.amax().item() > 0.9 * START_NOISE[level]  # the noise is really that wide
    # the observation's end effector is the forward kinematics of its joints
    assert torch.allclose(obs[:, env.EE], env.chain.forward(q), atol=1e-6)
    assert torch.allclose(obs[:, env.OFFSET], (goal - obs[:, env.EE]) / 0.1, atol=1e-5)


def test_dynamics_step_size_and_joint_limits():
    env = FetchReachEnv(num_envs=64, seed=1)
    obs = env.reset_torch(1)
    res = env.step_torch(torch.full((64, 7), 0.5))
    assert torch.allclose(res.obs[:, env.Q] - obs[:, env.Q], torch.full((64, 7), 0.5 * JOINT_STEP), atol=1e-6)
    assert torch.allclose(res.obs[:, env.GOAL], obs[:, env.GOAL])  # the goal never moves
    for _ in range(19):  # push every joint down as hard as possible: it stops at its limit
        res = env.step_torch(torch.full((64, 7), -5.0))
    q = res.obs[:, env.Q]
    assert (q >= env.chain.lower - 1e-6).all()
    assert torch.allclose(q[:, 1], env.chain.lower[1].expand(64))  # shoulder lift reached its limit
    assert res.done and torch.allclose(res.info["distance"], env.distance(res.obs))


@pytest.mark.parametrize("dist", DISTS)
def test_scripted_expert_succeeds_everywhere(dist):
    env = FetchReachEnv(num_envs=500, dist=dist, seed=2)
    final = run_expert(env, seed=2)
    assert (final < env.success_threshold).float().mean().item() >= 0.95


@pytest.mark.parametrize("dist", ["train", "hard", "region-medium"])
def test_pybullet_backend_matches_and_expert_succeeds(dist):
    env = FetchReachEnv(num_envs=3, dist=dist, seed=3, backend="pybullet")
    ref = FetchReachEnv(num_envs=3, dist=dist, seed=3)
    obs, obs_ref = env.reset_torch(3), ref.reset_torch(3)
    assert torch.allclose(obs, obs_ref, atol=1e-5)  # same sampled start; pybullet FK == torch FK
    g = torch.Generator().manual_seed(0)
    for _ in range(5):  # same random actions: real dynamics track the kinematic model closely
        a = torch.rand(3, 7, generator=g) * 2 - 1
        obs, obs_ref = env.step_torch(a).obs, ref.step_torch(a).obs
    assert (obs[:, env.Q] - obs_ref[:, env.Q]).abs().max().item() < 0.02
    assert (obs[:, env.EE] - obs_ref[:, env.EE]).norm(dim=1).max().item() < 0.02
    # the ee in the observation is pybullet's link position, consistent with torch FK of its joints
    assert torch.allclose(obs[:, env.EE], env.chain.forward(obs[:, env.Q]), atol=1e-4)
    final = run_expert(env, seed=4)
    assert (final < env.success_threshold).all()
    env.close()


def test_expert_actions_are_bounded():
    env = FetchReachEnv(num_envs=256, dist="hard", seed=5)
    a = fetch_expert(env, env.reset_torch(5))
    assert a.shape == (256, 7) and a.abs().max().item() <= 1.0 + 1e-6
    assert a.abs().amax(dim=1).min().item() > 0.5  # far goals: at least one joint near full speed


def test_bad_names_raise_clear_errors():
    with pytest.raises(BcirlError, match="unknown distribution 'impossible'.*region-hard"):
        FetchReachEnv(num_envs=1, dist="impossible")
    with pytest.raises(BcirlError, match="no backend 'mujoco'.*torch, pybullet"):
        make_env("fetch", num_envs=1, backend="mujoco")


def test_gymnasium_make_both_backends():
    for backend in ("torch", "pybullet"):
        env = gym.make("bcirl/FetchReach-v0", dist="hard", backend=backend)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (16,) and env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs.shape == (16,) and reward == pytest.approx(-info["distance"], abs=1e-6)
        env.close()
    vec = gym.make_vec("bcirl/FetchReach-v0", num_envs=5, vectorization_mode="vector_entry_point", dist="easy")
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (5, 16)


@pytest.mark.parametrize("backend", ["torch", "pybullet"])
def test_render_rgb_is_a_real_frame(backend):
    env = FetchReachEnv(num_envs=2, dist="medium", seed=6, backend=backend)
    env.reset_torch(6)
    frame = env.render_rgb()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 10 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    env.step_torch(torch.ones(2, 7))
    assert not np.array_equal(env.render_rgb(), frame)  # the arm moved
    env.close()


def test_observation_is_the_state_and_the_scaled_goal_offset():
    env = FetchReachEnv(num_envs=32, seed=7)
    obs = env.reset_torch(7)
    assert env.state is not None and env.state.shape == (32, 13) and obs.shape == (32, 16)
    assert torch.equal(obs[:, :13], env.state)
    assert OFFSET_SCALE == 0.1 == FetchReachEnv.success_threshold
    offset = obs[:, env.OFFSET]
    assert torch.allclose(offset * OFFSET_SCALE, env.state[:, 10:13] - env.state[:, 7:10], atol=1e-6)
    # in units of the success radius: |offset| < 1 exactly when the end effector is within 0.1 m
    res = env.step_torch(torch.zeros(32, 7))
    assert torch.allclose(res.obs[:, env.OFFSET].norm(dim=1) * 0.1, res.info["distance"], atol=1e-6)
    with pytest.raises(ValueError, match="Fetch state must be 13-D"):
        env.observe(torch.zeros(4, 16))

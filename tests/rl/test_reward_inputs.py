"""The reward-input maps: shapes, their fixed normalisation's values, bad inputs, and that a reward
carrying one is rebuilt (registry) and checked against the env (pipeline) with a clear error."""

from __future__ import annotations

import subprocess
import sys

import pytest
import torch

from bcirl_cli.config import REWARD_INPUT_NAMES, AIRLConfig, BCIRLConfig, with_overrides
from bcirl_cli.envs.fetch import HOME, JOINT_STEP, FetchReachEnv
from bcirl_cli.errors import BcirlError
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.reward_inputs import JOINT_RANGE, NAMES, OFFSET_SCALE, check_reward_input, reward_input
from bcirl_cli.runs.learn import prepare_learn


def _fetch_obs(n: int = 64, seed: int = 0) -> torch.Tensor:
    env = FetchReachEnv(num_envs=n, seed=seed)
    env.reset_torch(seed)
    return env.step_torch(torch.rand(n, 7, generator=torch.Generator().manual_seed(seed)) * 2 - 1).obs


def test_fixed_scales():
    assert JOINT_RANGE == pytest.approx(20 * JOINT_STEP) == pytest.approx(1.2)
    assert OFFSET_SCALE == FetchReachEnv.success_threshold


def test_fetch_relative_values_and_shape():
    obs = _fetch_obs()
    x = reward_input("fetch-relative")(obs)
    assert x.shape == (64, 10)
    q, ee, goal = obs[:, FetchReachEnv.Q], obs[:, FetchReachEnv.EE], obs[:, FetchReachEnv.GOAL]
    assert torch.allclose(x[:, :7], (q - torch.tensor(HOME)) / 1.2)
    assert torch.allclose(x[:, 7:], (goal - ee) / 0.1, atol=1e-5)
    # the offset's norm in units of the success radius: < 1 exactly when the episode would succeed
    assert torch.equal(x[:, 7:].norm(dim=1) * 0.1 < 0.1 + 1e-7, FetchReachEnv(num_envs=1).distance(obs) < 0.1 + 1e-7)


def test_fetch_relative_at_home_on_the_goal_is_zero():
    state = torch.zeros(1, 13)
    state[0, :7] = torch.tensor(HOME)
    state[0, 7:10] = state[0, 10:13] = torch.tensor([0.5, -0.1, 0.8])
    obs = FetchReachEnv(num_envs=1).observe(state)
    assert torch.allclose(reward_input("fetch-relative")(obs), torch.zeros(1, 10))


def test_fetch_offset_and_any_leading_shape():
    obs = _fetch_obs(12).reshape(3, 4, 16)  # (T, N, d) as rollouts store them
    x = reward_input("fetch-offset")(obs)
    assert x.shape == (3, 4, 3)
    assert torch.allclose(x, (obs[..., 10:13] - obs[..., 7:10]) * 10, atol=1e-5)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="takes 16-D observations, got shape \\(5, 2\\)"):
        reward_input("fetch-relative")(torch.zeros(5, 2))
    with pytest.raises(ValueError, match="unknown reward input 'polar'; choose one of obs, fetch-relative"):
        reward_input("polar")
    with pytest.raises(ValueError, match="reads fetch's 16-D observations, not pointmass's 2-D ones"):
        check_reward_input("fetch-offset", env_id="pointmass", obs_dim=2)
    with pytest.raises(ValueError, match="takes 16-D observations, the reward spec says 2"):
        RewardNet(RewardSpec(obs_dim=2, inputs="fetch-offset"))
    check_reward_input("obs", env_id="pointmass", obs_dim=2)  # the identity fits every env


def test_reward_net_applies_the_map():
    torch.manual_seed(0)
    net = RewardNet(RewardSpec(obs_dim=16, inputs="fetch-offset"))
    assert net.net[0].in_features == 3
    obs = _fetch_obs(8)
    moved = obs.clone()
    moved[:, 7:13] += 0.3  # shift end effector and goal together: the offset, so the reward, is unchanged
    moved[:, :7] += 0.2  # and the joints: this map ignores them
    assert torch.allclose(net(obs), net(moved), atol=1e-6)
    assert net(obs).shape == (8,)


def test_the_default_obs_is_the_identity_and_keeps_the_layout():
    torch.manual_seed(1)
    a = RewardNet(RewardSpec(obs_dim=2))
    torch.manual_seed(1)
    b = RewardNet(RewardSpec(obs_dim=2, inputs="obs"))
    assert a.inputs is None and a.net[0].in_features == 2
    for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items()):
        assert ka == kb and torch.equal(va, vb)


def test_configs_validate_the_name_and_pipeline_checks_the_env():
    with pytest.raises(BcirlError, match="reward_inputs: Value error, unknown reward input 'x'"):
        with_overrides(BCIRLConfig(), ["reward_inputs=x"])
    assert with_overrides(AIRLConfig(), ["reward_inputs=fetch-offset"]).reward_inputs == "fetch-offset"
    with pytest.raises(BcirlError, match="reward_inputs: reward input 'fetch-relative' reads fetch's"):
        prepare_learn(env_id="pointmass", method="bcirl", overrides=["reward_inputs=fetch-relative"])


def test_configs_know_the_maps_by_their_names_without_importing_them():
    assert REWARD_INPUT_NAMES == NAMES  # the config's torch-free copy of the names is whole
    code = "import sys, bcirl_cli.config, bcirl_cli.presets; print('torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "False"


def test_trifinger_centred_is_the_joint_offset_from_the_demo_start_in_tenths_of_a_radian():
    from bcirl_cli.envs.trifinger import S0_DEMO

    x = reward_input("trifinger-centred")(torch.tensor([S0_DEMO, [a + 0.1 for a in S0_DEMO]]).unsqueeze(0))
    assert x.shape == (1, 2, 9)  # leading dims kept
    assert torch.allclose(x[0], torch.tensor([[0.0] * 9, [1.0] * 9]), atol=1e-5)


def test_trifinger_bcirl_preset_centres_the_reward_input_and_only_trifinger_takes_it():
    from bcirl_cli.presets import preset

    assert preset("trifinger", "bcirl").reward_inputs == "trifinger-centred"
    check_reward_input("trifinger-centred", env_id="trifinger", obs_dim=9)
    with pytest.raises(ValueError, match="trifinger's 9-D observations"):
        check_reward_input("trifinger-centred", env_id="pointmass", obs_dim=2)
    with pytest.raises(ValueError, match="takes 9-D observations"):
        reward_input("trifinger-centred")(torch.zeros(3, 2))

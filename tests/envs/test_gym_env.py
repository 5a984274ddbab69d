"""The gymnasium adapter: spaces, action scaling, determinism, early termination, kwargs labels."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gym_helpers import pendulum_episodes

from bcirl_cli.envs import env_class, make_env
from bcirl_cli.envs.gym_env import env_name, kwargs_label, parse_kwargs, split_name, with_kwargs
from bcirl_cli.errors import BcirlError


def test_pendulum_spaces_and_horizon() -> None:
    cls = env_class("gym:Pendulum-v1")
    assert (cls.obs_dim, cls.act_dim, cls.horizon) == (3, 1, 200)
    np.testing.assert_array_equal(cls.action_low, [-2.0]) and np.testing.assert_array_equal(cls.action_high, [2.0])
    env = make_env("gym:Pendulum-v1", num_envs=3, seed=0)
    obs = env.reset_torch(0)
    assert obs.shape == (3, 3) and obs.dtype == torch.float32
    env.close()


def test_actions_map_onto_the_env_box_and_back() -> None:
    cls = env_class("gym:Pendulum-v1")
    a = np.array([[-1.0], [0.0], [0.25], [1.0]], dtype=np.float32)
    np.testing.assert_array_equal(cls.to_env_action(a), [[-2.0], [0.0], [0.5], [2.0]])
    np.testing.assert_array_equal(cls.from_env_action(cls.to_env_action(a)), a)


def test_the_env_step_sees_the_scaled_torque() -> None:
    """One step with u = +1 (2 N m) moves the pendulum as gymnasium's own env does with u = 2."""
    env = make_env("gym:Pendulum-v1", num_envs=1, seed=5)
    obs = env.reset_torch(5)
    step = env.step_torch(torch.ones(1, 1))
    ref = gym.make("Pendulum-v1")
    ref.reset(seed=int(torch.randint(2**31 - 1, (1,), generator=torch.Generator().manual_seed(5))))
    ref_obs, ref_rew, *_ = ref.step(np.array([2.0], dtype=np.float32))
    np.testing.assert_allclose(step.obs[0].numpy(), ref_obs, rtol=1e-6)
    assert float(step.reward[0]) == pytest.approx(float(ref_rew), rel=1e-6)
    assert obs.shape == (1, 3)
    env.close()


def test_same_seed_same_episodes() -> None:
    a, ra = pendulum_episodes(3, seed=4)
    b, rb = pendulum_episodes(3, seed=4)
    c, _ = pendulum_episodes(3, seed=5)
    assert torch.equal(ra, rb) and all(torch.equal(x.observations, y.observations) for x, y in zip(a, b))
    assert not torch.equal(a[0].observations, c[0].observations)


def test_scripted_expert_swings_up() -> None:
    """The test demos' expert (gym_helpers) is a real swing-up: far above a zero-torque policy."""
    _, returns = pendulum_episodes(10, seed=0)
    env = make_env("gym:Pendulum-v1", num_envs=10, seed=0)
    env.reset_torch(0)
    for _ in range(env.horizon):
        step = env.step_torch(torch.zeros(10, 1))
    assert float(returns.mean()) > -300 > float(step.info["distance"].mean())


def test_kwargs_change_the_dynamics() -> None:
    """dist 'g=15' makes gymnasium.make(..., g=15): the same start and action move differently."""
    train = make_env("gym:Pendulum-v1", num_envs=2, seed=1)
    heavy = make_env("gym:Pendulum-v1", num_envs=2, dist="g=15", seed=1)
    assert heavy.kwargs == {"g": 15}
    assert torch.equal(train.reset_torch(1), heavy.reset_torch(1))
    a = torch.zeros(2, 1)
    assert not torch.equal(train.step_torch(a).obs, heavy.step_torch(a).obs)


class _Terminates(gym.Env):
    """Counts up; terminates when the count reaches ``at`` (an env a user's package might register)."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (2,), np.float32)
    action_space = gym.spaces.Box(0.0, 4.0, (1,), np.float32)

    def __init__(self, at: int = 3):
        self.at, self.n = at, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.n = 0
        return np.zeros(2, np.float32), {}

    def step(self, action):
        self.n += 1
        return np.array([self.n, float(action[0])], np.float32), 1.0, self.n >= self.at, False, {}


gym.register("bcirl-test/Terminates-v0", entry_point=_Terminates, max_episode_steps=6)


def test_early_termination_is_absorbing_until_the_horizon() -> None:
    env = make_env("gym:bcirl-test/Terminates-v0", num_envs=2, seed=0)
    assert env.horizon == 6
    env.reset_torch(0)
    rewards = []
    for _t in range(6):
        step = env.step_torch(torch.full((2, 1), 0.5))  # 0.5 in [-1, 1] is 3.0 in [0, 4]
        rewards.append(step.reward)
    assert step.done and torch.equal(env.ended_at, torch.tensor([3, 3])) and bool(env.terminated.all())
    assert torch.equal(torch.stack(rewards)[:, 0], torch.tensor([1.0, 1, 1, 0, 0, 0]))
    assert step.obs[0].tolist() == [3.0, 3.0]  # held at the terminal observation
    assert step.info["distance"].tolist() == [3.0, 3.0]  # the return


def test_async_backend_gives_the_same_episodes() -> None:
    out = []
    for backend in ("sync", "async"):
        env = make_env("gym:Pendulum-v1", num_envs=2, seed=3, backend=backend)
        obs = [env.reset_torch(3)]
        for _ in range(5):
            obs.append(env.step_torch(torch.full((2, 1), 0.3)).obs)
        env.close()
        out.append(torch.stack(obs))
    assert torch.equal(out[0], out[1])


def test_names_and_labels() -> None:
    assert parse_kwargs(["g=15", "m=1.5,name=abc", "xs=[1,2]"]) == {"g": 15, "m": 1.5, "name": "abc", "xs": [1, 2]}
    assert kwargs_label({"m": 1.5, "g": 15}) == "g=15,m=1.5"
    assert env_name("Pendulum-v1", {"g": 12}) == "gym:Pendulum-v1[g=12]"
    assert split_name("gym:Pendulum-v1[g=12]") == ("Pendulum-v1", {"g": 12})
    assert with_kwargs("gym:Pendulum-v1", ["g=12"]) == "gym:Pendulum-v1[g=12]"
    assert env_class("gym:Pendulum-v1[g=12]").base_kwargs == {"g": 12}


@pytest.mark.parametrize(
    "name, needle",
    [
        ("gym:NoSuchEnv-v0", "cannot make 'NoSuchEnv-v0'"),
        ("gym:CartPole-v1", "action space is Discrete"),
        ("gym:Pendulum-v1[bogus=1]", "rejects kwargs bogus=1"),
        ("gym:Pendulum-v1[g=", "expected gym:ID"),
    ],
)
def test_bad_env_names_are_one_line(name: str, needle: str) -> None:
    with pytest.raises(BcirlError) as info:
        env_class(name)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_a_distribution_the_env_rejects() -> None:
    with pytest.raises(BcirlError, match="rejects kwargs"):
        env_class("gym:Pendulum-v1").check_dist("gravity=15")


def test_an_env_from_the_users_own_package(tmp_path, monkeypatch) -> None:
    """gym:PKG:ID: gymnasium imports PKG (which registers ID) before making the env."""
    pkg = tmp_path / "my_bcirl_test_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "import gymnasium as gym\n"
        "gym.register('MyPendulum-v0', entry_point='gymnasium.envs.classic_control.pendulum:PendulumEnv',"
        " max_episode_steps=50)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    cls = env_class("gym:my_bcirl_test_pkg:MyPendulum-v0")
    assert (cls.obs_dim, cls.act_dim, cls.horizon) == (3, 1, 50)

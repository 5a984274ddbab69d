"""reward.pt2 with plain torch: float32 or float64, a batch or one observation, equal to the
package's own reward bit for bit, and a wrong size refused with a message naming the right one.
Nothing is trained: each env's reward net at its preset architecture, as initialised."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import bcirl_cli
from bcirl_cli.envs import make_env
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.nets import RewardNet, RewardSpec

ENVS = ["pointmass", "pointmass-obstacle", "fetch", "trifinger"]


def _observations(env_id: str, n: int = 1000) -> torch.Tensor:
    """n observations the env reaches: starts, then states after a few random actions."""
    env = make_env(env_id, num_envs=n // 4, dist="train", seed=0)
    obs = [env.reset_torch(0)]
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        obs.append(env.step_torch(torch.rand(n // 4, env.act_dim, generator=gen) * 2 - 1).obs)
    return torch.cat(obs)


def _registered(tmp_path: Path, env_id: str) -> tuple[torch.nn.Module, torch.nn.Module, int]:
    """(the package's reward, the .pt2 program's module, obs_dim) of a fresh reward of the env."""
    cfg = preset(env_id, "bcirl")
    obs_dim = make_env(env_id, num_envs=1).obs_dim
    torch.manual_seed(0)
    net = RewardNet(RewardSpec(obs_dim=obs_dim, hidden=cfg.reward_hidden, inputs=cfg.reward_inputs))
    with Registry(tmp_path / "reg") as reg:
        meta = reg.register("reward", env=env_id, method="bcirl", config=cfg, seed=0, reward=net)
        pt2 = reg.path(meta.id, "reward.pt2")
    return bcirl_cli.load_reward(meta.id, registry=tmp_path / "reg"), torch.export.load(str(pt2)).module(), obs_dim


@pytest.mark.parametrize("env_id", ENVS)
def test_the_export_is_the_package_reward_on_1000_observations(tmp_path: Path, env_id: str) -> None:
    package, program, obs_dim = _registered(tmp_path, env_id)
    obs = _observations(env_id)
    assert obs.shape == (1000, obs_dim) and obs.dtype == torch.float32
    with torch.no_grad():
        want = package(obs)
        assert want.std() > 0  # not a constant: the comparison below has something to compare
        for batch in (obs, obs.double()):  # the float64 batch holds the same values
            got = program(batch)
            assert got.shape == (1000,) and got.dtype == torch.float32
            assert (got - want).abs().max().item() == 0.0
        for i in range(0, 1000, 50):  # one observation, as a single env gives it (numpy float64)
            one = program(torch.from_numpy(obs[i].numpy().astype(np.float64)))
            assert one.shape == () and one.item() == package(obs[i : i + 1]).item()
        grid = program(obs.reshape(10, 100, obs_dim))  # any leading shape
        assert grid.shape == (10, 100) and torch.equal(grid.reshape(-1), program(obs))


@pytest.mark.parametrize("env_id", ["pointmass", "fetch"])
def test_a_wrong_size_names_the_size_it_takes(tmp_path: Path, env_id: str) -> None:
    _, program, obs_dim = _registered(tmp_path, env_id)
    for bad in (torch.zeros(7, obs_dim + 1), torch.zeros(obs_dim - 1), torch.zeros(3, 2 * obs_dim)):
        with pytest.raises(RuntimeError, match=rf"reward.pt2 takes observations of {obs_dim} features"):
            program(bad)


def _readme_wrapper() -> type:
    """The README's ``Pt2Reward`` class, run as written (gymnasium and torch only in its namespace)."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    (code,) = [b for b in re.findall(r"```python\n(.*?)```", readme, re.S) if "class Pt2Reward" in b]
    namespace = {"gym": gym, "torch": torch}
    exec(code, namespace)  # noqa: S102 - the repository's own README
    return namespace["Pt2Reward"]


def test_the_readme_s_gymnasium_wrapper_around_the_pt2_alone(tmp_path: Path) -> None:
    package, _, _ = _registered(tmp_path, "pointmass")
    env = _readme_wrapper()(gym.make("bcirl/PointMass-v0"), str(tmp_path / "reg" / "r1" / "reward.pt2"))
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, reward, _, _, info = env.step(np.array([0.5, -0.5]))
        assert reward == package(torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1)).item()
        assert info["task_reward"] != reward
    # an env whose observations are numpy float64 (most gymnasium envs): the same rewards
    wide = _readme_wrapper()(
        gym.wrappers.TransformObservation(
            gym.make("bcirl/PointMass-v0"), lambda o: o.astype(np.float64), gym.spaces.Box(-np.inf, np.inf, (2,))
        ),
        str(tmp_path / "reg" / "r1" / "reward.pt2"),
    )
    obs, _ = wide.reset(seed=0)
    obs, reward, *_ = wide.step(np.array([0.5, -0.5]))
    assert obs.dtype == np.float64 and reward == package(torch.as_tensor(obs, dtype=torch.float32)[None]).item()

"""The shipped Fetch and TriFinger demos (documented layout, consistent with the envs, at their
goals), and the Fetch expert's PPO reaching the success the demos need (slow)."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest
import torch

from bcirl_cli.config import TrainConfig
from bcirl_cli.demos.hdf5 import ACTION_HANDLING, EPISODE_DATASETS, read_demos
from bcirl_cli.envs import make_env
from bcirl_cli.envs.fetch import GOAL_CORNER, HOME, START_NOISE, TRAIN_SIDE, FetchReachEnv
from bcirl_cli.envs.trifinger import S0_DEMO, TriFingerReachEnv
from bcirl_cli.presets import PRESETS

DEMOS = Path(__file__).resolve().parents[2] / "demos"
FILE_ATTRS = (
    "format",
    "format_version",
    "env_id",
    "dist",
    "seed",
    "expert_metric",
    "expert_metric_name",
    "package_version",
    "created_at",
    "num_episodes",
    "obs_dim",
    "act_dim",
    "action_handling",
)


def _check_layout(path: Path, env_id: str, num: int, horizon: int, obs_dim: int, act_dim: int):
    ds = read_demos(path, env=env_id)  # validates the documented layout
    assert ds.attrs.env_id == env_id and ds.attrs.dist == "train" and ds.attrs.seed == 0
    assert ds.attrs.num_episodes == num and ds.num_transitions == num * horizon
    assert ds.attrs.action_handling == ACTION_HANDLING
    with h5py.File(path, "r") as f:
        assert set(FILE_ATTRS) <= set(f.attrs)
        assert sorted(f["episodes"]) == [f"{i:06d}" for i in range(num)]
        assert set(f["episodes/000000"]) == set(EPISODE_DATASETS)
    for ep in ds.episodes:
        assert ep.observations.shape == ep.next_observations.shape == (horizon, obs_dim)
        assert ep.actions.shape == ep.policy_means.shape == (horizon, act_dim)
        assert bool(ep.terminals[-1]) and not bool(ep.terminals[:-1].any())
        # stored actions are the expert's command clipped to the action box
        assert torch.equal(ep.actions, ep.policy_means.clamp(-1.0, 1.0))
        assert torch.equal(ep.observations[1:], ep.next_observations[:-1])  # one contiguous episode
    return ds


def _replay(env, ds) -> torch.Tensor:
    """Re-run the stored actions from the stored starts in the torch model; next observations (N, T, d)."""
    env.reset_torch(0)
    env.state = torch.stack([ep.observations[0] for ep in ds.episodes])[:, : 13 if env.env_id == "fetch" else None]
    acts = torch.stack([ep.actions for ep in ds.episodes])
    out = []
    for t in range(env.horizon):
        out.append(env.step_torch(acts[:, t]).obs)
    return torch.stack(out, dim=1)


# -- Fetch: 100 episodes from the PPO expert -------------------------------------------------------
def test_fetch_demos_layout_starts_and_goals():
    ds = _check_layout(DEMOS / "fetch.h5", "fetch", 100, 20, 16, 7)
    env = FetchReachEnv(num_envs=1)
    starts = torch.stack([ep.observations[0] for ep in ds.episodes])
    q, ee, goal = starts[:, env.Q], starts[:, env.EE], starts[:, env.GOAL]
    lo = torch.tensor(GOAL_CORNER)
    assert (goal >= lo - 1e-6).all() and (goal <= lo + TRAIN_SIDE + 1e-6).all()  # training cube
    assert ((q - torch.tensor(HOME)).abs() <= START_NOISE["train"] + 1e-6).all()
    assert torch.allclose(ee, env.chain.forward(q), atol=1e-5)
    assert len({tuple(g.tolist()) for g in goal}) == 100  # distinct goals
    for ep in ds.episodes:  # the goal stays put, rewards are the dense -distance of the next state
        assert bool((ep.next_observations[:, env.GOAL] == ep.observations[0, env.GOAL]).all())
        assert torch.allclose(ep.rewards, -env.distance(ep.next_observations), atol=1e-5)


def test_fetch_demos_reach_their_goals_and_match_the_env():
    ds = read_demos(DEMOS / "fetch.h5", env="fetch")
    env = FetchReachEnv(num_envs=100)
    final = env.distance(torch.stack([ep.next_observations[-1] for ep in ds.episodes]))
    success = (final < FetchReachEnv.success_threshold).float().mean().item()
    assert success >= 0.95
    assert ds.attrs.expert_metric_name == "success rate"
    assert ds.attrs.expert_metric == pytest.approx(success)
    # the torch model, fed the stored actions, reproduces the stored states
    nxt = torch.stack([ep.next_observations for ep in ds.episodes])
    assert torch.allclose(_replay(env, ds), nxt, atol=1e-4)


# -- TriFinger: the one demonstration ---------------------------------------------------------------
def test_trifinger_demo_layout_and_goal():
    ds = _check_layout(DEMOS / "trifinger.h5", "trifinger", 1, 5, 9, 9)
    (ep,) = ds.episodes
    assert torch.allclose(ep.observations[0], torch.tensor(S0_DEMO))
    env = TriFingerReachEnv(num_envs=1)
    final = env.distance(ep.next_observations[-1:]).item()
    assert final < 0.01  # metres, mean over the three fingertips
    assert ds.attrs.expert_metric_name == "final distance"
    assert ds.attrs.expert_metric == pytest.approx(final, abs=1e-6)
    assert torch.allclose(ep.rewards, -env.distance(ep.next_observations), atol=1e-6)
    assert torch.allclose(_replay(env, ds)[0], ep.next_observations, atol=1e-5)


# -- the Fetch expert ---------------------------------------------------------------------------------
def test_fetch_expert_preset_fits_the_budget():
    cfg = PRESETS["fetch"]["expert"]
    assert isinstance(cfg, TrainConfig)
    assert cfg.total_steps <= 1_000_000 and cfg.reward == "gt-dense"
    assert cfg.ppo.num_steps == FetchReachEnv.horizon


@pytest.mark.slow
def test_fetch_expert_ppo_reaches_95_percent_train_success_within_1m_steps():
    from bcirl_cli.rl.evaluation import evaluate
    from bcirl_cli.rl.train import train_ppo

    cfg = PRESETS["fetch"]["expert"]
    assert isinstance(cfg, TrainConfig)
    env = make_env("fetch", num_envs=cfg.ppo.num_envs, dist="train", seed=3)
    eval_env = make_env("fetch", num_envs=cfg.eval_episodes, dist="train", seed=4)
    result = train_ppo(
        env=env, eval_env=eval_env, reward_fn=None, cfg=cfg.ppo, total_steps=cfg.total_steps, seed=3, eval_every=10**9
    )
    assert result.steps <= 1_000_000
    ev = evaluate(make_env("fetch", num_envs=200, dist="train", seed=5), result.agent, seed=5)
    assert ev.success_rate >= 0.95, ev

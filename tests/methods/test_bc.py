"""Behaviour cloning: the policy mean matches the demo actions and the rollout reaches the goal."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.methods.bc import learn_bc
from bcirl_cli.methods.bcirl import bc_loss
from bcirl_cli.presets import preset
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.learn import load_demos

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"


def _cfg(**kw):
    return preset("pointmass", "bc").model_copy(update={"iterations": 400, "eval_every": 100, **kw})


def _run(cfg, seed=0, progress=None):
    _, demos = load_demos(DEMOS, "pointmass")
    env = make_env("pointmass", num_envs=4, seed=0)
    eval_env = make_env("pointmass", num_envs=cfg.eval_episodes, dist="train", seed=1)
    return demos, env, learn_bc(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(seed), progress=progress)


# cached, not module-scoped: a module fixture would run before conftest's one-thread fixture
@pytest.fixture
def bc_run():
    return _bc_run()


@functools.cache
def _bc_run():
    calls: list[tuple] = []
    demos, env, res = _run(_cfg(), progress=lambda *a: calls.append(a))
    return demos, env, res, calls


def test_policy_mean_matches_demo_actions(bc_run):
    demos, env, res, _ = bc_run
    fresh = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=_cfg().ppo, seed=0)
    with torch.no_grad():
        untrained = float(bc_loss(fresh, fresh.actor_params, demos.obs, demos.actions))
    # measured: 1.17 untrained -> 3e-6 after 400 steps (2e-6 after the preset's 5000)
    assert res.metrics["bc_loss"] < 1e-3 < untrained / 100


def test_rollout_from_train_starts_reaches_the_goal(bc_run):
    _, _, res, _ = bc_run
    # measured 0.0022 (the demos end at ~0.002); starts are 1.0 from the goal
    assert res.metrics["train_distance"] < 0.02
    assert res.metrics["train_success"] >= 0.95
    assert res.curve[-1]["distance"] < 0.02 and [c["step"] for c in res.curve] == [100, 200, 300, 400]


def test_result_shape(bc_run):
    _, _, res, calls = bc_run
    assert res.reward is None and res.env_steps == 0
    p = res.agent.actor_params
    assert p.is_leaf and p.requires_grad and p.grad is None
    assert len(calls) == 400 and all(c[1] == 400 and c[2] == 0 for c in calls)
    assert "eval_distance" in calls[99][3] and "eval_distance" not in calls[0][3]


def test_same_seed_same_policy():
    cfg = _cfg(iterations=30, eval_every=30, eval_episodes=4)
    (_, _, a), (_, _, b) = _run(cfg, seed=2), _run(cfg, seed=2)
    assert torch.equal(a.agent.actor_params, b.agent.actor_params)
    assert a.metrics == b.metrics

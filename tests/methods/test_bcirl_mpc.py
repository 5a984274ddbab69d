"""BC-IRL-MPC: the reward gradient through the unrolled planner, learning from the shipped demos,
determinism, and the error for envs without known differentiable dynamics."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.config import BCIRLMPCConfig
from bcirl_cli.envs import make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.bcirl_mpc import demo_bc_loss, evaluate_planner, learn_bcirl_mpc, plan
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.seeds import Seeds


def _cfg(**kw: object) -> BCIRLMPCConfig:
    base = dict(
        iterations=300,
        reward_lr=3e-3,
        reward_batch=20,
        reward_hidden=(64,),
        plan_steps=10,
        plan_lr=0.5,
        eval_every=100,
        eval_episodes=40,
    )
    return BCIRLMPCConfig(**{**base, **kw})  # type: ignore[arg-type]


def _learn(demos: Demos, cfg: BCIRLMPCConfig, seed: int = 0):
    env = make_env("pointmass", num_envs=1, seed=seed)
    eval_env = make_env("pointmass", num_envs=cfg.eval_episodes, dist="train", seed=seed + 1)
    return learn_bcirl_mpc(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(seed))


def test_reward_gradient_matches_finite_differences(float64, demos, check_gradient):
    env = make_env("pointmass", num_envs=1, seed=0)
    d = Demos(obs=demos.obs.double(), actions=demos.actions.double(), next_obs=demos.next_obs.double())
    cfg = _cfg(plan_steps=4, plan_lr=0.3)
    torch.manual_seed(2)
    reward = RewardNet(RewardSpec(obs_dim=2, hidden=(8,)))
    psi = list(reward.parameters())
    idx = torch.arange(len(d))  # every step index, so masked (shorter) plans are covered too

    loss = demo_bc_loss(reward, env, d, idx, cfg)
    grads = torch.autograd.grad(loss, psi, allow_unused=True, materialize_grads=True)
    assert torch.cat([g.reshape(-1) for g in grads]).abs().max() > 1e-6, "the reward must move the plan"

    check_gradient(lambda: demo_bc_loss(reward, env, d, idx, cfg, create_graph=False), psi, grads)


def test_plan_shapes_and_box():
    env = make_env("pointmass", num_envs=1, seed=0)
    torch.manual_seed(0)
    reward = RewardNet(RewardSpec(obs_dim=2, hidden=(8,)))
    actions = plan(reward, env, torch.randn(6, 2), _cfg(plan_lr=50.0))
    assert actions.shape == (6, env.horizon, 2) and not actions.requires_grad
    assert actions.abs().max() <= 1.0  # tanh: inside the box without the env clip


def test_learning_from_shipped_demos_lowers_bc_loss_and_generalises(demos):
    cfg = _cfg()
    env = make_env("pointmass", num_envs=1, seed=0)
    torch.manual_seed(1)  # the initial reward learn_bcirl_mpc builds for seed 0
    init = RewardNet(RewardSpec(obs_dim=2, hidden=cfg.reward_hidden))
    bc0 = float(demo_bc_loss(init, env, demos, torch.arange(len(demos)), cfg, create_graph=False))
    dist0 = evaluate_planner(init, make_env("pointmass", num_envs=40, seed=5), cfg, seed=5).mean

    res = _learn(demos, cfg)
    assert res.agent is None and res.env_steps == 0 and len(res.curve) == 3
    assert res.metrics["bc_loss"] < 0.1 * bc0, (bc0, res.metrics)
    train = evaluate_planner(res.reward, make_env("pointmass", num_envs=40, seed=5), cfg, seed=5).mean
    assert train < 0.05 and train < 0.1 * dist0, (dist0, train)  # at init it walks away: ~1.1
    # the learned reward, not the demo actions, is what carries to the unseen test starts
    test = evaluate_planner(res.reward, make_env("pointmass", num_envs=40, dist="test", seed=6), cfg, seed=6)
    assert test.mean < 0.15, test.mean  # 0.04-0.07 over seeds 0-2


def test_deterministic_for_a_seed(demos):
    cfg = _cfg(iterations=20, eval_every=10, eval_episodes=8)
    a, b = _learn(demos, cfg, seed=3), _learn(demos, cfg, seed=3)
    assert a.metrics == b.metrics and a.curve == b.curve
    for p, q in zip(a.reward.parameters(), b.reward.parameters()):
        assert torch.equal(p, q)
    c = _learn(demos, cfg, seed=4)
    assert c.metrics != a.metrics


def test_env_without_known_dynamics_is_refused(demos):
    env = make_env("fetch", num_envs=1, seed=0)
    with pytest.raises(BcirlError, match="fetch.*pointmass"):
        learn_bcirl_mpc(env=env, eval_env=env, demos=demos, cfg=_cfg(), seeds=Seeds(0))

"""PPO pieces against hand computations, and PPO learning (slow)."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.envs import make_env
from bcirl_cli.rl.optim import AdamState, adam_step, clip_grad_norm
from bcirl_cli.rl.ppo import gae
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.train import train_ppo


def test_gae_matches_hand_computation():
    r = torch.tensor([[1.0], [0.0], [2.0]])
    v = torch.tensor([[0.5], [0.2], [1.0]])
    d = torch.tensor([[0.0], [0.0], [1.0]])
    g, lam = 0.9, 0.8
    d2 = 2.0 - 1.0  # last step is terminal: no bootstrap
    d1 = 0.0 + g * 1.0 - 0.2
    d0 = 1.0 + g * 0.2 - 0.5
    a2 = d2
    a1 = d1 + g * lam * a2
    a0 = d0 + g * lam * a1
    adv, ret = gae(r, v, d, gamma=g, lam=lam)
    assert torch.allclose(adv[:, 0], torch.tensor([a0, a1, a2]))
    assert torch.allclose(ret, adv + v)


def test_functional_adam_matches_torch_adam():
    torch.manual_seed(0)
    w = torch.randn(10)
    ref = w.clone().requires_grad_(True)
    opt = torch.optim.Adam([ref], lr=1e-2, eps=1e-5)
    p, st = w.clone().requires_grad_(True), AdamState.zeros_like(w)
    for _i in range(5):
        g = torch.randn(10)
        ref.grad = g.clone()
        opt.step()
        p, st = adam_step(p, g, st, lr=1e-2, eps=1e-5)
    assert torch.allclose(p, ref, atol=1e-6)


def test_clip_grad_norm_scales_to_max():
    g = torch.tensor([3.0, 4.0])
    assert torch.allclose(clip_grad_norm(g, 1.0).norm(), torch.tensor(1.0), atol=1e-5)
    assert torch.equal(clip_grad_norm(g, 10.0), g)


def _short_run(seed: int) -> torch.Tensor:
    cfg = PPOConfig(num_envs=32, lr=3e-4)
    env = make_env("pointmass", num_envs=32, seed=seed)
    ev = make_env("pointmass", num_envs=8, seed=seed + 1)
    res = train_ppo(env=env, eval_env=ev, reward_fn=None, cfg=cfg, total_steps=32 * 5 * 10, seeds=Seeds(seed))
    return res.agent.actor_params.detach()


def test_same_seed_same_policy():
    assert torch.equal(_short_run(0), _short_run(0))
    assert not torch.equal(_short_run(0), _short_run(1))


def test_ppo_improves_on_the_hand_engineered_reward():
    """A short run already moves the deterministic policy much closer to the goal."""
    cfg = PPOConfig(num_envs=256, lr=1e-3, lr_decay=False)
    env = make_env("pointmass", num_envs=256, seed=0)
    ev = make_env("pointmass", num_envs=100, seed=1)
    res = train_ppo(env=env, eval_env=ev, reward_fn=None, cfg=cfg, total_steps=1280 * 60, seeds=Seeds(0))
    assert res.final.mean < 0.5  # starts at 1.0 (the unit circle)


@pytest.mark.slow
def test_ppo_reaches_the_goal_within_5m_steps():
    cfg = PPOConfig(num_envs=256, lr=3e-4, lr_decay=True)
    env = make_env("pointmass", num_envs=256, seed=0)
    ev = make_env("pointmass", num_envs=100, seed=1)
    res = train_ppo(env=env, eval_env=ev, reward_fn=None, cfg=cfg, total_steps=2_000_000, seeds=Seeds(0))
    assert res.final.mean < 0.05

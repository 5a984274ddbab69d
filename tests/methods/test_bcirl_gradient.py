"""The reward gradient through the PPO update against central finite differences (float64)."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.envs import make_env
from bcirl_cli.methods.bcirl import bc_loss, differentiable_inner_update
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.ppo import Rollout, rollout


def _double(ro: Rollout) -> Rollout:
    return Rollout(**{k: v.double() for k, v in vars(ro).items()})


@pytest.mark.parametrize("K", [1, 2])
def test_reward_gradient_matches_finite_differences(float64, K, check_gradient):
    cfg = PPOConfig(num_envs=16, num_steps=5, epochs=2, minibatches=4, hidden=(16, 16), lr=3e-3)
    env = make_env("pointmass", num_envs=16, seed=3)
    agent0 = Agent.create(obs_dim=2, act_dim=2, cfg=cfg, seed=0)
    # fixed data: K rollouts and their old log-probs are constants of the function being checked
    rollouts = []
    for k in range(K):
        ro = rollout(env, agent0, generator=torch.Generator().manual_seed(10 + k))
        rollouts.append(_double(ro))
    torch.manual_seed(1)
    reward = RewardNet(RewardSpec(obs_dim=2, hidden=(8,)))
    demo_obs, demo_act = torch.randn(20, 2), torch.rand(20, 2) * 2 - 1

    def meta_loss() -> torch.Tensor:
        agent = Agent.create(obs_dim=2, act_dim=2, cfg=cfg, seed=0)  # same initial policy each call
        for k, ro in enumerate(rollouts):
            # critic held fixed: its update depends on psi only through detached targets
            differentiable_inner_update(
                agent, reward, ro, cfg, lr=cfg.lr, generator=torch.Generator().manual_seed(k), update_critic=False
            )
        return bc_loss(agent, agent.actor_params, demo_obs, demo_act)

    psi = list(reward.parameters())
    grads = torch.autograd.grad(meta_loss(), psi)
    flat_grad = torch.cat([g.reshape(-1) for g in grads])
    assert flat_grad.abs().max() > 1e-8, "the reward must influence the BC loss"

    check_gradient(meta_loss, psi, grads, what=f"K={K}: ")

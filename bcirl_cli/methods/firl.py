"""f-IRL (Ni et al. 2020), Jensen-Shannon version: match the expert's state marginal.

f-IRL needs no adversarial reward: the gradient of D_f(rho_E || rho_theta) w.r.t. the reward is
(1 / (alpha T)) Cov_{tau ~ pi}( sum_t h_f(u(s_t)), sum_t grad r(s_t) ), with the density ratio
u = rho_E / rho_theta read off a state classifier D (expert = 1): u = D / (1 - D), so log u is
D's logit z. For JS, h_f(u) = -log((1 + u) / 2) = log 2 - softplus(z). The classifier is trained
alongside by BCE on expert vs. rollout next-states; the reward is clamped as in the paper so
the covariance step cannot push it without bound on states the policy never leaves.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from bcirl_cli.config import FIRLConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.irl_loop import StateRewardObjective, bce_step, irl_learner, sample_demos, sample_transitions
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.nets import RewardNet, RewardSpec, mlp
from bcirl_cli.rl.ppo import Rollout

_LOG2 = math.log(2.0)


def js_h(logit: torch.Tensor) -> torch.Tensor:
    """h_f of the JS divergence at u = exp(logit): log 2 + log(1 - D), in a stable form."""
    return _LOG2 - F.softplus(logit)


class FIRLObjective(StateRewardObjective):
    def __init__(self, *, obs_dim: int, cfg: FIRLConfig) -> None:
        self.reward = RewardNet(
            RewardSpec(obs_dim=obs_dim, hidden=cfg.reward_hidden, clamp=cfg.reward_clamp, inputs=cfg.reward_inputs)
        )
        self.disc = mlp((obs_dim, *cfg.disc_hidden, 1))  # logit of "expert state"
        self.opt = torch.optim.Adam(self.reward.parameters(), lr=cfg.reward_lr)
        self.disc_opt = torch.optim.Adam(self.disc.parameters(), lr=cfg.disc_lr)
        self.cfg = cfg

    def logit(self, states: torch.Tensor) -> torch.Tensor:
        return self.disc(states).squeeze(-1)

    def update_disc(self, ro: Rollout, demos: Demos, *, generator: torch.Generator) -> dict[str, float]:
        """``disc_updates`` BCE steps; stats of the last one (accuracy on its batch, before the step)."""
        n = self.cfg.reward_batch
        for _ in range(self.cfg.disc_updates):
            e = self.logit(sample_demos(demos, n, generator).next_obs)
            p = self.logit(sample_transitions(ro, n, generator)["next_obs"])
            stats = bce_step(self.disc_opt, e, p)
        return {"disc_loss": stats["loss"], "disc_acc": stats["disc_acc"]}

    def reward_loss(self, ro: Rollout) -> torch.Tensor:
        """A surrogate whose gradient is f-IRL's: the covariance over the rollout's N trajectories."""
        T = ro.next_obs.shape[0]
        with torch.no_grad():
            H = js_h(self.logit(ro.next_obs)).sum(0)  # (N,)
        R = self.reward(ro.next_obs).sum(0)  # (N,)
        return ((H - H.mean()) * (R - R.mean())).mean() / (self.cfg.alpha * T)

    def update(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> dict[str, float]:
        stats = self.update_disc(ro, demos, generator=generator)
        return {"loss": self.step(self.reward_loss(ro)), **stats}


def _make(env: BatchedEnv, demos: Demos, cfg: FIRLConfig) -> FIRLObjective:
    return FIRLObjective(obs_dim=env.obs_dim, cfg=cfg)


learn_firl = irl_learner(_make)

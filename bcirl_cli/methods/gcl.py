"""Guided cost learning (Finn et al. 2016): trajectory-level MaxEnt IRL with a sampled partition function.

The model is p(tau) = exp R(tau) / Z with R(tau) = sum_t r(s'_t). Z is estimated by importance
sampling from the trajectories the current policy just produced (the "guiding" distribution the
loop keeps improving with PPO on r) and the demo batch, under a mixture of the policy and a fixed
density fitted to the demos, so the loss is -mean_demo R + log Z_hat. The dynamics are
deterministic, so log q(tau) of a trajectory is the sum of its (executed) action log-probabilities.
"""

from __future__ import annotations

import math
from typing import Callable

import torch
from torch import nn

from bcirl_cli.config import GCLConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.irl_loop import StateRewardObjective, irl_learner
from bcirl_cli.rl.agent import Agent, executed_logprob
from bcirl_cli.rl.nets import RewardNet, RewardSpec, mlp
from bcirl_cli.rl.ppo import Rollout


def _per_trajectory(
    logprob: Callable[[torch.Tensor, torch.Tensor], torch.Tensor], obs: torch.Tensor, actions: torch.Tensor
) -> torch.Tensor:
    """sum_t logprob(s_t, a_t) for (B, T, ...) trajectories, in one batched call (no graph)."""
    B, T = obs.shape[:2]
    with torch.no_grad():
        return logprob(obs.reshape(B * T, -1), actions.reshape(B * T, -1)).reshape(B, T).sum(1)


def trajectory_logq(agent: Agent, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """sum_t log pi(executed a_t | s_t) for (B, T, ...) trajectories (no graph)."""

    def logq(o: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        mean, log_std = agent.actor(agent.actor_params, o)
        return executed_logprob(mean, log_std, a)

    return _per_trajectory(logq, obs, actions)


class DemoDensity(nn.Module):
    """q_demo: a Gaussian policy fitted once, by maximum likelihood of the executed demo actions.

    The "rough density estimate trained on the demonstrations" of GCL's mixture proposal. It does
    not move with the policy, so a demo's weight exp(R - log mu) stays below 2 exp(R) / q_demo
    however narrow the policy becomes. The std floor keeps a handful of demos (the
    point mass has 20 transitions) from fitting a near-delta density.
    """

    def __init__(self, *, obs_dim: int, act_dim: int, min_std: float, hidden: tuple[int, ...] = (64,)) -> None:
        super().__init__()
        self.mean = mlp((obs_dim, *hidden, act_dim), out_gain=0.01)
        self.log_std = nn.Parameter(torch.zeros(act_dim))
        self.min_log_std = math.log(min_std)

    def logprob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        log_std = self.log_std.clamp(min=self.min_log_std).expand(obs.shape[0], -1)
        return executed_logprob(self.mean(obs), log_std, actions)

    def fit(self, demos: Demos, *, steps: int, lr: float = 1e-3) -> float:
        """Full-batch Adam on the mean negative log-likelihood; returns the final one."""
        opt = torch.optim.Adam(self.parameters(), lr=lr)
        for _ in range(steps):
            nll = -self.logprob(demos.obs, demos.actions).mean()
            opt.zero_grad()
            nll.backward()
            opt.step()
        self.requires_grad_(False)
        with torch.no_grad():
            return float(-self.logprob(demos.obs, demos.actions).mean())

    def trajectory_logq(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """sum_t log q_demo(executed a_t | s_t) for (B, T, ...) trajectories (no graph)."""
        return _per_trajectory(self.logprob, obs, actions)


def demo_trajectories(demos: Demos, horizon: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Demos as whole episodes: obs, actions, next_obs each (episodes, T, dim)."""
    m = len(demos)
    if m % horizon:
        raise ValueError(f"{m} demo transitions are not whole episodes of horizon {horizon}")
    shape = lambda x: x.reshape(m // horizon, horizon, x.shape[1])  # noqa: E731
    return shape(demos.obs), shape(demos.actions), shape(demos.next_obs)


class GCLObjective(StateRewardObjective):
    """The GCL reward step, with the demos mixed into the importance samples.

    Why the demos join the sample set (as Finn et al. do): with policy samples alone, Z_hat
    ignores the demos, so raising r on demo states and lowering it on the policy's lowers the
    loss without bound, and an early policy far from the demos makes that the whole gradient.
    With the M demos among the n samples, Jensen gives log Z_hat >= log(M/n) + mean_demo(R - log q),
    so the loss is bounded below by -mean_demo log q + log(M/n) whatever r is.

    Every sample j, demo or rollout, is weighted by one proposal mu: with ``proposal="mixture"``
    (the default) mu = 1/2 pi + 1/2 q_demo, Finn et al.'s mixture with a fixed ``DemoDensity``;
    with ``"policy"``, mu = pi, the current policy's likelihood alone. The estimate is
    sum_j exp(R_j - log mu(tau_j)) / n. Why the mixture: with mu = pi, once the policy narrows the
    demos' log pi falls, their weights take over Z_hat, and Z_hat's gradient then only moves the
    reward on demo states, so the policy drifts back out (docs/pointmass.md). Both sample sets are
    measured by the likelihood of their *executed* actions (``executed_logprob``) rather than the
    rollout's raw log-probs: with raw densities, a mean pushed past the action bound hands Z_hat
    to the demo terms in the same way. The loop calls ``update`` before the PPO update, so the current actor is the
    one that produced the rollout. The arena's wall clip (another many-to-one map) is ignored.
    """

    def __init__(self, *, obs_dim: int, horizon: int, cfg: GCLConfig, demo_density: DemoDensity | None = None) -> None:
        self.reward = RewardNet(RewardSpec(obs_dim=obs_dim, hidden=cfg.reward_hidden, inputs=cfg.reward_inputs))
        self.opt = torch.optim.Adam(self.reward.parameters(), lr=cfg.reward_lr)
        self.horizon = horizon
        self.demo_batch = max(1, cfg.reward_batch // horizon)  # trajectories per reward step
        self.demo_density = demo_density

    def log_proposal(self, agent: Agent, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log mu(tau) of (B, T, ...) trajectories: the policy's, or its mixture with q_demo."""
        log_pi = trajectory_logq(agent, obs, actions)
        if self.demo_density is None:
            return log_pi
        return torch.logaddexp(log_pi, self.demo_density.trajectory_logq(obs, actions)) - math.log(2.0)

    def loss(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> tuple[torch.Tensor, dict]:
        """The GCL loss on a random demo batch against ``ro`` (differentiable in the reward)."""
        obs, actions, next_obs = demo_trajectories(demos, self.horizon)
        idx = torch.randint(obs.shape[0], (self.demo_batch,), generator=generator)
        obs, actions, next_obs = obs[idx], actions[idx], next_obs[idx]
        demo_logq = self.log_proposal(agent, obs, actions)  # (B,)
        policy_logq = self.log_proposal(agent, ro.obs.transpose(0, 1), ro.actions.transpose(0, 1))  # (N,)
        demo_R = self.reward(next_obs).sum(1)  # (B,)
        policy_R = self.reward(ro.next_obs).sum(0)  # (N,)
        log_w = torch.cat([demo_R - demo_logq, policy_R - policy_logq])
        log_z = torch.logsumexp(log_w, 0) - math.log(log_w.numel())
        loss = -demo_R.mean() + log_z
        stats = {"demo_return": float(demo_R.detach().mean()), "sample_return": float(policy_R.detach().mean())}
        return loss, stats

    def update(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> dict[str, float]:
        loss, stats = self.loss(ro, agent, demos, generator=generator)
        return {"loss": self.step(loss), **stats}


def _make(env: BatchedEnv, demos: Demos, cfg: GCLConfig) -> GCLObjective:
    demo_trajectories(demos, env.horizon)  # fail before any env step if demos are not whole episodes
    density = None
    if cfg.proposal == "mixture":
        density = DemoDensity(obs_dim=env.obs_dim, act_dim=env.act_dim, min_std=cfg.demo_density_min_std)
        density.fit(demos, steps=cfg.demo_density_steps)
    return GCLObjective(obs_dim=env.obs_dim, horizon=env.horizon, cfg=cfg, demo_density=density)


learn_gcl = irl_learner(_make)

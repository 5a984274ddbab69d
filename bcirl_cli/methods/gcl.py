"""Guided cost learning (Finn et al. 2016): trajectory-level MaxEnt IRL with a sampled partition function.

The model is p(tau) = exp R(tau) / Z with R(tau) = sum_t r(s'_t). Z is estimated by importance
sampling from the trajectories the current policy just produced (the "guiding" distribution the
loop keeps improving with PPO on r), so the loss is -mean_demo R + log Z_hat. The dynamics are
deterministic, so log q(tau) of a trajectory is the sum of its (executed) action log-probabilities.
"""

from __future__ import annotations

import math
import torch

from bcirl_cli.config import GCLConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.irl_loop import StateRewardObjective, irl_learner
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.ppo import Agent, Rollout


def executed_logprob(mean: torch.Tensor, log_std: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    """Log-likelihood of the action the env executes, clip(a, -1, 1), under the Gaussian policy.

    Every command past a bound executes as the bound, so a component at +-1 has probability mass
    P(a >= 1) (resp. P(a <= -1)); inside the box it is the Gaussian density. This is the density
    of the trajectory itself (a state sequence), and the one that matters for demos: their actions
    are executed ones, often at the bound, and a policy whose mean PPO pushed past the bound in
    the demo's direction reproduces them exactly, while its raw density at +-1 would call them
    nearly impossible and let them swamp Z_hat.
    """
    a = action.clamp(-1.0, 1.0)
    std = log_std.exp()
    inside = -0.5 * ((a - mean) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
    high = torch.special.log_ndtr((mean - 1.0) / std)
    low = torch.special.log_ndtr((-1.0 - mean) / std)
    return torch.where(a >= 1.0, high, torch.where(a <= -1.0, low, inside)).sum(-1)


def trajectory_logq(agent: Agent, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """sum_t log pi(executed a_t | s_t) for (B, T, ...) trajectories (no graph)."""
    B, T = obs.shape[:2]
    with torch.no_grad():
        mean, log_std = agent.actor(agent.actor_params, obs.reshape(B * T, -1))
        return executed_logprob(mean, log_std, actions.reshape(B * T, -1)).reshape(B, T).sum(1)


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

    The demos' density is approximated, as in the paper, by the current policy's likelihood of
    the demo actions, so every sample has the same proposal pi(tau) and the estimate is
    sum_j exp(R_j - log pi(tau_j)) / n; nothing but the policy is needed. Both sample sets are
    measured by the likelihood of their *executed* actions (``executed_logprob``) rather than
    the rollout's raw log-probs: with raw densities, once PPO drove the (unsquashed) mean past
    the action bound, the demo terms took over Z_hat (loss ~150 at 300k steps on the point mass)
    and the policy drifted off; with executed ones the loss stayed ~7-19 and the policy kept
    near the goal. The loop calls ``update`` before the PPO update, so the current actor is the
    one that produced the rollout. The arena's wall clip (another many-to-one map) is ignored.
    """

    def __init__(self, *, obs_dim: int, horizon: int, cfg: GCLConfig) -> None:
        self.reward = RewardNet(RewardSpec(obs_dim=obs_dim, hidden=cfg.reward_hidden))
        self.opt = torch.optim.Adam(self.reward.parameters(), lr=cfg.reward_lr)
        self.horizon = horizon
        self.demo_batch = max(1, cfg.reward_batch // horizon)  # trajectories per reward step

    def loss(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> tuple[torch.Tensor, dict]:
        """The GCL loss on a random demo batch against ``ro`` (differentiable in the reward)."""
        obs, actions, next_obs = demo_trajectories(demos, self.horizon)
        idx = torch.randint(obs.shape[0], (self.demo_batch,), generator=generator)
        obs, actions, next_obs = obs[idx], actions[idx], next_obs[idx]
        demo_logq = trajectory_logq(agent, obs, actions)  # (B,)
        policy_logq = trajectory_logq(agent, ro.obs.transpose(0, 1), ro.actions.transpose(0, 1))  # (N,)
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
    return GCLObjective(obs_dim=env.obs_dim, horizon=env.horizon, cfg=cfg)


learn_gcl = irl_learner(_make)

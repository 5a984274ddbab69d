"""AIRL (Fu et al. 2018) with a state-only reward, as the paper's main baseline.

The discriminator's logit is f(s, s') - log pi(a|s), with f = g(s') + gamma h(s') - h(s): g is
the reward (registered and transferred), h a shaping term that soaks up the value-like part of
f so that g can stay state-only (the paper transfers g alone). g sees the state an action
leads to, as every reward in this tool does (r_psi(s')); Fu et al. write g(s), which differs
only by a one-step shift on these fixed-horizon tasks. The policy maximises the logit itself,
log D - log(1 - D), by PPO.

log pi is the likelihood of the *executed* (clipped) action by default. With the raw Gaussian
density, the -log pi in the policy's reward pays for a wider std without changing what the env
executes, so PPO widens it without bound (docs/pointmass.md and docs/obstacle.md measure it).
"""

from __future__ import annotations

import torch

from bcirl_cli.config import AIRLConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.irl_loop import bce_step, irl_learner
from bcirl_cli.rl.agent import Agent, executed_logprob, gaussian_logprob
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.ppo import Rollout


class AIRLObjective:
    def __init__(self, *, obs_dim: int, horizon: int, cfg: AIRLConfig) -> None:
        gains = dict(out_gain=cfg.reward_init_gain, in_gain=cfg.reward_feature_gain)
        self.reward = RewardNet(
            RewardSpec(obs_dim=obs_dim, hidden=cfg.reward_hidden, inputs=cfg.reward_inputs), **gains
        )
        self.shaping = RewardNet(
            RewardSpec(obs_dim=obs_dim, hidden=cfg.shaping_hidden, inputs=cfg.reward_inputs), **gains
        )
        self.opt = torch.optim.Adam([*self.reward.parameters(), *self.shaping.parameters()], lr=cfg.reward_lr)
        self.horizon, self.gamma, self.batch = horizon, cfg.ppo.gamma, cfg.reward_batch
        self.raw, self.none = cfg.logprob == "raw", cfg.logprob == "none"

    def log_pi(
        self, agent: Agent, obs: torch.Tensor, actions: torch.Tensor, stored: torch.Tensor | None = None
    ) -> torch.Tensor:
        """log pi(a|s) under the current actor (no graph), of any leading shape. ``stored``: the
        rollout's own log-probs of these actions, which are the raw density, used as they are."""
        if self.none:
            return torch.zeros(obs.shape[:-1])
        if self.raw and stored is not None:
            return stored
        logprob = gaussian_logprob if self.raw else executed_logprob
        lead = obs.shape[:-1]
        with torch.no_grad():
            mean, log_std = agent.actor(agent.actor_params, obs.reshape(-1, obs.shape[-1]))
            return logprob(mean, log_std, actions.reshape(-1, actions.shape[-1])).reshape(lead)

    def f(self, obs: torch.Tensor, next_obs: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """The shaped reward g(s') + gamma h(s') - h(s); no h(s') after the last step."""
        return self.reward(next_obs) + self.gamma * (1.0 - done) * self.shaping(next_obs) - self.shaping(obs)

    def update(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> dict[str, float]:
        T, N = ro.obs.shape[:2]
        i = torch.randint(T * N, (self.batch,), generator=generator)
        flat = lambda x: x.reshape(T * N, *x.shape[2:])[i]  # noqa: E731
        # the loop calls this before the PPO update: the current actor produced the rollout
        p_obs, p_act = flat(ro.obs), flat(ro.actions)
        p_logp = self.log_pi(agent, p_obs, p_act, stored=flat(ro.logprobs))
        p_logit = self.f(p_obs, flat(ro.next_obs), flat(ro.dones)) - p_logp

        j = torch.randint(len(demos), (self.batch,), generator=generator)
        d_obs, d_act, d_next = demos.obs[j], demos.actions[j], demos.next_obs[j]
        d_done = ((j % self.horizon) == self.horizon - 1).to(d_obs.dtype)  # demos are whole episodes in order
        e_logit = self.f(d_obs, d_next, d_done) - self.log_pi(agent, d_obs, d_act)

        return bce_step(self.opt, e_logit, p_logit)

    def policy_reward(self, ro: Rollout, agent: Agent) -> torch.Tensor:
        return self.f(ro.obs, ro.next_obs, ro.dones) - self.log_pi(agent, ro.obs, ro.actions, stored=ro.logprobs)


def _make(env: BatchedEnv, demos: Demos, cfg: AIRLConfig) -> AIRLObjective:
    if len(demos) % env.horizon:
        raise ValueError(f"{len(demos)} demo transitions are not whole episodes of {env.horizon} steps")
    return AIRLObjective(obs_dim=env.obs_dim, horizon=env.horizon, cfg=cfg)


learn_airl = irl_learner(_make)

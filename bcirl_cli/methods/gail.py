"""GAIL (Ho & Ermon 2016) with a state-only discriminator D(s').

GAIL's product is its policy; the discriminator's logit log D - log(1 - D) is what that policy
maximises, and is registered as a pseudo-reward so the artefact has the same shape as the IRL
methods' (the paper: it cannot train a new policy from scratch, so only its policy is evaluated,
zero-shot). The discriminator sees the next state only, like every reward here, so the
pseudo-reward plugs into ``transfer`` unchanged for anyone who wants to see it fail.
"""

from __future__ import annotations

import torch

from bcirl_cli.config import GAILConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.irl_loop import StateRewardObjective, bce_step, irl_learner, sample_demos, sample_transitions
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.ppo import Rollout


class GAILObjective(StateRewardObjective):
    def __init__(self, *, obs_dim: int, cfg: GAILConfig) -> None:
        self.reward = RewardNet(
            RewardSpec(obs_dim=obs_dim, hidden=cfg.reward_hidden, inputs=cfg.reward_inputs),
            out_gain=cfg.reward_init_gain,
            in_gain=cfg.reward_feature_gain,
        )  # the logit
        self.opt = torch.optim.Adam(self.reward.parameters(), lr=cfg.reward_lr)
        self.batch = cfg.reward_batch

    def update(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> dict[str, float]:
        p_logit = self.reward(sample_transitions(ro, self.batch, generator)["next_obs"])
        e_logit = self.reward(sample_demos(demos, self.batch, generator).next_obs)
        return bce_step(self.opt, e_logit, p_logit)


def _make(env: BatchedEnv, demos: Demos, cfg: GAILConfig) -> GAILObjective:
    return GAILObjective(obs_dim=env.obs_dim, cfg=cfg)


learn_gail = irl_learner(_make)

"""The reward probe: a new policy trained from scratch on a frozen copy of the current reward.

A reward is used by training a fresh policy on it, so that is how a reward-learning run measures
it while it learns (``rl.loop.run_loop`` calls the probe every ``every`` outer iterations). A
probe is exactly ``bcirl transfer --reward R --dist train --steps STEPS --episodes EPISODES
--seed SEED`` of a snapshot R: the same envs, streams, PPO settings and final evaluation, so its
metric is that transfer's to the last bit (tests/rl/test_probe.py). It observes only: its envs
are its own, and the global torch RNG it reseeds is put back, so the run learns the same bytes.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import torch
from torch import nn

from bcirl_cli.config import PPOConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.rl.evaluation import Evaluation, evaluate
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.train import train_ppo


@dataclass(frozen=True)
class Probe:
    every: int  # outer iterations between probes
    steps: int  # env steps of the new policy's PPO
    episodes: int  # deterministic evaluation episodes, one per env copy
    ppo: PPOConfig  # the policy settings a transfer of the reward trains with
    seed: int  # the transfer seed it equals

    def due(self, iteration: int) -> bool:
        """Whether the probe runs after outer iteration ``iteration`` (0-based)."""
        return (iteration + 1) % self.every == 0

    def on(self, env: BatchedEnv, reward: nn.Module) -> "BoundProbe":
        """This probe of ``reward`` (as it is when it runs) on ``env``'s task: what a loop takes."""
        return BoundProbe(self, env, reward)

    def on_stack(self, envs: Sequence[BatchedEnv], rewards: Sequence[nn.Module], seeds: Sequence[int]) -> "StackProbe":
        """A stack of seeds' probes: each seed's reward probed as its own run's would be (its seed)."""
        return StackProbe(
            [dataclasses.replace(self, seed=s).on(e, r) for e, r, s in zip(envs, rewards, seeds, strict=True)]
        )

    def __call__(self, env: BatchedEnv, reward: nn.Module) -> Evaluation:
        """Train a new policy on ``reward`` as it is now, on ``env``'s task and distribution."""
        frozen = copy.deepcopy(reward).requires_grad_(False)
        seeds = Seeds(self.seed)

        def reward_fn(next_obs: torch.Tensor) -> torch.Tensor:
            with torch.no_grad():
                return frozen(next_obs)

        with torch.random.fork_rng(devices=[]):  # Agent.create reseeds the global RNG
            train_env = env.sibling(num_envs=self.ppo.num_envs, seed=seeds.train_env)
            final_env = env.sibling(num_envs=self.episodes, seed=seeds.final_env)
            # the loop's own curve and final evaluations run on a one-copy env: they never touch training
            loop_env = env.sibling(num_envs=1, seed=seeds.curve_env)
            try:
                result = train_ppo(
                    env=train_env,
                    eval_env=loop_env,
                    reward_fn=reward_fn,
                    cfg=self.ppo,
                    total_steps=self.steps,
                    seeds=seeds,
                    eval_every=_NEVER,
                )
                return evaluate(final_env, result.agent, seed=seeds.transfer_eval)
            finally:
                for e in (train_env, final_env, loop_env):
                    e.close()


@dataclass(frozen=True)
class BoundProbe:
    probe: Probe
    env: BatchedEnv
    reward: nn.Module

    def due(self, iteration: int) -> bool:
        return self.probe.due(iteration)

    def run(self) -> Evaluation:
        return self.probe(self.env, self.reward)


@dataclass(frozen=True)
class StackProbe:
    members: Sequence[BoundProbe]

    def due(self, iteration: int) -> bool:
        return self.members[0].due(iteration)

    def run(self) -> list[Evaluation]:
        return [m.run() for m in self.members]


#: updates between a probe's curve evaluations: never (its final evaluation is the transfer's own)
_NEVER = 2**62

"""The interface every reward/imitation method implements.

A method is a pure function of (env, demos, config, seed): it opens no file and prints nothing,
and returns the learned reward and/or policy with its metrics. The pipeline does the IO.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import torch

from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.loop import Progress
from bcirl_cli.rl.nets import RewardNet
from bcirl_cli.rl.probe import Probe
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds


@dataclass(frozen=True)
class Demos:
    """Expert transitions, flattened over episodes: obs (M, obs_dim), actions (M, act_dim), next_obs."""

    obs: torch.Tensor
    actions: torch.Tensor
    next_obs: torch.Tensor

    def __post_init__(self) -> None:
        m = self.obs.shape[0]
        if self.actions.shape[0] != m or self.next_obs.shape != self.obs.shape or self.obs.ndim != 2:
            raise ValueError(
                f"demo shapes disagree: obs {tuple(self.obs.shape)}, actions {tuple(self.actions.shape)}, "
                f"next_obs {tuple(self.next_obs.shape)}"
            )

    def __len__(self) -> int:
        return self.obs.shape[0]

    def check_env(self, env: BatchedEnv) -> None:
        if self.obs.shape[1] != env.obs_dim or self.actions.shape[1] != env.act_dim:
            raise ValueError(
                f"demos have obs/action size {self.obs.shape[1]}/{self.actions.shape[1]}, "
                f"env {env.env_id!r} has {env.obs_dim}/{env.act_dim}"
            )


@dataclass
class MethodResult:
    reward: RewardNet | None  # None for pure imitation (BC)
    agent: Agent | None  # the policy trained during reward learning, if any
    curve: list[dict[str, float]] = field(default_factory=list)
    metrics: dict[str, float | None] = field(default_factory=dict)
    env_steps: int = 0


class Method(Protocol):
    def __call__(
        self,
        *,
        env: BatchedEnv,
        eval_env: BatchedEnv,
        demos: Demos,
        cfg: object,
        seeds: Seeds,
        progress: Progress | None = None,
        checkpoint: Checkpoint | None = None,
        probe: Probe | None = None,
    ) -> MethodResult: ...

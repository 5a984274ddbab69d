"""Deterministic evaluation: one episode per env copy of a policy (or any controller), the task
metric per episode, and its mean, standard error and success rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence, overload

import torch

from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.stack import Envs, EnvStack


@dataclass
class Evaluation:
    mean: float
    stderr: float
    success_rate: float
    distances: torch.Tensor = field(repr=False)


@overload
def evaluate(env: BatchedEnv, agent: Agent, *, seed: int) -> Evaluation: ...
@overload
def evaluate(env: EnvStack, agent: Agent, *, seed: Sequence[int]) -> list[Evaluation]: ...


def evaluate(env: Envs, agent: Agent, *, seed: Any) -> Evaluation | list[Evaluation]:
    """Deterministic episodes (clipped mean action), one per env copy; the task metric per episode."""
    return evaluate_controller(env, lambda obs: agent.act(obs, deterministic=True), seed=seed)


Act = Callable[[torch.Tensor], torch.Tensor]


@overload
def evaluate_controller(env: BatchedEnv, act: Act, *, seed: int) -> Evaluation: ...
@overload
def evaluate_controller(env: EnvStack, act: Act, *, seed: Sequence[int]) -> list[Evaluation]: ...


def evaluate_controller(env: Envs, act: Act, *, seed: Any) -> Evaluation | list[Evaluation]:
    """One episode per env copy of ``act(obs) -> action`` (which may read ``env.t``, e.g. a planner).

    On a stack of envs (``rl.stack.EnvStack``), ``seed`` is one per env and the result is one
    ``Evaluation`` per seed."""
    obs = env.reset_torch(seed)
    while True:
        step = env.step_torch(act(obs))
        obs = step.obs
        if step.done:
            break
    d = step.info["distance"]
    if d.dim() == 2:
        return [_evaluation(row, env.success_threshold) for row in d]
    return _evaluation(d, env.success_threshold)


def _evaluation(d: torch.Tensor, threshold: float) -> Evaluation:
    n = d.numel()
    se = float(d.std() / math.sqrt(n)) if n > 1 else 0.0
    return Evaluation(float(d.mean()), se, float((d < threshold).float().mean()), d)

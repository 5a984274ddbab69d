"""Several seeds of one run trained side by side, as one batched computation.

A stack of S seeds puts a leading seed axis on everything that is per seed: parameters and Adam
moments (S, P), batches (S, B, ...), and axis 1 of a rollout's (T, S, N, ...) tensors. Every op
the RL code runs is then per seed along that axis, so each seed's numbers are bitwise those of
its own single-seed run on CPU (``rl.nets.linear`` says where that takes care): what is shared is
the per-op overhead, which is most of a small task's update time.

A stack of one seed is the seed's own object (no seed axis): single runs keep their bytes and
their code path. Random draws come from each seed's own generator, in the order a single run
makes them, and are stacked.
"""

from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

from bcirl_cli.envs.base import BatchedEnv, StepResult
from bcirl_cli.rl.nets import RewardNet


class GeneratorStack:
    """One torch generator per seed; each draw is made per seed and stacked on axis 0."""

    def __init__(self, generators: Sequence[torch.Generator]) -> None:
        self.generators = list(generators)

    def __len__(self) -> int:
        return len(self.generators)

    def randn(self, shape: Sequence[int]) -> torch.Tensor:
        return torch.stack([torch.randn(tuple(shape), generator=g) for g in self.generators])

    def randperm(self, n: int) -> torch.Tensor:
        return torch.stack([torch.randperm(n, generator=g) for g in self.generators])


Generator = torch.Generator | GeneratorStack


def randn(shape: Sequence[int], generator: Generator) -> torch.Tensor:
    """Standard normal draws of ``shape`` (whose axis 0 is the seed axis for a stack)."""
    if isinstance(generator, GeneratorStack):
        return generator.randn(shape[1:])
    return torch.randn(tuple(shape), generator=generator)


def randperm(n: int, generator: Generator) -> torch.Tensor:
    """A permutation of range(n), (n,), or one per seed, (S, n)."""
    if isinstance(generator, GeneratorStack):
        return generator.randperm(n)
    return torch.randperm(n, generator=generator)


def take(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """``x[index]`` along the batch axis; per seed when ``index`` is (S, n) and x is (S, B, ...)."""
    if index.dim() == 1:
        return x[index]
    return x[torch.arange(index.shape[0]).unsqueeze(1), index]


def per_seed(t: torch.Tensor) -> float | list[float]:
    """A statistic as Python numbers: a float, or one per seed of a stack."""
    t = t.detach()
    return float(t) if t.dim() == 0 else [float(v) for v in t]


def seed_major(x: torch.Tensor, *, stacked: bool) -> torch.Tensor:
    """(T, N, ...) -> (T*N, ...); for a stack (T, S, N, ...) -> (S, T*N, ...), each seed's rows in
    the order of its single run."""
    if not stacked:
        return x.reshape(-1, *x.shape[2:])
    return x.movedim(1, 0).reshape(x.shape[1], -1, *x.shape[3:])


def generators(seeds: Sequence[int]) -> Generator:
    gens = [torch.Generator().manual_seed(s) for s in seeds]
    return gens[0] if len(gens) == 1 else GeneratorStack(gens)


class EnvStack:
    """S envs of one task, one per seed, stepped together: observations (S, N, obs_dim).

    Each env keeps its own generator (start states), so each seed's episodes are those of its
    own single run.
    """

    def __init__(self, envs: Sequence[BatchedEnv]) -> None:
        first = envs[0]
        if any(type(e) is not type(first) or e.num_envs != first.num_envs for e in envs):
            raise ValueError("a stack holds envs of one task with the same number of copies")
        self.envs = list(envs)
        self.env_id, self.obs_dim, self.act_dim = first.env_id, first.obs_dim, first.act_dim
        self.horizon, self.num_envs = first.horizon, first.num_envs
        self.success_threshold = first.success_threshold
        self.rowwise = all(e.rowwise for e in envs)

    @property
    def t(self) -> int:
        return self.envs[0].t

    def reset_torch(self, seed: Sequence[int] | None = None) -> torch.Tensor:
        seeds = [None] * len(self.envs) if seed is None else list(seed)
        return torch.stack([e.reset_torch(s) for e, s in zip(self.envs, seeds)])

    def step_torch(self, action: torch.Tensor) -> StepResult:
        if self.rowwise:
            return BatchedEnv.step_stacked(self.envs, action)
        steps = [e.step_torch(a) for e, a in zip(self.envs, action)]
        info = {k: torch.stack([s.info[k] for s in steps]) for k in steps[0].info}
        return StepResult(
            obs=torch.stack([s.obs for s in steps]),
            reward=torch.stack([s.reward for s in steps]),
            done=steps[0].done,
            info=info,
        )

    def close(self) -> None:
        for e in self.envs:
            e.close()


#: one env, or several seeds' envs stepped as one
Envs = BatchedEnv | EnvStack


def stack_envs(envs: Sequence[BatchedEnv]) -> Envs:
    return envs[0] if len(envs) == 1 else EnvStack(envs)


class RewardStack(nn.Module):
    """S reward nets, one per seed: ``next_obs`` (T, S, N, obs_dim) -> rewards (T, S, N)."""

    def __init__(self, nets: Sequence[RewardNet]) -> None:
        super().__init__()
        self.nets = nn.ModuleList(nets)

    def forward(self, next_obs: torch.Tensor) -> torch.Tensor:
        return torch.stack([net(next_obs[:, s]) for s, net in enumerate(self.nets)], dim=1)


def stack_rewards(nets: Sequence[RewardNet]) -> RewardNet | RewardStack:
    return nets[0] if len(nets) == 1 else RewardStack(nets)

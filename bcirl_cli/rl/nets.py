"""Policy, value and reward networks.

They are ordinary ``nn.Module``s, but the RL code never calls them with their own parameters
during an update: it passes explicit parameter dicts through ``torch.func.functional_call`` so
that the same forward pass serves the plain PPO update and BC-IRL's differentiable one.
"""

from __future__ import annotations

import math

import torch
from pydantic import BaseModel, ConfigDict
from torch import nn
from torch.func import functional_call

Params = dict[str, torch.Tensor]


def mlp(sizes: tuple[int, ...], *, out_gain: float = 1.0) -> nn.Sequential:
    """tanh MLP with orthogonal init (gain sqrt(2) hidden, ``out_gain`` last), zero biases."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        lin = nn.Linear(a, b)
        last = i == len(sizes) - 2
        nn.init.orthogonal_(lin.weight, out_gain if last else math.sqrt(2))
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if not last:
            layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Gaussian policy: unsquashed tanh-MLP mean, state-independent log-std."""

    def __init__(self, *, obs_dim: int, act_dim: int, hidden: tuple[int, ...], init_log_std: float = 0.0):
        super().__init__()
        self.mean = mlp((obs_dim, *hidden, act_dim), out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.mean(obs), self.log_std.expand(obs.shape[0], -1)


class Critic(nn.Module):
    def __init__(self, *, obs_dim: int, hidden: tuple[int, ...]):
        super().__init__()
        self.v = mlp((obs_dim, *hidden, 1), out_gain=1.0)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.v(obs).squeeze(-1)


class RewardSpec(BaseModel):
    """Everything needed to rebuild a reward network from its weights (stored with the artefact)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    obs_dim: int
    hidden: tuple[int, ...] = (128,)
    clamp: float | None = None  # f-IRL clamps its reward to [-clamp, clamp]


class RewardNet(nn.Module):
    """State-only reward r_psi(s'), evaluated on the state an action leads to."""

    def __init__(self, spec: RewardSpec):
        super().__init__()
        self.spec = spec
        self.net = mlp((spec.obs_dim, *spec.hidden, 1), out_gain=1.0)

    def forward(self, next_obs: torch.Tensor) -> torch.Tensor:
        r = self.net(next_obs).squeeze(-1)
        if self.spec.clamp is not None:
            r = r.clamp(-self.spec.clamp, self.spec.clamp)
        return r


def params_of(module: nn.Module) -> Params:
    """A detached copy of a module's parameters, the dict the functional code passes around."""
    return {k: v.detach().clone() for k, v in module.named_parameters()}


def call(module: nn.Module, params: Params, *args: torch.Tensor):
    return functional_call(module, params, args)

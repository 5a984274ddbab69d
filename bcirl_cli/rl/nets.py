"""Policy, value and reward networks.

They are ordinary ``nn.Module``s, but the RL code never calls them with their own parameters
during an update: it passes explicit parameter dicts through ``torch.func.functional_call`` so
that the same forward pass serves the plain PPO update and BC-IRL's differentiable one.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import math
from dataclasses import dataclass
from typing import Iterator

import torch
import torch.nn.functional as F
from pydantic import BaseModel, ConfigDict
from torch import nn
from torch.func import functional_call

from bcirl_cli.rl.reward_inputs import reward_input

# A network's parameters as ONE flat vector: an Adam step is then a handful of tensor ops
# instead of a handful per parameter tensor, which is what a 2-D task's update time is made of.
Params = torch.Tensor


@dataclass(frozen=True)
class Layout:
    """Where each named parameter of a module lives inside the flat vector."""

    names: tuple[str, ...]
    shapes: tuple[torch.Size, ...]
    sizes: tuple[int, ...]

    @staticmethod
    def of(module: nn.Module) -> "Layout":
        named = list(module.named_parameters())
        return Layout(
            names=tuple(n for n, _ in named),
            shapes=tuple(p.shape for _, p in named),
            sizes=tuple(p.numel() for _, p in named),
        )

    def flatten(self, tensors: dict[str, torch.Tensor]) -> torch.Tensor:
        return torch.cat([tensors[n].reshape(-1) for n in self.names])

    def unflatten(self, flat: torch.Tensor) -> dict[str, torch.Tensor]:
        """Views of ``flat`` (P,), or of a stack of seeds' vectors (S, P): then each is (S, *shape)."""
        if flat.dim() not in (1, 2) or flat.shape[-1] != sum(self.sizes):
            raise ValueError(f"flat parameters of shape {tuple(flat.shape)}, layout wants {sum(self.sizes)}")
        lead = flat.shape[:-1]
        return {n: t.view(*lead, *s) for n, t, s in zip(self.names, flat.split(self.sizes, dim=-1), self.shapes)}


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


#: whether a stack's members must keep the bytes of their own single runs (a stack of seeds); a
#: population of learners sharing one reward has no single runs to match (``shared_arithmetic``)
_MEMBER_BYTES: contextvars.ContextVar[bool] = contextvars.ContextVar("member_bytes", default=True)


@contextlib.contextmanager
def shared_arithmetic() -> Iterator[None]:
    """Inside: every stacked layer is one batched matmul, whatever its members' single-run bytes."""
    token = _MEMBER_BYTES.set(False)
    try:
        yield
    finally:
        _MEMBER_BYTES.reset(token)


def linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """``F.linear``, also for a stack of seeds: weight (S, out, in), x (S, B, in) -> (S, B, out).

    A stacked layer is one batched matmul where its slices (and gradients) are bitwise each seed's
    ``F.linear`` on this CPU, and runs per seed where ``F.linear`` takes other kernels (which
    shapes those are depends on the CPU and its BLAS), so a stacked run keeps every seed's bytes
    (tests/rl/test_stack.py checks both sides); under ``shared_arithmetic`` always batched.
    """
    if weight.dim() == 2:
        return F.linear(x, weight, bias)
    seeds, out_dim, in_dim = weight.shape
    if _MEMBER_BYTES.get() and not _batched_is_bitwise(seeds, x.shape[-2], in_dim, out_dim, x.dtype):
        return torch.stack([F.linear(x[s], weight[s], bias[s]) for s in range(seeds)])
    return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))


def _baddbmm(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    return torch.baddbmm(bias.unsqueeze(1), x, weight.transpose(1, 2))


@functools.lru_cache(maxsize=None)
def _batched_is_bitwise(seeds: int, rows: int, in_dim: int, out_dim: int, dtype: torch.dtype) -> bool:
    """Whether, for this shape, one batched matmul gives bitwise each seed's ``F.linear``, forward
    and backward: tried once per shape on random numbers from a private generator."""
    if out_dim == 1 or in_dim == 1:  # matrix-vector kernels: never the batched one's sums
        return False
    gen = torch.Generator().manual_seed(rows * 7919 + in_dim * 104729 + out_dim)
    x, w, b = (
        torch.randn(*shape, generator=gen, dtype=dtype)
        for shape in ((seeds, rows, in_dim), (seeds, out_dim, in_dim), (seeds, out_dim))
    )
    g = torch.randn(seeds, rows, out_dim, generator=gen, dtype=dtype)
    with torch.enable_grad():
        outs = []
        for fn in (_baddbmm, lambda *a: torch.stack([F.linear(a[0][s], a[1][s], a[2][s]) for s in range(seeds)])):
            xs, ws, bs = (t.clone().requires_grad_(True) for t in (x, w, b))
            y = fn(torch.tanh(xs), ws, bs)
            grads = torch.autograd.grad(y, (xs, ws, bs), g, create_graph=True)  # BC-IRL's meta-gradient
            squares = sum(((d * d).sum() for d in grads), torch.zeros((), dtype=dtype))
            second = torch.autograd.grad(squares, (xs, ws))  # differentiates twice
            outs.append((y.detach(), *(d.detach() for d in grads), *second))
    return all(torch.equal(a, c) for a, c in zip(*outs))


def mlp_apply(p: dict[str, torch.Tensor], prefix: str, x: torch.Tensor) -> torch.Tensor:
    """``mlp``'s forward pass with the given parameters (the same ops, without module dispatch)."""
    i = 0
    while f"{prefix}.{i}.weight" in p:
        if i:
            x = torch.tanh(x)
        x = linear(x, p[f"{prefix}.{i}.weight"], p[f"{prefix}.{i}.bias"])
        i += 2
    return x


class Actor(nn.Module):
    """Gaussian policy: unsquashed tanh-MLP mean, state-independent log-std."""

    def __init__(
        self,
        *,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...],
        init_log_std: float = 0.0,
        squash_mean: bool = False,
    ):
        super().__init__()
        self.mean = mlp((obs_dim, *hidden, act_dim), out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(init_log_std)))
        self.squash_mean = squash_mean

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.pure(dict(self.named_parameters()), obs)

    def pure(self, p: dict[str, torch.Tensor], obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean = mlp_apply(p, "mean", obs)
        if self.squash_mean:  # the mean stays inside the action box; samples around it may not
            mean = torch.tanh(mean)
        return mean, p["log_std"].unsqueeze(-2).expand(*obs.shape[:-1], -1)


class Critic(nn.Module):
    def __init__(self, *, obs_dim: int, hidden: tuple[int, ...], out_gain: float = 1.0):
        super().__init__()
        self.v = mlp((obs_dim, *hidden, 1), out_gain=out_gain)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.v(obs).squeeze(-1)

    @staticmethod
    def pure(p: dict[str, torch.Tensor], obs: torch.Tensor) -> torch.Tensor:
        return mlp_apply(p, "v", obs).squeeze(-1)


class RewardSpec(BaseModel):
    """Everything needed to rebuild a reward network from its weights (stored with the artefact)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    obs_dim: int
    hidden: tuple[int, ...] = (128,)
    clamp: float | None = None  # f-IRL clamps its reward to [-clamp, clamp]
    #: the fixed map from observation to the net's input (rl/reward_inputs.py; "obs" = identity)
    inputs: str = "obs"


class RewardNet(nn.Module):
    """State-only reward r_psi(s'), evaluated on the state an action leads to."""

    def __init__(self, spec: RewardSpec, *, out_gain: float = 1.0, in_gain: float = 1.0):
        super().__init__()
        self.spec = spec
        self.inputs = reward_input(spec.inputs)
        if self.inputs is not None and self.inputs.in_dim != spec.obs_dim:
            raise ValueError(
                f"reward input {spec.inputs!r} takes {self.inputs.in_dim}-D observations, "
                f"the reward spec says {spec.obs_dim}"
            )
        # PyTorch's default (uniform fan-in) init, not the policy's orthogonal one: on a 2-D input
        # an orthogonal layer scaled by sqrt(2) has rows of norm ~0.18, so every tanh unit is
        # nearly linear over the arena and the reward starts as a tilted plane. BC-IRL then only
        # re-tilts the plane and the policy swings between walls; with fan-in init the units
        # bend inside the arena and the reward can grow a peak at the goal.
        sizes = (spec.obs_dim if self.inputs is None else self.inputs.out_dim, *spec.hidden, 1)
        linears = [nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:])]  # made (and drawn) in this order
        layers: list[nn.Module] = []
        for linear in linears:
            layers += [linear, nn.Tanh()]
        self.net = nn.Sequential(*layers[:-1])
        # ``in_gain`` scales the first layer: with fan-in init on a 2-D input each unit bends over
        # ~1.4 / |w| >= 2 units of state, so the reward can only grow a peak as broad as the arena
        # (and a reward lr of 1e-4 moves w by < 0.5 in a whole run). ``out_gain`` scales the last.
        with torch.no_grad():
            linears[0].weight.mul_(in_gain)
            linears[0].bias.mul_(in_gain)
            linears[-1].weight.mul_(out_gain)
            linears[-1].bias.mul_(out_gain)

    def forward(self, next_obs: torch.Tensor) -> torch.Tensor:
        x = next_obs if self.inputs is None else self.inputs(next_obs)
        r = self.net(x).squeeze(-1)
        if self.spec.clamp is not None:
            r = r.clamp(-self.spec.clamp, self.spec.clamp)
        return r


class Functional:
    """A module used as a pure function of a flat parameter vector: ``f(params, *inputs)``."""

    def __init__(self, module: nn.Module) -> None:
        self.module = module
        self.layout = Layout.of(module)

    def init_params(self) -> Params:
        """A detached copy of the module's own (initial) parameters, as a flat leaf tensor."""
        flat = self.layout.flatten(dict(self.module.named_parameters())).detach().clone()
        return flat.requires_grad_(True)

    def __call__(self, params: Params, *args: torch.Tensor):
        # A module's ``pure`` forward, where it has one, is functional_call without the
        # per-call module bookkeeping (it matters: these nets are called ~50 times an update).
        pure = getattr(self.module, "pure", None)
        if pure is not None:
            return pure(self.layout.unflatten(params), *args)
        return functional_call(self.module, self.layout.unflatten(params), args)

    def state_dict(self, params: Params) -> dict[str, torch.Tensor]:
        return {k: v.detach().clone() for k, v in self.layout.unflatten(params).items()}

"""Functional Adam over a flat parameter vector.

One function serves both uses: with ``differentiable=True`` the new parameters and moments keep
their autograd graph (BC-IRL differentiates through them), otherwise they are detached leaves.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

# Added under the square root so that d sqrt(v)/dv stays finite where a gradient entry is exactly
# zero; 1e-20 is far below eps**2 = 1e-10, so values match ordinary Adam to float precision.
_SQRT_FLOOR = 1e-20


@dataclass(frozen=True)
class AdamState:
    #: steps taken; a stack whose members restart at different times (a population of learners)
    #: counts per member, as a float64 tensor (S,)
    step: int | torch.Tensor
    m: torch.Tensor
    v: torch.Tensor

    @staticmethod
    def zeros_like(params: torch.Tensor) -> "AdamState":
        return AdamState(0, torch.zeros_like(params).detach(), torch.zeros_like(params).detach())

    def detach(self) -> "AdamState":
        return AdamState(self.step, self.m.detach(), self.v.detach())


def adam_step(
    params: torch.Tensor,
    grad: torch.Tensor,
    state: AdamState,
    *,
    lr: float | torch.Tensor,
    betas: tuple[float, float] = (0.9, 0.999),
    eps: float = 1e-5,
    differentiable: bool = False,
) -> tuple[torch.Tensor, AdamState]:
    b1, b2 = betas
    step = state.step + 1
    m = b1 * state.m + (1 - b1) * grad
    v = b2 * state.v + (1 - b2) * grad * grad
    if isinstance(step, torch.Tensor):  # per member (S,): the scalars below, one row each (and lr too, if given so)
        scale = (lr / (1 - b1**step)).unsqueeze(-1).to(params.dtype)
        c2 = (1 - b2**step).unsqueeze(-1).to(params.dtype)
        new = params - scale * m / ((v / c2 + _SQRT_FLOOR).sqrt() + eps)
    else:
        if isinstance(lr, torch.Tensor):
            raise ValueError("a learning rate per member needs a step count per member")
        denom = (v / (1 - b2**step) + _SQRT_FLOOR).sqrt() + eps
        new = params - (lr / (1 - b1**step)) * m / denom
    if not differentiable:
        return new.detach().requires_grad_(True), AdamState(step, m.detach(), v.detach())
    return new, AdamState(step, m, v)


def clip_grad_norm(grad: torch.Tensor, max_norm: float | None) -> torch.Tensor:
    """Scale the gradient so its L2 norm is at most ``max_norm`` (differentiable)."""
    if max_norm is None:
        return grad
    # per seed for a stack of gradients (S, P)
    return grad * torch.clamp(max_norm / (grad.norm(dim=-1, keepdim=True) + 1e-6), max=1.0)

"""The functional Adam (``rl/optim.py``): torch's Adam step for step, a graph through it when
asked, per-member step counts, and the norm clip."""

from __future__ import annotations

import torch

from bcirl_cli.rl.optim import AdamState, adam_step, clip_grad_norm


def _grads(n: int, size: int) -> list[torch.Tensor]:
    gen = torch.Generator().manual_seed(0)
    return [torch.randn(size, generator=gen) for _ in range(n)]


def test_the_steps_are_torchs_adam() -> None:
    start = torch.linspace(-1, 1, 7, dtype=torch.float64)
    ref = start.clone().requires_grad_(True)
    opt = torch.optim.Adam([ref], lr=1e-2, eps=1e-5)
    params, state = start.clone().requires_grad_(True), AdamState.zeros_like(start)
    for g in _grads(20, 7):
        ref.grad = g.double()
        opt.step()
        params, state = adam_step(params, g.double(), state, lr=1e-2, eps=1e-5)
    assert state.step == 20 and params.requires_grad and params.grad_fn is None
    assert torch.allclose(params, ref.detach(), atol=1e-12, rtol=0)


def test_a_differentiable_step_keeps_the_graph_to_the_gradient() -> None:
    w = torch.tensor([0.5, -2.0], requires_grad=True)
    params = torch.zeros(2, requires_grad=True)
    state = AdamState.zeros_like(params)
    for _ in range(3):
        params, state = adam_step(params, w * (params + 1), state, lr=0.1, differentiable=True)
    (dw,) = torch.autograd.grad(params.sum(), w)
    eps = 1e-4  # central differences of the same three steps
    numeric = []
    for i in range(2):
        vals = []
        for sign in (1, -1):
            ww = w.detach().clone()
            ww[i] += sign * eps
            p, s = torch.zeros(2), AdamState.zeros_like(torch.zeros(2))
            for _ in range(3):
                p, s = adam_step(p, ww * (p + 1), s, lr=0.1)
            vals.append(float(p.sum().detach()))
        numeric.append((vals[0] - vals[1]) / (2 * eps))
    assert torch.allclose(dw, torch.tensor(numeric), atol=1e-3)


def test_per_member_step_counts_match_each_members_own_adam() -> None:
    """A population's members restart apart: each row follows its own count's bias correction."""
    rows = torch.zeros(2, 5, dtype=torch.float64)
    state = AdamState(torch.tensor([0.0, 3.0], dtype=torch.float64), torch.zeros_like(rows), torch.zeros_like(rows))
    one, one_state = (
        rows[1].clone(),
        AdamState(3, torch.zeros(5, dtype=torch.float64), torch.zeros(5, dtype=torch.float64)),
    )
    zero, zero_state = (
        rows[0].clone(),
        AdamState(0, torch.zeros(5, dtype=torch.float64), torch.zeros(5, dtype=torch.float64)),
    )
    for g in _grads(4, 10):
        g = g.double().view(2, 5)
        rows, state = adam_step(rows, g, state, lr=1e-2)
        zero, zero_state = adam_step(zero, g[0], zero_state, lr=1e-2)
        one, one_state = adam_step(one, g[1], one_state, lr=1e-2)
    assert state.step.tolist() == [4.0, 7.0]
    assert torch.allclose(rows[0], zero, atol=1e-15) and torch.allclose(rows[1], one, atol=1e-15)


def test_clip_grad_norm_scales_only_past_the_bound_and_per_seed() -> None:
    g = torch.tensor([[3.0, 4.0], [0.3, 0.4]])
    out = clip_grad_norm(g, 1.0)
    assert torch.allclose(out.norm(dim=-1), torch.tensor([1.0, 0.5]), atol=1e-5)
    assert torch.equal(clip_grad_norm(g, None), g)

"""Fixtures the method tests share: the shipped point-mass demos and a random policy's rollout."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.methods.base import Demos
from bcirl_cli.presets import preset
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.ppo import Rollout, rollout
from bcirl_cli.runs.learn import load_demos

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"


@pytest.fixture(scope="module")
def demos() -> Demos:
    return load_demos(DEMOS, "pointmass")[1]


@pytest.fixture(scope="module")
def samples() -> tuple[Agent, Rollout]:
    """A fresh (random) policy and one rollout of it: fixed policy samples for reward steps."""
    env = make_env("pointmass", num_envs=64, dist="train", seed=0)
    env.reset_torch(0)
    agent = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=preset("pointmass", "airl").ppo, seed=0)
    return agent, rollout(env, agent, generator=torch.Generator().manual_seed(0))


def _assert_matches_finite_differences(
    loss_fn: Callable[[], torch.Tensor],
    params: list[torch.Tensor],
    grads: Sequence[torch.Tensor],
    *,
    directions: int = 3,
    h: float = 1e-6,
    rtol: float = 1e-4,
    what: str = "",
) -> None:
    """Central differences of ``loss_fn`` along random directions in ``params`` against ``grads``
    (float64 parameters: h = 1e-6 then leaves ~1e-10 of rounding error)."""
    gen = torch.Generator().manual_seed(0)
    for _ in range(directions):
        direction = [torch.randn(p.shape, generator=gen, dtype=p.dtype) for p in params]

        def shifted(scale: float, direction: list[torch.Tensor] = direction) -> float:
            with torch.no_grad():
                for p, d in zip(params, direction):
                    p.add_(scale * h * d)
            value = float(loss_fn().detach())
            with torch.no_grad():
                for p, d in zip(params, direction):
                    p.sub_(scale * h * d)
            return value

        fd = (shifted(1.0) - shifted(-1.0)) / (2 * h)
        analytic = float(sum((g * d).sum() for g, d in zip(grads, direction)))
        assert abs(fd - analytic) / max(abs(fd), 1e-12) < rtol, (
            f"{what}finite differences {fd:.6e} vs autograd {analytic:.6e}"
        )


@pytest.fixture
def check_gradient() -> Callable[..., None]:
    """``check_gradient(loss_fn, params, grads)``: see ``_assert_matches_finite_differences``."""
    return _assert_matches_finite_differences


@pytest.fixture
def float64():
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(old)

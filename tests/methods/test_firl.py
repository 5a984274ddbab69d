"""f-IRL: the state classifier separates expert from agent states, and the covariance step
raises the (clamped) reward where the expert goes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from bcirl_cli.config import FIRLConfig
from bcirl_cli.methods.firl import FIRLObjective, js_h
from bcirl_cli.presets import preset

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"


def _cfg(**update: object) -> FIRLConfig:
    cfg = preset("pointmass", "firl")
    assert isinstance(cfg, FIRLConfig)
    return cfg.model_copy(update=update)


def _balanced_accuracy(obj: FIRLObjective, expert: torch.Tensor, agent: torch.Tensor) -> float:
    with torch.no_grad():
        return 0.5 * float((obj.logit(expert) > 0).float().mean() + (obj.logit(agent) < 0).float().mean())


def test_js_h_is_the_jensen_shannon_h_f():
    """h_f(u) = f(u) - u f'(u) = -log((1 + u) / 2) for f(u) = u log u - (1 + u) log((1 + u) / 2)."""
    z = torch.linspace(-30, 30, 61, dtype=torch.float64)
    u = z[25:36].exp()  # where the closed form is exact in float64
    assert torch.allclose(js_h(z[25:36]), -torch.log((1 + u) / 2))
    assert torch.isfinite(js_h(z)).all() and js_h(z)[0] == pytest.approx(math.log(2))


def test_classifier_tells_expert_from_agent_states(demos, samples):
    _, ro = samples
    torch.manual_seed(1)
    obj = FIRLObjective(obs_dim=2, cfg=_cfg(disc_lr=3e-3))
    policy_states = ro.next_obs.reshape(-1, 2)
    chance = _balanced_accuracy(obj, demos.next_obs, policy_states)
    gen = torch.Generator().manual_seed(0)
    for _ in range(300):
        obj.update_disc(ro, demos, generator=gen)
    acc = _balanced_accuracy(obj, demos.next_obs, policy_states)
    assert acc > 0.78 and acc > chance + 0.2, (chance, acc)


def test_reward_rises_on_expert_states(demos, samples):
    """The covariance step moves r on the policy's own states toward the classifier's log density
    ratio z = log(rho_E / rho_theta), so r ends up high where the expert goes."""
    agent, ro = samples
    torch.manual_seed(1)
    # a slow classifier, so that z is nearly fixed while the reward follows it
    obj = FIRLObjective(obs_dim=2, cfg=_cfg(disc_updates=1, disc_lr=3e-4))
    gen = torch.Generator().manual_seed(0)
    losses = [obj.update(ro, agent, demos, generator=gen)["loss"] for _ in range(300)]
    policy_states = ro.next_obs.reshape(-1, 2)
    with torch.no_grad():
        demo_r, policy_r = obj.reward(demos.next_obs), obj.reward(policy_states)
        corr = torch.corrcoef(torch.stack([policy_r, obj.logit(policy_states)]))[0, 1]
    assert demo_r.mean() > policy_r.mean() + 0.5, (demo_r.mean(), policy_r.mean())
    assert corr > 0.95, corr  # ~0.6 at init
    # Cov(H, R) turns strongly negative: high reward where h_f is low, i.e. where D says "expert"
    assert sum(losses[-10:]) / 10 < -1.0 < losses[0]


def test_reward_respects_the_clamp():
    torch.manual_seed(1)
    obj = FIRLObjective(obs_dim=2, cfg=_cfg(reward_clamp=10.0))
    assert obj.reward.spec.clamp == 10.0  # stored with the artefact, so a reloaded reward clamps too
    with torch.no_grad():
        obj.reward.net[-1].weight.mul_(1_000.0)  # an output far past the clamp everywhere
        r = obj.reward(torch.tensor([[1e6, -1e6], [-1e6, 1e6], [0.3, 0.2]]))
    assert r.abs().max() == 10.0 and (r.abs() == 10.0).all()

"""AIRL and GAIL: their discriminators learn to tell expert from policy transitions."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.config import preset
from bcirl_cli.methods.airl import AIRLObjective
from bcirl_cli.methods.gail import GAILObjective

@pytest.mark.parametrize("name", ["airl", "gail"])
def test_discriminator_separates_expert_from_random_policy(demos, samples, name):
    agent, ro = samples
    torch.manual_seed(1)
    cfg = preset("pointmass", name).model_copy(update={"reward_lr": 3e-3})  # 3x the preset: fewer steps
    obj = AIRLObjective(obs_dim=2, horizon=5, cfg=cfg) if name == "airl" else GAILObjective(obs_dim=2, cfg=cfg)
    gen = torch.Generator().manual_seed(0)
    first = obj.update(ro, agent, demos, generator=gen)
    log = [obj.update(ro, agent, demos, generator=gen) for _ in range(800)][-100:]
    loss = sum(s["loss"] for s in log) / len(log)
    acc = sum(s["disc_acc"] for s in log) / len(log)
    assert loss < min(0.5, 0.5 * first["loss"]), (first, loss)  # chance level is 2 log 2 = 1.39
    assert acc > 0.85
    with torch.no_grad():
        expert_r = obj.reward(demos.next_obs).mean()
        policy_r = obj.reward(ro.next_obs.reshape(-1, 2)).mean()
        pr = obj.policy_reward(ro, agent)
    assert expert_r > policy_r + 0.5  # the registered reward ranks demo states above the policy's
    assert pr.shape == ro.obs.shape[:2] and torch.isfinite(pr).all()


def test_airl_shaping_term_vanishes_after_the_last_step(samples):
    agent, ro = samples
    torch.manual_seed(1)
    obj = AIRLObjective(obs_dim=2, horizon=5, cfg=preset("pointmass", "airl"))
    s, s2 = ro.obs[-1], ro.next_obs[-1]
    with torch.no_grad():
        f_done = obj.f(s, s2, torch.ones(s.shape[0]))
        assert torch.allclose(f_done, obj.reward(s2) - obj.shaping(s))

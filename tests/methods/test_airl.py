"""AIRL and GAIL: their discriminators learn to tell expert from policy transitions."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.methods.airl import AIRLObjective
from bcirl_cli.methods.gail import GAILObjective
from bcirl_cli.presets import preset
from bcirl_cli.rl.agent import Agent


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


def test_airl_entropy_bonus_does_not_pay_for_a_wider_std(samples):
    """The policy's reward is f - log pi. With the raw Gaussian density, E[-log pi] grows like the
    log-std, so PPO is paid for widening a policy the env clips anyway (log-std 3.1-5.3 at the
    end of the paper's budgets); with the executed action's likelihood it does not grow."""
    agent, ro = samples
    obs = ro.obs.reshape(-1, 2)
    bonus: dict[str, list[float]] = {"executed": [], "raw": []}
    for log_std in (0.0, 3.0, 6.0):
        wide = Agent.create(obs_dim=2, act_dim=2, cfg=preset("pointmass", "airl").ppo, seed=0)
        with torch.no_grad():
            wide.actor.layout.unflatten(wide.actor_params)["log_std"].fill_(log_std)
            mean, ls = wide.actor(wide.actor_params, obs)
            gen = torch.Generator().manual_seed(0)
            actions = mean + ls.exp() * torch.randn((50, *mean.shape), generator=gen)
        for kind in bonus:
            obj = AIRLObjective(
                obs_dim=2, horizon=5, cfg=preset("pointmass", "airl").model_copy(update={"logprob": kind})
            )
            bonus[kind].append(float(-obj.log_pi(wide, obs.expand(50, -1, -1), actions).mean()))
    raw, executed = bonus["raw"], bonus["executed"]
    assert raw[2] - raw[0] > 11.0, raw  # 2 dims x 6 nats
    assert max(executed[1:]) < executed[0], executed  # wider only piles the mass onto the bounds


def test_airl_without_log_pi_uses_f_alone(samples):
    """logprob='none' (the Fetch preset): the discriminator logit and the policy's reward are the
    shaped f itself, whatever the policy's action likelihoods."""
    agent, ro = samples
    torch.manual_seed(3)
    obj = AIRLObjective(obs_dim=2, horizon=5, cfg=preset("pointmass", "airl").model_copy(update={"logprob": "none"}))
    with torch.no_grad():
        f = obj.f(ro.obs, ro.next_obs, ro.dones)
        assert torch.equal(obj.policy_reward(ro, agent), f)
        assert torch.equal(obj.log_pi(agent, ro.obs, ro.actions, stored=ro.logprobs), torch.zeros(f.shape))
    assert preset("fetch", "airl").logprob == "none"

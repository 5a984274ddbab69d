"""GAIL (``methods/gail.py``): a state-only discriminator whose logit is the registered
pseudo-reward, stepped towards the demos and away from the policy's states."""

from __future__ import annotations

import torch

from bcirl_cli.config import GAILConfig
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.gail import GAILObjective


def test_the_discriminator_learns_to_tell_demo_states_from_the_policys(samples) -> None:
    agent, ro = samples
    demo_states = torch.tensor([[0.05, 0.0], [0.0, -0.05], [-0.05, 0.05]]).repeat(20, 1)
    demos = Demos(obs=demo_states, actions=torch.zeros_like(demo_states), next_obs=demo_states)
    torch.manual_seed(0)
    obj = GAILObjective(obs_dim=2, cfg=GAILConfig(reward_lr=1e-2, reward_batch=64))
    gen = torch.Generator().manual_seed(0)
    first = obj.update(ro, agent, demos, generator=gen)
    for _ in range(200):
        last = obj.update(ro, agent, demos, generator=gen)
    assert last["loss"] < first["loss"] - 0.5 and last["disc_acc"] > 0.95
    with torch.no_grad():  # the pseudo-reward (the logit) is high at the demos, low where the policy went
        assert obj.reward(demo_states).min() > obj.policy_reward(ro, agent).mean() + 1.0
        assert torch.equal(obj.policy_reward(ro, agent), obj.reward(ro.next_obs))

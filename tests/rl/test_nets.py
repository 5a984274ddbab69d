"""The networks (``rl/nets.py``): flat parameters, the pure forward passes, stacked layers, and
the reward's initial shape."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.rl import nets
from bcirl_cli.rl.nets import Actor, Critic, Functional, Layout, RewardNet, RewardSpec, linear, mlp, shared_arithmetic


def test_layout_flattens_and_unflattens_a_module_exactly() -> None:
    m = mlp((3, 8, 2))
    layout = Layout.of(m)
    flat = layout.flatten(dict(m.named_parameters()))
    assert flat.shape == (3 * 8 + 8 + 8 * 2 + 2,)
    back = layout.unflatten(flat)
    assert all(torch.equal(back[n], p) for n, p in m.named_parameters())
    stacked = layout.unflatten(torch.stack([flat, flat * 2]))  # a stack of seeds: a leading axis
    assert stacked["0.weight"].shape == (2, 8, 3) and torch.equal(stacked["2.bias"][1], 2 * back["2.bias"])
    with pytest.raises(ValueError, match="layout wants"):
        layout.unflatten(flat[:-1])


def test_the_pure_forward_passes_are_the_modules_own() -> None:
    torch.manual_seed(0)
    obs = torch.randn(5, 4)
    actor = Actor(obs_dim=4, act_dim=2, hidden=(16, 16), init_log_std=-1.0, squash_mean=True)
    f = Functional(actor)
    mean, log_std = f(f.init_params(), obs)
    ref_mean, ref_log_std = actor(obs)
    assert torch.equal(mean, ref_mean) and torch.equal(log_std, ref_log_std)
    assert mean.abs().max() < 1 and torch.equal(log_std, torch.full((5, 2), -1.0))
    critic = Critic(obs_dim=4, hidden=(16,), out_gain=0.01)
    c = Functional(critic)
    assert torch.equal(c(c.init_params(), obs), critic(obs)) and critic(obs).shape == (5,)


def test_a_stacked_layer_is_each_seeds_layer() -> None:
    gen = torch.Generator().manual_seed(1)
    x, w, b = (
        torch.randn(3, 10, 6, generator=gen),
        torch.randn(3, 4, 6, generator=gen),
        torch.randn(3, 4, generator=gen),
    )
    want = torch.stack([torch.nn.functional.linear(x[s], w[s], b[s]) for s in range(3)])
    assert torch.allclose(linear(x, w, b), want, atol=1e-6)
    with shared_arithmetic():  # a population: one batched product whatever the bytes
        assert not nets._MEMBER_BYTES.get()
        assert torch.equal(linear(x, w, b), torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2)))
    assert nets._MEMBER_BYTES.get()


def test_the_reward_starts_as_scaled_and_reads_its_input_map() -> None:
    torch.manual_seed(0)
    plain = RewardNet(RewardSpec(obs_dim=2, hidden=(8,)))
    torch.manual_seed(0)
    shaped = RewardNet(RewardSpec(obs_dim=2, hidden=(8,)), out_gain=0.01, in_gain=4.0)
    assert torch.allclose(shaped.net[0].weight, 4 * plain.net[0].weight)
    assert torch.allclose(shaped.net[-1].weight, 0.01 * plain.net[-1].weight)
    states = torch.randn(7, 3, 2)  # any leading shape: (T, N, obs_dim) -> (T, N)
    assert plain(states).shape == (7, 3)
    clamped = RewardNet(RewardSpec(obs_dim=2, hidden=(8,), clamp=0.001))
    assert clamped(states * 100).abs().max() <= 0.001
    with pytest.raises(ValueError, match="takes 9-D"):
        RewardNet(RewardSpec(obs_dim=2, inputs="trifinger-centred"))

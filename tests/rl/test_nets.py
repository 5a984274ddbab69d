"""The reward net's fixed input normalisation (RewardSpec.input_center / input_scale)."""

from __future__ import annotations

import pytest
import torch
from pydantic import ValidationError

from bcirl_cli.rl.nets import RewardNet, RewardSpec


def test_normalised_reward_is_the_plain_net_on_the_normalised_input():
    center, scale = (0.0, 0.9, -1.7), 0.2
    torch.manual_seed(0)
    normed = RewardNet(RewardSpec(obs_dim=3, hidden=(8,), input_center=center, input_scale=scale))
    torch.manual_seed(0)
    plain = RewardNet(RewardSpec(obs_dim=3, hidden=(8,)))
    x = torch.randn(5, 3)
    r = normed(x)
    assert r.shape == (5,)
    expected = plain((x - torch.tensor(center)) / scale)
    assert torch.allclose(r, expected)
    # the centre itself maps to the plain net's value at 0
    assert torch.allclose(normed(torch.tensor([center])), plain(torch.zeros(1, 3)))


def test_normalisation_keeps_leading_dims_and_stays_out_of_the_weights():
    net = RewardNet(RewardSpec(obs_dim=2, input_center=(1.0, -1.0), input_scale=0.5))
    assert net(torch.zeros(4, 3, 2)).shape == (4, 3)
    # rebuilt from the spec, not stored: the weights file of a normalised reward has the same keys
    assert set(net.state_dict()) == set(RewardNet(RewardSpec(obs_dim=2)).state_dict())


def test_spec_without_normalisation_serialises_as_before():
    assert RewardSpec(obs_dim=2).model_dump_json() == '{"obs_dim":2,"hidden":[128],"clamp":null}'
    spec = RewardSpec(obs_dim=2, input_center=(0.5, 0.0), input_scale=0.1)
    assert RewardSpec.model_validate_json(spec.model_dump_json()) == spec


@pytest.mark.parametrize("kw, message", [
    (dict(input_center=(0.0, 0.0)), "go together"),
    (dict(input_scale=0.1), "go together"),
    (dict(input_center=(0.0,), input_scale=0.1), "input_center has 1 values, obs_dim is 2"),
    (dict(input_center=(0.0, 0.0), input_scale=0.0), "input_scale must be > 0"),
])
def test_bad_normalisation_is_rejected(kw, message):
    with pytest.raises(ValidationError, match=message):
        RewardSpec(obs_dim=2, **kw)


def test_wrong_input_width_names_both_sizes():
    net = RewardNet(RewardSpec(obs_dim=9, input_center=(0.0,) * 9, input_scale=0.2))
    with pytest.raises(ValueError, match="reward input has 2 features, the reward wants 9"):
        net(torch.zeros(3, 2))

"""rl/seeds.py: every stream is a field, each the run's seed plus its fixed offset."""

from __future__ import annotations

import dataclasses

import torch

from bcirl_cli.rl.seeds import OFFSETS, Seeds


def test_every_offset_is_a_field_and_every_field_an_offset():
    s = Seeds(41)
    assert {f.name for f in dataclasses.fields(s)} - {"seed"} == set(OFFSETS)
    assert all(getattr(s, k) == 41 + v for k, v in OFFSETS.items())
    assert s.of("curve_eval") == 10_041


def test_the_generator_and_the_reward_init_follow_their_streams():
    a, b = Seeds(3).generator(), torch.Generator().manual_seed(3)
    assert torch.equal(torch.rand(4, generator=a), torch.rand(4, generator=b))
    Seeds(3).seed_reward_init()
    x = torch.rand(3)
    torch.manual_seed(4)
    assert torch.equal(x, torch.rand(3))

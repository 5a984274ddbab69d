"""Config overrides (``--set``): typed like the model, checked before anything runs."""

from __future__ import annotations

import pytest

from bcirl_cli.config import AIRLConfig, with_overrides
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.util import config_changes


def test_overrides_reach_nested_settings_and_keep_their_types():
    base = preset("pointmass", "airl")
    cfg = with_overrides(
        base, ["logprob=executed", "ppo.lr=3e-4", "ppo.lr_decay=false", "reward_hidden=[64, 64]", "total_steps=1e6"]
    )
    assert isinstance(cfg, AIRLConfig)
    assert cfg.logprob == "executed" and cfg.ppo.lr == 3e-4 and cfg.ppo.lr_decay is False
    assert cfg.reward_hidden == (64, 64) and cfg.total_steps == 1_000_000 and isinstance(cfg.total_steps, int)
    assert cfg.ppo.num_envs == base.ppo.num_envs and cfg.reward_lr == base.reward_lr  # the rest is the preset
    assert base.logprob == "raw"  # the preset itself (the paper's AIRL) is untouched
    assert with_overrides(base, []) == base


@pytest.mark.parametrize(
    "item, needle",
    [
        ("logprob", "expected KEY=VALUE"),
        ("=3", "expected KEY=VALUE"),
        ("ppo..lr=3", "expected KEY=VALUE"),
        ("rewardlr=1e-3", "no setting 'rewardlr'"),
        ("ppo.lrr=1e-3", "PPOConfig has no setting 'lrr'"),
        ("reward_lr.x=1", "reward_lr is a value"),
        ("logprob=raww", "got 'raww'"),
        ("reward_lr=-1", "greater than 0"),
        ("ppo.minibatches=3", "not divisible"),
    ],
)
def test_bad_overrides_are_one_line_errors_naming_the_setting(item, needle):
    with pytest.raises(BcirlError) as e:
        with_overrides(preset("pointmass", "airl"), [item])
    msg = str(e.value)
    assert needle in msg and e.value.field == "overrides" and "\n" not in msg


def test_config_changes_lists_the_dotted_settings_that_differ():
    base = preset("pointmass", "airl").model_dump(mode="json")
    cfg = with_overrides(preset("pointmass", "airl"), ["logprob=executed", "ppo.lr=3e-4"]).model_dump(mode="json")
    assert config_changes(base, cfg) == {"logprob": "executed", "ppo.lr": 3e-4}
    assert config_changes(base, base) == {}
    old = {k: v for k, v in cfg.items() if k != "shaping_hidden"}  # a run from before a setting existed
    assert config_changes(base, old)["shaping_hidden"] is None

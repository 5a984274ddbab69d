"""BC-IRL's reward lr schedule: ``reward_lr_decay_fraction`` < 1 brings the reward lr to 0 early and
freezes the reward for the rest of the run, while the policy keeps training on it."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.config import with_overrides
from bcirl_cli.envs import make_env
from bcirl_cli.methods.bcirl import learn_bcirl
from bcirl_cli.presets import preset
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.checks import set_determinism


def _run(demos, iterations: int, fraction: float):
    set_determinism()
    cfg = with_overrides(
        preset("pointmass", "bcirl"),
        [
            f"total_steps={1280 * iterations}",
            f"reward_lr_decay_fraction={fraction}",
            "ppo.lr_decay=false",
            "reward_lr=1e-2",
        ],
    )
    env = make_env("pointmass", num_envs=cfg.ppo.num_envs, dist="train", seed=0)
    eval_env = make_env("pointmass", num_envs=10, dist="train", seed=1)
    return learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(0))


def test_reward_is_frozen_after_the_decay_fraction(demos):
    early = _run(demos, 4, 0.5)  # reward lrs: 1e-2, 5e-3, then 0, 0
    short = _run(demos, 2, 1.0)  # reward lrs: 1e-2, 5e-3 (the same first two iterations)
    full = _run(demos, 4, 1.0)
    for a, b in zip(early.reward.state_dict().values(), short.reward.state_dict().values()):
        assert torch.equal(a, b)
    moved = [
        not torch.equal(a, b) for a, b in zip(early.reward.state_dict().values(), full.reward.state_dict().values())
    ]
    assert any(moved)  # without the early decay the last two steps change it
    # the policy kept training on the frozen reward: it differs from the 2-iteration run's
    assert not torch.equal(early.agent.actor_params[0], short.agent.actor_params[0])


def test_fraction_is_checked():
    for bad in ("0", "1.5"):
        with pytest.raises(Exception, match="reward_lr_decay_fraction"):
            with_overrides(preset("pointmass", "bcirl"), [f"reward_lr_decay_fraction={bad}"])

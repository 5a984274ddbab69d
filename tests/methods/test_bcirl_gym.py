"""BC-IRL on a gymnasium env end to end: on Pendulum-v1 its policy's return rises over its start."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

from bcirl_cli.config import with_overrides
from bcirl_cli.presets import preset
from bcirl_cli.envs import make_env
from bcirl_cli.methods.bcirl import learn_bcirl
from bcirl_cli.pipeline import load_demos
from bcirl_cli.rl.ppo import Agent, evaluate
from bcirl_cli.rl.seeds import Seeds
from gym_helpers import ENV, write_pendulum_demos

#: the worked example's settings (docs/byo-env.md)
SETTINGS = ["ppo.gamma=0.95", "ppo.lr=1e-3", "ppo.epochs=10", "ppo.init_log_std=-0.5", "reward_lr=1e-3",
            "eval_every=1000"]
STEPS = int(os.environ.get("BCIRL_GYM_TEST_STEPS", "200000"))


@pytest.mark.slow
def test_bcirl_policy_return_rises_on_pendulum(tmp_path: Path) -> None:
    """50 reward steps (200k env steps) from 4 scripted swing-up demos: the deterministic policy's
    mean return over 20 episodes ends above the freshly initialised policy's on the same starts."""
    torch.set_num_threads(1)
    _, demos = load_demos(write_pendulum_demos(tmp_path / "p.h5", num=4), ENV)
    cfg = with_overrides(preset(ENV, "bcirl"), [*SETTINGS, f"total_steps={STEPS}"])
    seeds = Seeds(0)
    env = make_env(ENV, num_envs=cfg.ppo.num_envs, seed=seeds.train_env)
    eval_env = make_env(ENV, num_envs=20, seed=seeds.curve_env)
    fresh = Agent.create(obs_dim=3, act_dim=1, cfg=cfg.ppo, seed=seeds.policy_init)  # what learn_bcirl starts from
    start = evaluate(eval_env, fresh, seed=seeds.final_eval).mean
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=seeds)
    end = res.metrics["train_distance"]  # the final evaluation, on the same starts as `start`
    assert end > start + 100, (start, end)

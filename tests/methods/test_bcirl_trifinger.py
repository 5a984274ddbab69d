"""A short TriFinger BC-IRL run at the preset leaves its policy closer to the goals than it began."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.methods.bcirl import bc_loss, learn_bcirl
from bcirl_cli.presets import preset
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.learn import load_demos

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "trifinger.h5"
STEPS = 40_000  # 1,000 outer iterations of 40 env steps; about a minute on one core


@pytest.mark.slow
def test_short_bcirl_run_improves_on_its_initial_policy():
    torch.set_num_threads(1)
    cfg = preset("trifinger", "bcirl").model_copy(update={"total_steps": STEPS})
    _, demos = load_demos(DEMOS, "trifinger")
    env = make_env("trifinger", num_envs=cfg.ppo.num_envs, seed=0)
    eval_env = make_env("trifinger", num_envs=100, seed=1)
    # learn_bcirl builds its agent as Agent.create(seed=0), so this is the policy it starts from
    start = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=cfg.ppo, seed=0)
    before = evaluate(eval_env, start, seed=20_000).mean  # the fingers barely move: 0.086 m
    with torch.no_grad():
        bc_before = float(bc_loss(start, start.actor_params, demos.obs, demos.actions))
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(0))
    # measured: 0.086 m -> 0.047 m, BC loss 2.85 -> 1.71 (the old preset: 0.13-0.20 m, BC 7-15)
    assert res.metrics["train_distance"] < 0.7 * before, (before, res.metrics)
    assert res.metrics["bc_loss"] < bc_before, (bc_before, res.metrics)

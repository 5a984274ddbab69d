"""BC-IRL learns a reward that generalises: it rises toward the goal from starts never demonstrated."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.methods.bcirl import learn_bcirl
from bcirl_cli.presets import preset
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.learn import load_demos

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])  # with a full-size random initial reward, 1 and 2 stuck at a wall
def test_reward_increases_toward_goal_along_rays_from_test_starts(seed):
    torch.set_num_threads(1)
    cfg = preset("pointmass", "bcirl").model_copy(update={"total_steps": 500_000})
    _, demos = load_demos(DEMOS, "pointmass")
    env = make_env("pointmass", num_envs=cfg.ppo.num_envs, seed=seed)
    eval_env = make_env("pointmass", num_envs=100, seed=seed + 1)
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(seed))
    assert res.metrics["train_distance"] < 0.25  # the inner policy got most of the way (1.0 at start)
    radii = torch.tensor([1.0, 0.5, 0.1])
    with torch.no_grad():
        for deg in (0, 90, 180, 270):  # test starts: no demonstration comes from these directions
            u = torch.tensor([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
            r = res.reward(radii[:, None] * u)
            assert r[0] < r[1] < r[2], f"reward along the {deg}-degree ray: {r.tolist()}"


OBSTACLE_DEMOS = DEMOS.with_name("pointmass-obstacle.h5")
STUCK_AT_OBSTACLE = 0.788  # distance of a policy that pushes straight into the obstacle and stays


@pytest.mark.slow
def test_obstacle_policy_goes_around_the_obstacle():
    """With the full-size reward init the inner policy was pushed into the obstacle by 1.9M steps
    and stayed there (0.788 at 15M); with the preset's init settings seed 0 gets past it within 1M.
    This checks the init, at the point-mass reward lr of 1e-4: the preset's 3e-4 is for the 15M
    schedule (with it, this 1M-step run stays at the obstacle, 0.79)."""
    torch.set_num_threads(1)
    cfg = preset("pointmass-obstacle", "bcirl").model_copy(update={"total_steps": 1_024_000, "reward_lr": 1e-4})
    _, demos = load_demos(OBSTACLE_DEMOS, "pointmass-obstacle")
    env = make_env("pointmass-obstacle", num_envs=cfg.ppo.num_envs, seed=0)
    eval_env = make_env("pointmass-obstacle", num_envs=100, seed=1)
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(0))
    assert res.metrics["train_distance"] < 0.3, (res.metrics, STUCK_AT_OBSTACLE)
    assert res.metrics["bc_loss"] < 1.0, res.metrics  # 13.6 when stuck at the obstacle


FETCH_DEMOS = DEMOS.with_name("fetch.h5")


@pytest.mark.slow
def test_fetch_bcirl_improves_on_the_policy_it_started_from():
    """A short Fetch BC-IRL run (the preset, 205k env steps = 50 reward steps) ends with a policy
    that reaches more training goals than the freshly initialised one it started from (which
    barely moves: its mean action is ~0, so it succeeds only where HOME is already near the goal)."""
    from bcirl_cli.rl.agent import Agent
    from bcirl_cli.rl.evaluation import evaluate

    torch.set_num_threads(1)
    cfg = preset("fetch", "bcirl").model_copy(update={"total_steps": 205_000})
    _, demos = load_demos(FETCH_DEMOS, "fetch")
    env = make_env("fetch", num_envs=cfg.ppo.num_envs, seed=0)
    eval_env = make_env("fetch", num_envs=200, seed=1)
    start = evaluate(eval_env, Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=cfg.ppo, seed=0), seed=2)
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(0))
    end = evaluate(eval_env, res.agent, seed=2)
    assert end.success_rate >= start.success_rate + 0.15, (start, end)
    assert end.mean < start.mean, (start, end)

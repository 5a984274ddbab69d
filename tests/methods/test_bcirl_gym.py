"""BC-IRL on a gymnasium env end to end: on Pendulum-v1 its policy's return rises over its start.

The run is the worked example's (docs/byo-env.md): an expert trained by PPO on Pendulum's own
reward records 10 demos, then BC-IRL learns for 400k env steps (100 reward steps). Same seed,
same bytes, so this is exactly the run behind r2 there (-1063.4 from -1306.6).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs import collect, learn

ENV = "gym:Pendulum-v1"
POLICY = ["ppo.gamma=0.95", "ppo.lr=1e-3", "ppo.epochs=10", "ppo.init_log_std=-0.5"]


@pytest.mark.slow
def test_bcirl_policy_return_rises_on_pendulum(tmp_path: Path) -> None:
    """The deterministic policy's mean return over 20 episodes ends above the freshly initialised
    policy's on the same starts (263 s on a shared core)."""
    torch.set_num_threads(1)
    demos = collect.prepare_collect(
        ENV,
        num=10,
        seed=0,
        out=tmp_path / "pendulum.h5",
        cache_dir=tmp_path / "x",
        overrides=[*POLICY, "total_steps=400000"],
    )
    collect.collect_demos(demos)
    plan = learn.prepare_learn(
        env_id=ENV, method="bcirl", demos_path=demos.out, steps=400_000, seed=0, overrides=[*POLICY, "reward_lr=1e-3"]
    )
    seeds = Seeds(0)
    eval_env = make_env(ENV, num_envs=plan.cfg.eval_episodes, seed=seeds.curve_env)
    fresh = Agent.create(obs_dim=3, act_dim=1, cfg=plan.cfg.ppo, seed=seeds.policy_init)  # what BC-IRL starts from
    start = evaluate(eval_env, fresh, seed=seeds.final_eval).mean
    with Registry(tmp_path / "reg") as registry:
        end = learn.learn_reward(plan, registry=registry).metrics["train_distance"]  # same starts as `start`
    assert end > start + 100, (start, end)

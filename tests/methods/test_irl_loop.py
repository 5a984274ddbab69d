"""The shared MaxEnt-family loop: every method in it is deterministic for a seed and honours its budget."""

from __future__ import annotations

import math

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.methods import METHODS
from bcirl_cli.presets import preset
from bcirl_cli.rl.seeds import Seeds


@pytest.mark.parametrize("name", ["airl", "gail", "gcl", "firl"])
def test_same_seed_same_result_other_seed_other_result(demos, name):
    cfg = preset("pointmass", name).model_copy(update={"total_steps": 1280 * 8, "eval_episodes": 8, "eval_every": 4})
    learn = METHODS[name].learn

    def run(seed: int):
        env = make_env("pointmass", num_envs=cfg.ppo.num_envs, dist="train", seed=0)
        eval_env = make_env("pointmass", num_envs=cfg.eval_episodes, dist="train", seed=1)
        return learn(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(seed))

    a, b, c = run(0), run(0), run(1)
    wa, wb, wc = (torch.cat([p.detach().reshape(-1) for p in r.reward.parameters()]) for r in (a, b, c))
    assert torch.equal(wa, wb) and torch.equal(a.agent.actor_params, b.agent.actor_params)
    assert not torch.allclose(wa, wc)
    assert a.metrics == b.metrics and a.curve == b.curve and len(a.curve) == 2
    assert a.env_steps == 1280 * 8 and math.isfinite(a.metrics["loss"])

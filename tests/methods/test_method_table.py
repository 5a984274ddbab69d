"""Every method through the pipeline at a tiny budget: what it registers round-trips exactly."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from run_helpers import run_learn

from bcirl_cli.methods import METHODS
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.policy_store import load_policy

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"
TINY = {  # one or two iterations of each method's own budget
    "bcirl": {"total_steps": 1280 * 2, "eval_episodes": 10},
    "airl": {"total_steps": 1280 * 2, "eval_episodes": 10},
    "gail": {"total_steps": 1280 * 2, "eval_episodes": 10},
    "gcl": {"total_steps": 1280 * 2, "eval_episodes": 10},
    "firl": {"total_steps": 1280 * 2, "eval_episodes": 10},
    "maxent": {"iterations": 2, "grid": 16},
    "bc": {"iterations": 3, "eval_episodes": 10},
    "bcirl-mpc": {"iterations": 2, "eval_episodes": 10},
}


def test_every_method_has_a_tiny_budget_here():
    assert set(TINY) == set(METHODS)


@pytest.mark.parametrize("method", list(TINY))
def test_artefact_round_trips_through_the_registry(tmp_path, method):
    spec = METHODS[method]
    cfg = preset("pointmass", method).model_copy(update=TINY[method])
    with Registry(tmp_path / "reg") as reg:
        out = run_learn(reg, env_id="pointmass", method=method, demos_path=DEMOS, seed=0, cfg=cfg)
        meta = reg.get(out.meta.id)
        assert meta.kind == spec.produces and meta.id == ("r1" if spec.produces == "reward" else "p1")
        assert meta.method == method and meta.config_hash == out.meta.config_hash and meta.demos_sha256
        assert meta.metrics == out.metrics and not reg.verify()
        # the run's wall time is lineage, recorded beside (not in) the config that identifies the run
        assert isinstance(meta.info["wall_seconds"], float) and meta.info["wall_seconds"] >= 0
        assert "wall_seconds" not in meta.config
        assert meta.info["env_steps"] == out.result.env_steps
        res = out.result
        x = torch.randn(64, 2)
        if spec.produces == "reward":
            with torch.no_grad():
                assert torch.equal(reg.load_reward(meta.id)(x), res.reward(x))
                exported = torch.export.load(str(reg.path(meta.id, "reward.pt2"))).module()
                assert torch.allclose(exported(x), res.reward(x), atol=1e-6)
        if res.agent is None:
            assert "policy.pt" not in meta.files
        else:
            agent = load_policy(reg, meta.id)
            assert torch.equal(agent.actor_params, res.agent.actor_params)
            assert torch.equal(agent.act(x), res.agent.act(x))

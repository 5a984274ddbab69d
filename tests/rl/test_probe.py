"""The reward probe (``rl/probe.py``): exactly a train-distribution transfer of the reward as it
is, on the learning run's curve, and it only observes (the run learns the same bytes)."""

from __future__ import annotations

from pathlib import Path

import pytest
from run_helpers import run_learn, run_transfer

from bcirl_cli.registry.core import Registry

ROOT = Path(__file__).resolve().parents[2]
#: (env, method, steps, settings): three outer iterations, a probe after the second and the third
RUNS = {
    "pointmass-bcirl": ("pointmass", "bcirl", 240, ["ppo.num_envs=16", "eval_episodes=4"]),
    "trifinger-bcirl-population": (
        "trifinger",
        "bcirl",
        120,
        ["eval_episodes=4", "population=3", "population_lifetime=2"],
    ),
    "fetch-airl": ("fetch", "airl", 240, ["ppo.num_envs=4", "eval_episodes=4"]),
}
PROBE = ["probe_every=1", "probe_steps=320", "probe_episodes=5"]


def _learn(reg: Registry, name: str, extra: list[str]):
    env, method, steps, sets = RUNS[name]
    return run_learn(
        reg,
        env_id=env,
        method=method,
        steps=steps,
        overrides=[*sets, *extra],
        seed=3,
        demos_path=ROOT / "demos" / f"{env}.h5",
    )


@pytest.mark.parametrize("name", list(RUNS))
def test_probe_is_the_transfer_of_the_reward_and_changes_nothing_learnt(name: str, tmp_path: Path) -> None:
    with Registry(tmp_path / "reg") as reg:
        plain = _learn(reg, name, []).meta
        probed = _learn(reg, name, PROBE).meta
        probes = [p for p in probed.curve if "probe_distance" in p]
        assert len(probes) == 3  # one after every iteration (beside the last one's evaluation)
        assert not any("probe_distance" in p for p in plain.curve)
        # the probe only observes: same files, same identity (found and reused as the plain run)
        for f in ("reward.safetensors", "policy.pt"):
            assert reg.path(plain.id, f).read_bytes() == reg.path(probed.id, f).read_bytes(), f
        assert probed.config_hash == plain.config_hash and probed.config["probe_every"] == 1
        assert [p["distance"] for p in plain.curve] == [p["distance"] for p in probed.curve if "distance" in p]
        # the last probe ran on the final reward: it is `transfer --dist train` of the registered one
        t = run_transfer(reg, reward_id=probed.id, dist="train", steps=320, episodes=5, seed=3)
        assert probes[-1]["probe_distance"] == t.metrics["distance"]
        assert probes[-1]["probe_success"] == t.metrics["success_rate"]
        # and the probes tell rewards apart: not every snapshot scores the same
        assert len({p["probe_distance"] for p in probes}) > 1

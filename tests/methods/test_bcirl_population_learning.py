"""BC-IRL through a population: on every task a short run's reward trains new policies better as
it is learnt, measured as the issue asks, by the run's own reward probe (its last probe against
its first). Slow: ``python -m pytest -m slow tests/methods/test_bcirl_population_learning.py``."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.learn import learn_reward, prepare_learn
from bcirl_cli.runs.variants import variant

ROOT = Path(__file__).resolve().parents[2]
PENDULUM = ["ppo.gamma=0.95", "ppo.lr=1e-3", "ppo.epochs=10", "ppo.init_log_std=-0.5", "reward_lr=1e-3"]

#: task -> (env steps per learner, settings on top of the variant's, lower is better)
RUNS = {
    "pointmass": (500_000, ["probe_every=130", "probe_steps=300000"], True),
    "pointmass-obstacle": (1_500_000, ["probe_every=117", "probe_steps=500000"], True),
    "fetch": (500_000, ["probe_every=40", "probe_steps=200000"], True),
    "trifinger": (100_000, ["probe_every=1250", "probe_steps=50000"], True),
}


def _probes(env: str, steps: int, sets: list[str], demos: Path, seed: int = 0) -> list[float]:
    torch.set_num_threads(1)
    plan = prepare_learn(
        env_id=env,
        method="bcirl",
        demos_path=demos,
        steps=steps,
        seed=seed,
        overrides=[*variant("bcirl", "population").settings_on(env), *sets],
    )
    with Registry(Path(demos).parent / "reg") as reg:
        curve = learn_reward(plan, registry=reg).meta.curve
    return [p["probe_distance"] for p in curve if "probe_distance" in p]


#: measured known failures, kept strict so that a fix shows (docs/obstacle.md)
KNOWN_FAILURES = {"pointmass-obstacle": "measured: the probes go 0.321, 0.799 m: the reward got worse at training anew"}


@pytest.mark.slow
@pytest.mark.parametrize(
    "env",
    [
        pytest.param(env, marks=pytest.mark.xfail(strict=True, reason=KNOWN_FAILURES[env]))
        if env in KNOWN_FAILURES
        else env
        for env in RUNS
    ],
)
def test_a_short_population_runs_probe_improves_on_its_first(env: str, tmp_path: Path) -> None:
    steps, sets, lower = RUNS[env]
    (tmp_path / "d").mkdir()
    demos = tmp_path / "d" / f"{env}.h5"
    demos.symlink_to(ROOT / "demos" / f"{env}.h5")
    probes = _probes(env, steps, sets, demos)
    assert len(probes) >= 2, probes
    assert probes[-1] < probes[0] if lower else probes[-1] > probes[0], probes


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured: the probes go -168.6, -947.0, -641.3, -186.5; the first is already the best "
    "(docs/byo-env.md: the population does not hold on Pendulum)",
)
def test_a_short_population_runs_probe_improves_on_pendulum(tmp_path: Path) -> None:
    """docs/byo-env.md's Pendulum demos (its expert, 10 episodes), its policy settings."""
    from bcirl_cli.runs.collect import collect_demos, prepare_collect

    demos = tmp_path / "d" / "pendulum.h5"
    plan = prepare_collect(
        "gym:Pendulum-v1",
        num=10,
        seed=0,
        out=demos,
        cache_dir=tmp_path / "x",
        overrides=[*PENDULUM[:4], "total_steps=400000"],
    )
    collect_demos(plan)
    probes = _probes("gym:Pendulum-v1", 400_000, [*PENDULUM, "probe_every=25", "probe_steps=200000"], demos)
    assert len(probes) >= 2 and probes[-1] > probes[0], probes  # a return: higher is better

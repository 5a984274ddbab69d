"""The shipped registries (rewards/study/*) are what the code makes: a run redone from scratch
gives the same reward bytes as the shipped one, and every shipped artefact passes verify."""

from __future__ import annotations

from pathlib import Path

import pytest

from bcirl_cli.demos.hdf5 import sha256_file
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import config_hash
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.shipped import SHIPPED, ReadOnlyRegistry
from bcirl_cli.runs import checks, learn

ROOT = Path(__file__).resolve().parents[2]
LAYERS = sorted(p for p in SHIPPED.glob("*") if (p / "registry.db").is_file())


@pytest.mark.parametrize("root", LAYERS, ids=[p.name for p in LAYERS])
def test_every_shipped_artefact_verifies(root):
    with ReadOnlyRegistry(root) as reg:
        problems = Registry.verify(reg)  # reads only (no --clean)
    assert [p for p in problems if p.severity == "error"] == []


@pytest.mark.slow
@pytest.mark.parametrize(
    "layer, env, method",
    [
        ("reach", "fetch", "airl"),  # ~1-2 min
        ("pointmass", "pointmass", "airl"),  # ~35-55 min on 2 busy cores (the paper's 5M steps)
    ],
)
def test_a_rerun_from_scratch_gives_the_shipped_reward_bytes(tmp_path, layer, env, method):
    """Seed 0 of the method at its preset and budget, from an empty registry, on the kind of CPU
    that made the shipped run (the earlier CI machines; another kind gives other bytes)."""
    if not (SHIPPED / layer / "registry.db").is_file():
        pytest.skip(f"no shipped registry {layer}")
    with ReadOnlyRegistry(SHIPPED / layer) as shipped:
        runs = [
            m
            for m in shipped.find("reward", env=env, method=method, seed=0)
            if m.config_hash == config_hash(preset(env, method))
        ]
        assert runs, f"no shipped {method} seed-0 reward at the current preset in {layer}"
        want = runs[-1]
    demos = ROOT / "demos" / f"{env}.h5"
    assert sha256_file(demos) == want.demos_sha256  # the shipped demos are the ones it learned from
    checks.set_determinism()
    with Registry(tmp_path / "reg") as reg:
        plan = learn.prepare_learn(env_id=env, method=method, demos_path=demos, seed=0)
        got = learn.learn_reward(plan, registry=reg).meta
    assert got.config_hash == want.config_hash
    assert got.files["reward.safetensors"] == want.files["reward.safetensors"]
    assert got.metrics == want.metrics

"""``num_demos``: learning from the first N episodes of a demo file. The subset is a config field,
so it is in the run's config and hash (and absent from both when unset, so older runs keep theirs);
a bad value or one past the file's end is a one-line error before any work."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch
from cli_helpers import bcirl_here

from bcirl_cli.config import with_overrides
from bcirl_cli.demos.hdf5 import DemoSet, read_demos, write_demos
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import config_hash
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.tables import build_table
from bcirl_cli.runs.checks import set_determinism
from bcirl_cli.runs.learn import learn_reward, load_demos, prepare_learn
from bcirl_cli.runs.reproduce import reproduce

ROOT = Path(__file__).resolve().parents[2]
POINTMASS = ROOT / "demos" / "pointmass.h5"  # 4 episodes of 5 steps
FETCH = ROOT / "demos" / "fetch.h5"  # 100 episodes of 20 steps


def bcirl(*args: str, registry: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


@pytest.mark.parametrize(
    "value, needle",
    [
        ("0", "greater than or equal to 1"),
        ("2.5", "valid integer"),
        ("abc", "valid integer"),
        ("true", "must be a number, not true"),
    ],
)
def test_bad_values_are_rejected_by_the_config(value, needle):
    with pytest.raises(BcirlError, match=f"num_demos: .*{needle}"):
        with_overrides(preset("fetch", "bcirl"), [f"num_demos={value}"])


def test_unset_subset_leaves_the_config_and_hash_as_before():
    cfg = preset("fetch", "bcirl")
    dumped = cfg.model_dump(mode="json")
    assert "num_demos" not in dumped and cfg.num_demos is None
    assert config_hash(type(cfg).model_validate(dumped)) == config_hash(cfg)
    sub = with_overrides(cfg, ["num_demos=25"])
    assert sub.model_dump(mode="json")["num_demos"] == 25 and config_hash(sub) != config_hash(cfg)
    assert with_overrides(preset("fetch", "airl"), ["num_demos=5"]).num_demos == 5  # the IRL baselines too


def test_subset_is_the_first_episodes():
    ds, full = load_demos(FETCH, "fetch")
    _, five = load_demos(FETCH, "fetch", num_demos=5)
    assert len(full) == 100 * 20 and len(five) == 5 * 20
    assert torch.equal(five.obs, torch.cat([ep.observations for ep in ds.episodes[:5]]))
    assert torch.equal(five.actions, full.actions[:100]) and torch.equal(five.next_obs, full.next_obs[:100])
    _, all_ = load_demos(FETCH, "fetch", num_demos=100)
    assert torch.equal(all_.obs, full.obs)
    with pytest.raises(BcirlError, match=r"num_demos: 101 is more than the 100 episode\(s\) in .*fetch.h5"):
        load_demos(FETCH, "fetch", num_demos=101)


def test_a_run_records_its_subset(tmp_path):
    set_determinism()
    cfg = with_overrides(preset("pointmass", "bcirl"), ["num_demos=2", "total_steps=1280"])
    with Registry(tmp_path / "reg") as reg:
        plan = prepare_learn(env_id="pointmass", method="bcirl", demos_path=POINTMASS, seed=0, cfg=cfg)
        meta = learn_reward(plan, registry=reg).meta
        again = reg.get(meta.id)
    assert again.config["num_demos"] == 2 and again.config_hash == config_hash(cfg)
    assert again.info["demo_transitions"] == 2 * 5 and again.demos_sha256 == read_demos(POINTMASS).sha256


def test_cli_subset_past_the_file_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    registry = tmp_path / "reg"
    monkeypatch.chdir(ROOT)  # the working folder's demos/pointmass.h5, as the command line would find
    res = bcirl_here(
        capsys, "learn-reward", "--env", "pointmass", "--steps", "1280", "--set", "num_demos=5", registry=registry
    )
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert "num_demos: 5 is more than the 4 episode(s)" in lines[0] and "pointmass.h5" in lines[0]
    assert not registry.exists()  # failed before the registry was opened


def test_reproduce_checks_every_subset_before_any_run(tmp_path):
    ds = read_demos(FETCH, env="fetch")
    small = tmp_path / "fetch-30.h5"
    write_demos(
        small,
        DemoSet.build(
            ds.episodes[:30],
            env_id="fetch",
            dist="train",
            seed=0,
            expert_metric=ds.attrs.expert_metric,
            expert_metric_name=ds.attrs.expert_metric_name,
        ),
    )
    with Registry(tmp_path / "reg") as reg:
        with pytest.raises(BcirlError, match=r"num_demos: 50 is more than the 30 episode\(s\) in .*fetch-30.h5"):
            reproduce(registry=reg, table="reach-demos", seeds=1, steps_scale=1e-6, demos_path=small)
        assert reg.find("reward") == [] and reg.find("transfer") == []


def test_reproduce_reach_demos_fills_every_cell_and_reuses_them(tmp_path):
    """One learning run per demo subset (the 100-demo one is the preset's) and its Start Hard
    transfer; every cell is filled from the runs of its own column; a rerun makes nothing new."""
    set_determinism()
    with Registry(tmp_path / "reg") as reg:
        out = reproduce(registry=reg, table="reach-demos", seeds=1, steps_scale=1e-3, demos_path=FETCH)
        assert sorted(out.rewards) == [
            ("bcirl", 0),
            ("bcirl", 0, "num_demos=25"),
            ("bcirl", 0, "num_demos=5"),
            ("bcirl", 0, "num_demos=50"),
        ]
        assert len(out.transfers) == 4 and len(out.created) == 8
        subsets = {reg.get(out.rewards[k]).config.get("num_demos") for k in out.rewards}
        assert subsets == {None, 50, 25, 5}
        t = build_table(
            reg, out.table, methods=out.methods, reward_ids=out.rewards.values(), transfer_ids=out.transfers.values()
        )
        for col, key in zip(
            t.methods,
            [("bcirl", 0), ("bcirl", 0, "num_demos=50"), ("bcirl", 0, "num_demos=25"), ("bcirl", 0, "num_demos=5")],
        ):
            assert t.cell("Train", col).ids == [out.rewards[key]]
            hard = t.cell("Start Hard", col)
            assert hard.n == 1 and reg.get(hard.ids[0]).parent == out.rewards[key]
        again = reproduce(registry=reg, table="reach-demos", seeds=1, steps_scale=1e-3, demos_path=FETCH)
        assert again.created == [] and len(again.reused) == 8

"""Named variants: a variant is the preset plus its settings (the same config and bytes as --set),
recorded in the lineage, and a column of its own in the point-mass tables."""

from __future__ import annotations

import json

import pytest
from cli_helpers import bcirl, bcirl_here

from bcirl_cli.config import with_overrides
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import config_hash
from bcirl_cli.runs.studies import TABLE_DEFS
from bcirl_cli.runs.variants import VARIANTS, describe, identify, variant, variant_config


def test_a_variant_is_the_preset_with_its_settings_and_is_identified_by_its_config():
    for (method, name), v in VARIANTS.items():
        for env in ("pointmass", "pointmass-obstacle"):
            cfg = variant_config(env, method, name)
            assert cfg == with_overrides(preset(env, method), v.settings_on(env))
            same_as_preset = config_hash(cfg) == config_hash(preset(env, method))
            assert identify(env, method, cfg) == (None if same_as_preset else name)
            assert identify(env, method, cfg.model_dump(mode="json")) == identify(env, method, cfg)
    # the point-mass presets are the paper's AIRL and GCL; the corrections are the variants
    assert preset("pointmass", "airl").logprob == "raw" and preset("pointmass", "gcl").proposal == "policy"
    assert identify("pointmass", "airl", variant_config("pointmass", "airl", "raw-logprob")) is None
    assert (
        describe("pointmass", "airl", "executed-logprob") == "executed-logprob: logprob=executed (preset: logprob=raw)"
    )
    other = with_overrides(preset("pointmass", "airl"), ["logprob=executed", "reward_lr=3e-4"])
    assert identify("pointmass", "airl", other) is None  # a variant plus more is not that variant


def test_an_unknown_variant_is_one_line_naming_the_choices():
    with pytest.raises(
        BcirlError,
        match=r"variant: method .airl. has no variant 'nope' \(it has: executed-logprob, raw-logprob, no-logprob\)",
    ):
        variant("airl", "nope")


def test_the_point_mass_tables_have_a_column_per_correction_after_its_method():
    for table in ("pointmass", "pointmass-obstacle"):
        cols = TABLE_DEFS[table].method_columns(["bcirl", "airl", "gcl", "maxent"])
        assert [(c.key, c.label) for c in cols] == [
            ("bcirl", "BC-IRL"),
            ("bcirl/population", "BC-IRL (population)"),
            ("airl", "AIRL"),
            ("airl/executed-logprob", "AIRL (executed-action log pi)"),
            ("gcl", "GCL"),
            ("gcl/mixture-proposal", "GCL (mixture proposal)"),
            ("maxent", "MaxEnt"),
        ]


def test_cli_variant_records_its_name_and_the_report_puts_the_run_in_its_column(tmp_path):
    reg = tmp_path / "reg"
    steps = ["--env", "pointmass", "--method", "airl", "--steps", "1280", "--json"]
    res = bcirl("learn-reward", *steps, "--variant", "executed-logprob", registry=reg)
    assert res.returncode == 0, res.stderr
    same = bcirl("learn-reward", *steps, "--set", "logprob=executed", registry=reg)  # the same run by --set
    paper = bcirl("learn-reward", *steps, registry=reg)
    assert same.returncode == 0 and paper.returncode == 0
    metas = [
        json.loads(bcirl("rewards", "show", r, "--json", registry=reg).stdout)["artefact"] for r in ("r1", "r2", "r3")
    ]
    assert [m["info"].get("variant") for m in metas] == ["executed-logprob", "executed-logprob", None]
    assert metas[0]["config_hash"] == metas[1]["config_hash"] != metas[2]["config_hash"]
    files = [(reg / r / "reward.safetensors").read_bytes() for r in ("r1", "r2")]
    assert files[0] == files[1]  # same seed, same config: the same bytes
    report = bcirl("report", "--table", "pointmass", "--format", "json", registry=reg)
    assert report.returncode == 0, report.stderr
    data = json.loads(report.stdout)
    cells = {(c["row"], c["method"]): c for c in data["cells"]}
    assert cells[("Train", "airl/executed-logprob")]["ids"] == ["r2"]  # the latest of seed 0
    assert cells[("Train", "airl")]["ids"] == ["r3"]
    assert data["labels"]["airl/executed-logprob"] == "AIRL (executed-action log pi)"
    assert any("variant executed-logprob: logprob=executed (preset: logprob=raw)" in n for n in data["notes"])


def test_cli_bad_variant_is_exit_2_before_anything_runs(tmp_path, capsys):
    reg = tmp_path / "reg"
    res = bcirl_here(
        capsys, "learn-reward", "--env", "pointmass", "--method", "gcl", "--variant", "raw-logprob", registry=reg
    )
    assert res.returncode == 2 and "--variant" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (reg / "r1").exists()

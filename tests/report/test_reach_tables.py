"""The Fetch reach and TriFinger tables from a small hand-made registry: which run fills which
cell, mean +- s.e. over seeds, a missing cell shown as missing (never zero) in every format."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest
import torch
from hand_made import add_learned, add_transfer
from typer.testing import CliRunner

from bcirl_cli.envs import env_class
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.tables import FORMATS, build_table, render
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.studies import TABLE_DEFS

BCIRL_TRAIN = {0: 0.9, 1: 1.0, 2: 0.8}  # reward-learning policy's train success per seed
EASY_REWARD = {0: 0.97, 1: 0.99, 2: 0.95}  # new policy on the BC-IRL reward, Start Easy
EASY_PYBULLET = {0: 0.96, 1: 0.98}  # the same, evaluated on pybullet (seed 2 not run)


def _learned(reg: Registry, env: str, method: str, seed: int, metrics: dict, obs_dim: int) -> str:
    assert obs_dim == env_class(env).obs_dim
    return add_learned(reg, env=env, method=method, seed=seed, metrics=metrics)


def _transfer(
    reg: Registry,
    env: str,
    parent: str,
    seed: int,
    dist: str,
    metrics: dict,
    mode: str = "reward",
    eval_backend: str = "torch",
) -> str:
    return add_transfer(
        reg, env=env, parent=parent, seed=seed, dist=dist, metrics=metrics, mode=mode, eval_backend=eval_backend
    )


def _fetch(success: float) -> dict:
    return {"success_rate": success, "distance": 1.0 - success}


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    root = tmp_path_factory.mktemp("reach") / "reg"
    with Registry(root) as reg:
        for seed in BCIRL_TRAIN:
            r = _learned(reg, "fetch", "bcirl", seed, {"train_success": BCIRL_TRAIN[seed], "train_distance": 0.05}, 16)
            _transfer(reg, "fetch", r, seed, "easy", _fetch(EASY_REWARD[seed]))
            _transfer(reg, "fetch", r, seed, "hard", _fetch(0.5), mode="policy")
            if seed in EASY_PYBULLET:
                _transfer(reg, "fetch", r, seed, "easy", _fetch(EASY_PYBULLET[seed]), eval_backend="pybullet")
        a = _learned(reg, "fetch", "airl", 0, {"train_success": 0.7}, 16)
        _transfer(reg, "fetch", a, 0, "train", _fetch(0.0))  # a real zero: shown as 0.000, n=1
        b = _learned(reg, "fetch", "bc", 0, {"train_success": 0.6, "train_distance": 0.1}, 16)
        _transfer(reg, "fetch", b, 0, "region-hard", _fetch(0.25), mode="policy")
        t = _learned(reg, "trifinger", "bcirl", 0, {"train_distance": 0.0031}, 9)
        _transfer(reg, "trifinger", t, 0, "medium", {"distance": 0.0072, "success_rate": 1.0})
    return root


def test_reach_cells_come_from_the_right_runs(root):
    with Registry(root) as reg:
        t = build_table(reg, "reach")
    assert t.methods == [c.key for c in TABLE_DEFS["reach"].columns]
    assert t.rows == (
        "Train",
        "Start Easy",
        "Start Medium",
        "Start Hard",
        "Region Easy",
        "Region Medium",
        "Region Hard",
    )
    pol = t.cell("Train", "bcirl-policy")  # the reward-learning run's own train success
    assert pol.values == pytest.approx([0.9, 1.0, 0.8]) and pol.mean == pytest.approx(0.9)
    assert pol.se == pytest.approx(0.1 / math.sqrt(3)) and pol.paper == 1.00
    easy = t.cell("Start Easy", "bcirl-reward")
    assert easy.mean == pytest.approx(0.97) and easy.n == 3 and easy.paper == 1.00
    pyb = t.cell("Start Easy", "bcirl-reward-pybullet")
    assert pyb.values == pytest.approx([0.96, 0.98]) and pyb.seeds == [0, 1] and not pyb.paper_given
    assert t.cell("Start Hard", "bcirl-policy").mean == pytest.approx(0.5)
    assert t.cell("Start Hard", "bcirl-reward").n == 0  # the policy-mode run does not fill a Reward cell
    assert t.cell("Train", "bcirl-reward").n == 0  # Reward columns' Train is a transfer, none made here
    airl_train = t.cell("Train", "airl-reward")
    assert airl_train.values == [0.0] and airl_train.mean == 0.0  # a measured zero stays a zero
    assert t.cell("Train", "airl-policy").values == pytest.approx([0.7])
    assert t.cell("Region Hard", "bc-policy").values == pytest.approx([0.25])
    assert t.cell("Train", "bc-policy").values == pytest.approx([0.6])
    gail = t.cell("Start Easy", "gail-policy")
    assert gail.n == 0 and gail.mean is None and gail.paper == 0.88


def test_missing_cells_are_missing_in_every_format(root):
    with Registry(root) as reg:
        t = build_table(reg, "reach")
    texts = {fmt: render(t, fmt) for fmt in FORMATS}
    data = json.loads(texts["json"])
    gail = next(c for c in data["cells"] if c["row"] == "Start Easy" and c["method"] == "gail-policy")
    assert gail["mean"] is None and gail["n"] == 0 and gail["values"] == []
    rows = {(r["row"], r["method"]): r for r in csv.DictReader(io.StringIO(texts["csv"]))}
    assert rows[("Start Easy", "gail-policy")]["mean"] == "" and rows[("Start Easy", "gail-policy")]["n"] == "0"
    assert rows[("Train", "airl-reward")]["mean"] == "0.0"  # the measured zero
    assert "no runs (paper 0.88)" in texts["markdown"]
    assert "0.000 (n=1; paper not given)" in texts["markdown"]
    assert "0.900 ± 0.058 (n=3; paper 1.00)" in texts["markdown"]
    assert "BC-IRL (Reward), pybullet" in texts["markdown"] and "GAIL (Policy)" in texts["latex"]
    for fmt in ("rich", "markdown", "latex"):
        assert "no runs" in texts[fmt] and "0.970" in texts[fmt]
    assert texts["latex"].count("\\\\") == 8  # header + 7 rows


def test_trifinger_table_in_metres(root):
    with Registry(root) as reg:
        t = build_table(reg, "trifinger")
    assert t.methods == ["bcirl", "bcirl/population", "airl"]
    assert t.rows == ("Train", "delta 0.01", "delta 0.03", "delta 0.05")
    assert t.cell("Train", "bcirl").values == pytest.approx([0.0031]) and t.cell("Train", "bcirl").paper == 0.002
    assert t.cell("delta 0.03", "bcirl").values == pytest.approx([0.0072])
    assert t.cell("delta 0.01", "bcirl").n == 0 and t.cell("Train", "airl").n == 0
    md = render(t, "markdown")
    assert "0.0031 (n=1; paper 0.0020)" in md and "no runs (paper 0.0117)" in md


def test_reach_paper_values_match_the_spec():
    paper = TABLE_DEFS["reach"].paper
    assert [
        paper[("Start Hard", k)]
        for k in ("bcirl-reward", "airl-reward", "bcirl-policy", "airl-policy", "bc-policy", "gail-policy")
    ] == [0.76, 0.34, 0.48, 0.38, 0.35, 0.37]
    assert paper[("Region Medium", "airl-reward")] == 0.88 and paper[("Train", "airl-policy")] == 0.96
    assert TABLE_DEFS["trifinger"].paper[("delta 0.05", "airl")] == 0.0117


def test_cli_report_reach(root):
    from bcirl_cli.cli.app import app

    res = CliRunner().invoke(app, ["--registry", str(root), "report", "--table", "reach", "--format", "csv"])
    assert res.exit_code == 0, res.output
    assert res.output.startswith("table,row,method,mean,se,n,paper,seeds,ids\nreach,Train,bcirl-reward,")
    res = CliRunner().invoke(app, ["--registry", str(root), "report", "--table", "reech"])
    assert "unknown table 'reech'" in str(res.exception)  # main() maps it to one line and exit 2


def test_reach_lr_cells_come_from_runs_of_exactly_that_variant(tmp_path):
    from bcirl_cli.runs.studies import TABLE_DEFS, variant_config

    tdef = TABLE_DEFS["reach-lr"]
    row, col = tdef.rows[1], tdef.columns[2]  # policy lr 1e-3, reward lr 1e-2
    with Registry(tmp_path / "reg") as reg:
        cfg = variant_config("fetch", "bcirl", row, col)
        assert cfg.ppo.lr == 1e-3 and cfg.reward_lr == 1e-2 and cfg.reward_inputs == "fetch-relative"
        reg.register(
            "reward",
            env="fetch",
            method="bcirl",
            config=cfg,
            seed=0,
            metrics={"train_success": 0.6},
            reward=RewardNet(RewardSpec(obs_dim=16)),
        )
        _learned(reg, "fetch", "bcirl", 0, {"train_success": 1.0}, 16)  # the preset: in no grid cell
        t = build_table(reg, "reach-lr")
    assert t.rows == ("policy lr 1e-4", "policy lr 1e-3", "policy lr 1e-2", "policy lr 1e-1")
    assert t.methods == ["reward-lr-1e-4", "reward-lr-1e-3", "reward-lr-1e-2", "reward-lr-1e-1"]
    assert t.cell("policy lr 1e-3", "reward-lr-1e-2").values == [0.6]
    assert sum(c.n for c in t.cells.values()) == 1  # every other cell is missing, not the preset's 1.0
    assert "no runs (paper not given)" in render(t, "markdown")
    assert not any("not the preset" in n for n in t.notes)

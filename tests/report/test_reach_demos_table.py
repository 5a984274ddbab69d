"""`report --table reach-demos` from a small hand-made registry: each column counts only the runs
of its own demo subset (the 100-demo column: the preset's runs), a missing cell shows as missing."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
import torch
from hand_made import add_learned, add_transfer

from bcirl_cli.config import with_overrides
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.tables import FORMATS, build_table, render


def _reward(reg: Registry, seed: int, train_success: float, overrides: tuple[str, ...] = ()) -> str:
    cfg = with_overrides(preset("fetch", "bcirl"), overrides)
    return add_learned(reg, env="fetch", method="bcirl", seed=seed, metrics={"train_success": train_success}, cfg=cfg)


def _hard(reg: Registry, parent: str, seed: int, success: float) -> None:
    add_transfer(reg, env="fetch", parent=parent, seed=seed, dist="hard", metrics={"success_rate": success})


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    root = tmp_path_factory.mktemp("demos") / "reg"
    with Registry(root) as reg:
        for seed, (train, hard) in enumerate([(1.0, 0.9), (0.9, 0.6), (1.0, 0.3)]):
            _hard(reg, _reward(reg, seed, train), seed, hard)  # the preset: all 100 demos
        for seed, train in enumerate([0.8, 0.7]):
            r = _reward(reg, seed, train, ("num_demos=50",))
            if seed == 0:
                _hard(reg, r, seed, 0.0)  # a measured zero
        _reward(reg, 0, 0.1, ("num_demos=5", "reward_lr=1e-2"))  # another variant: in no cell
        _reward(reg, 0, 0.0, ("ppo.lr=0.1",))  # a later run of seed 0 that is not the preset: in no cell
    return root


def test_each_column_counts_its_own_subset(root):
    with Registry(root) as reg:
        t = build_table(reg, "reach-demos")
    assert t.methods == ["demos-100", "demos-50", "demos-25", "demos-5"]
    assert t.rows == ("Train", "Start Hard")
    full = t.cell("Train", "demos-100")
    assert full.values == pytest.approx([1.0, 0.9, 1.0]) and full.seeds == [0, 1, 2] and full.paper == 1.00
    assert t.cell("Start Hard", "demos-100").mean == pytest.approx(0.6)
    half = t.cell("Train", "demos-50")
    assert half.values == pytest.approx([0.8, 0.7]) and half.paper == 0.96
    hard_half = t.cell("Start Hard", "demos-50")
    assert hard_half.values == [0.0] and hard_half.seeds == [0]
    for row in t.rows:
        assert t.cell(row, "demos-25").n == 0
        assert t.cell(row, "demos-5").n == 0  # its only run has another reward lr


def test_missing_cells_are_missing_in_every_format(root):
    with Registry(root) as reg:
        t = build_table(reg, "reach-demos")
    texts = {fmt: render(t, fmt) for fmt in FORMATS}
    assert "no runs (paper 0.56)" in texts["markdown"]  # 25 demos, Start Hard
    assert "0.000 (n=1; paper 0.70)" in texts["markdown"]  # the measured zero
    assert "| 100 demos | 50 demos | 25 demos | 5 demos |" in texts["markdown"]
    rows = {(r["row"], r["method"]): r for r in csv.DictReader(io.StringIO(texts["csv"]))}
    assert rows[("Train", "demos-25")]["mean"] == "" and rows[("Train", "demos-25")]["n"] == "0"
    assert rows[("Start Hard", "demos-50")]["mean"] == "0.0"
    cells = {(c["row"], c["method"]): c for c in json.loads(texts["json"])["cells"]}
    assert cells[("Start Hard", "demos-5")]["mean"] is None and cells[("Start Hard", "demos-5")]["values"] == []
    for fmt in ("rich", "markdown", "latex"):
        assert "no runs" in texts[fmt]

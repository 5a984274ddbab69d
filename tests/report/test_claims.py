"""`report --claims` on a small hand-made registry: verdicts, Welch intervals checked by hand,
one line per claim and per variant, the same numbers in every format."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest
import torch
from cli_helpers import bcirl
from hand_made import add_learned, add_transfer

from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.claims import (
    FAILS,
    HOLDS,
    TOO_FEW,
    check_claims,
    load_claims,
    render_claims,
    t_quantile,
    welch_interval,
)
from bcirl_cli.report.tables import FORMATS
from bcirl_cli.runs.variants import variant_config

# Eval (Test) per seed: BC-IRL clearly better than AIRL (the preset), level with the executed-log-pi
# variant; GCL has one seed only
TEST = {
    "bcirl": [0.02, 0.03, 0.025],
    "airl": [0.15, 0.16, 0.14],
    "airl/executed-logprob": [0.01, 0.04, 0.02],
    "gcl": [1.0],
}


def _add(reg: Registry, key: str, seed: int, distance: float) -> None:
    method, _, name = key.partition("/")
    cfg = variant_config("pointmass", method, name) if name else preset("pointmass", method)
    r = add_learned(reg, env="pointmass", method=method, seed=seed, metrics={"train_distance": 0.1}, cfg=cfg)
    add_transfer(reg, env="pointmass", parent=r, seed=seed, dist="test", metrics={"distance": distance}, method=method)


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    root = tmp_path_factory.mktemp("claims") / "reg"
    with Registry(root) as reg:
        for key, values in TEST.items():
            for seed, v in enumerate(values):
                _add(reg, key, seed, v)
    return root


def test_t_quantiles_and_the_welch_interval_match_hand_values():
    for df, q in ((1, 12.706205), (2, 4.302653), (4, 2.776445), (10, 2.228139), (30, 2.042272)):
        assert t_quantile(0.975, df) == pytest.approx(q, abs=1e-5)
    # equal variances 0.01, n = 3 each: se = sqrt(2 * 0.01 / 3), Welch df = 4
    diff, lo, hi = welch_interval([0.1, 0.2, 0.3], [0.5, 0.7, 0.6])
    half = 2.776445 * math.sqrt(0.02 / 3)
    assert diff == pytest.approx(-0.4) and lo == pytest.approx(-0.4 - half, abs=1e-5)
    assert hi == pytest.approx(-0.4 + half, abs=1e-5)


def test_every_claim_names_its_paper_table_and_numbers():
    claims = load_claims()
    assert len({c["id"] for c in claims}) == len(claims) >= 10
    for c in claims:
        assert c["table"] and c["row"] and c["text"] and c["paper"]["source"]
        assert isinstance(c["paper"]["better"], float) and isinstance(c["paper"]["than"], float)


def test_verdicts_one_line_per_claim_and_variant(root):
    with Registry(root) as reg:
        verdicts = {(v.claim, v.than): v for v in check_claims(reg, table="pointmass") if v.better == "bcirl"}
        population = {
            (v.claim, v.than): v for v in check_claims(reg, table="pointmass") if v.better == "bcirl/population"
        }
    paper = verdicts[("pm-test-airl", "airl")]
    assert paper.verdict == HOLDS and paper.better_seeds == paper.than_seeds == 3
    assert paper.better_mean == pytest.approx(0.025) and paper.than_mean == pytest.approx(0.15)
    # distance: lower is better, so the difference is than - better
    d, lo, hi = welch_interval(TEST["airl"], TEST["bcirl"])
    assert (paper.diff, paper.low, paper.high) == pytest.approx((d, lo, hi)) and lo > 0
    assert (paper.paper_better, paper.paper_than) == (0.04, 0.53) and "Table 1" in paper.source
    var = verdicts[("pm-test-airl", "airl/executed-logprob")]
    assert var.verdict == FAILS and var.low < 0 < var.high and "contains zero" in var.detail
    assert var.than_label == "AIRL (executed-action log pi)" and var.paper_than is None  # the paper ran no such AIRL
    gcl = verdicts[("pm-test-gcl", "gcl")]
    assert gcl.verdict == TOO_FEW and gcl.diff is None and gcl.than_seeds == 1
    assert verdicts[("pm-test-gcl", "gcl/mixture-proposal")].verdict == TOO_FEW  # no runs at all
    assert verdicts[("pm-train-airl", "airl")].verdict == TOO_FEW  # no Eval (Train) runs
    # BC-IRL's own variant column is checked against the same columns (no runs of it here)
    assert set(population) == set(verdicts) and all(v.verdict == TOO_FEW for v in population.values())
    assert all(v.paper_better is None and v.paper_than is None for v in population.values())
    assert population[("pm-test-airl", "airl")].better_label == "BC-IRL (population)"


def test_every_format_carries_the_same_verdicts(root):
    with Registry(root) as reg:
        verdicts = check_claims(reg, table="pointmass")
    data = json.loads(render_claims(verdicts, "json"))["verdicts"]
    rows = list(csv.DictReader(io.StringIO(render_claims(verdicts, "csv"))))
    assert len(data) == len(rows) == len(verdicts)
    for fmt in FORMATS:
        text = render_claims(verdicts, fmt)
        assert "Welch" in text
        for v in verdicts:
            assert v.verdict in text and v.claim in text
            if v.diff is not None and fmt in ("rich", "markdown", "latex"):
                assert f"{v.diff:.3f}" in text and f"{v.low:.3f}" in text
    for d, r, v in zip(data, rows, verdicts):
        assert d["verdict"] == r["verdict"] == v.verdict and d["than"] == r["than"] == v.than
        assert (float(r["low"]) if r["low"] else None) == d["low"] == v.low


def test_cli_claims_and_bad_table(root):
    res = bcirl("report", "--claims", "--table", "pointmass", "--format", "markdown", registry=root)
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("| pm-")]
    # 5 claims; those against AIRL and GCL also against their variant; each for both BC-IRL columns
    assert len(lines) == 16
    bad = bcirl("report", "--claims", "--table", "reach-lr", registry=root)
    assert bad.returncode == 2 and "no claims about table 'reach-lr'" in bad.stderr


def test_figure_table_draws_the_table_as_bars(root, tmp_path):
    res = bcirl("report", "--figure", "table", "--table", "pointmass", "--out", str(tmp_path / "fig"), registry=root)
    assert res.returncode == 0, res.stderr
    png = tmp_path / "fig" / "table-pointmass.png"
    assert res.stdout.split()[0] == str(png) and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = bcirl("report", "--figure", "table", registry=root)
    assert bad.returncode == 2 and "--table" in bad.stderr

"""Paper tables assembled from a synthetic registry: numbers checked by hand, and every format
carries the same numbers."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.tables import FORMATS, PAPER, build_table, render
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.transfer_plan import transfer_config

TRAIN = {0: 0.02, 1: 0.04, 2: 0.06}  # bcirl train_distance per seed
EVAL_TRAIN = {0: 0.03, 1: 0.05, 2: 0.07}
EVAL_TEST = {0: 0.1, 1: 0.2, 2: 0.6}


def _reward(reg: Registry, method: str, seed: int, train: float, env: str = "pointmass") -> str:
    return reg.register(
        "reward",
        env=env,
        method=method,
        config=preset(env, "bcirl"),
        seed=seed,
        reward=RewardNet(RewardSpec(obs_dim=2)),
        metrics={"train_distance": train},
    ).id


def _transfer(
    reg: Registry,
    parent: str,
    method: str,
    seed: int,
    dist: str,
    distance: float,
    mode: str = "reward",
    env: str = "pointmass",
) -> str:
    cfg = transfer_config(env, mode=mode, dist=dist, steps=1280)
    return reg.register(
        "transfer",
        env=env,
        method=method,
        config=cfg,
        seed=seed,
        parent=parent,
        metrics={"distance": distance, "distance_se": 0.01, "success_rate": 0.0, "episodes": 100},
        info={"mode": mode, "dist": dist},
    ).id


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    root = tmp_path_factory.mktemp("tables") / "reg"
    with Registry(root) as reg:
        _reward(reg, "airl", 0, 0.5)  # airl first: the columns still follow the paper's order
        old = _reward(reg, "bcirl", 0, 9.0)  # superseded by the later seed-0 run below
        _transfer(reg, old, "bcirl", 0, "train", 9.0)
        for seed in TRAIN:
            r = _reward(reg, "bcirl", seed, TRAIN[seed])
            _transfer(reg, r, "bcirl", seed, "train", EVAL_TRAIN[seed])
            _transfer(reg, r, "bcirl", seed, "test", EVAL_TEST[seed])
            _transfer(reg, r, "bcirl", seed, "test", 5.0, mode="policy")  # not a table row
        _transfer(reg, None, "gt-dense", 0, "test", 7.0)  # gt rewards are not columns
        o = _reward(reg, "bcirl", 0, 3.0, env="pointmass-obstacle")  # other table
        _transfer(reg, o, "bcirl", 0, "test", 3.0, env="pointmass-obstacle")
    return root


def _se(values: list[float]) -> float:
    m = sum(values) / len(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1) / len(values))


def test_cells_are_mean_and_standard_error_over_seeds(root):
    with Registry(root) as reg:
        t = build_table(reg, "pointmass")
    # a named variant's column beside its method's: BC-IRL's population, AIRL's executed-action log pi
    assert t.methods == ["bcirl", "bcirl/population", "airl", "airl/executed-logprob"]
    train = t.cell("Train", "bcirl")
    assert train.n == 3 and train.seeds == [0, 1, 2]
    assert train.mean == pytest.approx(0.04) and train.se == pytest.approx(0.02 / math.sqrt(3))
    ev = t.cell("Eval (Train)", "bcirl")
    assert ev.mean == pytest.approx(0.05) and ev.se == pytest.approx(0.02 / math.sqrt(3))
    test = t.cell("Eval (Test)", "bcirl")
    assert test.mean == pytest.approx(0.3) and test.se == pytest.approx(math.sqrt(0.07 / 3))
    assert test.se == pytest.approx(_se([0.1, 0.2, 0.6]))
    assert all(i.startswith("t") for i in test.ids) and len(set(test.ids)) == 3
    airl = t.cell("Train", "airl")
    assert airl.n == 1 and airl.mean == pytest.approx(0.5) and airl.se is None
    assert t.cell("Eval (Test)", "airl").n == 0 and t.cell("Eval (Test)", "airl").mean is None
    assert t.cell("Train", "bcirl").paper == 0.03 and t.cell("Eval (Test)", "airl").paper == 0.53
    assert any("older reward run" in n for n in t.notes)  # the superseded seed-0 run (9.0) is left out
    left = next(n for n in t.notes if "older reward run" in n)
    assert "1 older reward run(s)" in left and "left out (r2)" in left  # which run: the 9.0 one
    assert "the latest of the preset config" in left  # and the rule


def test_columns_can_be_fixed_and_other_tables_are_separate(root):
    with Registry(root) as reg:
        t = build_table(reg, "pointmass", methods=["firl", "bcirl", "maxent"])
        obstacle = build_table(reg, "pointmass-obstacle")
    assert t.methods == ["bcirl", "bcirl/population", "maxent", "firl"]
    assert t.cell("Train", "maxent").paper is None and t.cell("Train", "firl").n == 0
    assert obstacle.methods == ["bcirl", "bcirl/population"] and obstacle.cell(
        "Eval (Test)", "bcirl"
    ).mean == pytest.approx(3.0)
    assert obstacle.cell("Eval (Train)", "bcirl").n == 0 and obstacle.cell("Eval (Test)", "bcirl").paper == 0.79


def test_restricting_to_given_runs(root):
    with Registry(root) as reg:
        full = build_table(reg, "pointmass")
        ids = full.cell("Train", "bcirl").ids[:2]
        t = build_table(reg, "pointmass", methods=["bcirl"], reward_ids=ids)
    assert t.cell("Train", "bcirl").values == pytest.approx([0.02, 0.04])
    assert t.cell("Eval (Test)", "bcirl").values == pytest.approx([0.1, 0.2])


def test_every_format_carries_the_same_numbers(root):
    with Registry(root) as reg:
        t = build_table(reg, "pointmass", methods=["bcirl", "airl", "gcl"])
    texts = {fmt: render(t, fmt) for fmt in FORMATS}
    data = json.loads(texts["json"])
    rows = list(csv.DictReader(io.StringIO(texts["csv"])))
    assert len(rows) == len(data["cells"]) == 18  # bcirl, its variant, airl, its variant, gcl, its variant
    for cell, row in zip(data["cells"], rows):
        c = t.cell(cell["row"], cell["method"])
        assert (row["row"], row["method"]) == (cell["row"], cell["method"])
        assert cell["mean"] == c.mean and cell["se"] == c.se and cell["n"] == c.n and cell["paper"] == c.paper
        assert (float(row["mean"]) if row["mean"] else None) == c.mean
        assert (float(row["se"]) if row["se"] else None) == c.se and int(row["n"]) == c.n
        for fmt in ("rich", "markdown", "latex"):
            text = texts[fmt]
            paper = "not given" if not c.paper_given else "NA" if c.paper is None else f"{c.paper:.2f}"
            assert paper in text, (fmt, paper)
            if c.n == 0:
                assert "no runs" in text
                continue
            assert f"{c.mean:.3f}" in text, (fmt, c.mean)
            if c.se is not None:
                assert f"{c.se:.3f}" in text, (fmt, c.se)
    assert "0.040 ± 0.012" in texts["markdown"] and r"$0.300 \pm 0.153$" in texts["latex"]
    assert "no runs (paper 1.60)" in texts["markdown"]  # GCL, Eval (Test)
    assert texts["latex"].count("\\\\") == 4  # header + 3 rows


def test_paper_values_match_the_spec():
    assert PAPER["pointmass"]["Eval (Test)"] == {
        "bcirl": 0.04,
        "airl": 0.53,
        "gcl": 1.60,
        "maxent": 0.36,
        "firl": 1.04,
        "bcirl-mpc": 0.07,
    }  # the appendix's MPC inner loop
    assert PAPER["pointmass-obstacle"]["Train"]["maxent"] is None
    assert PAPER["pointmass-obstacle"]["Eval (Train)"]["firl"] == 0.61


def test_cli_report_table(root, tmp_path):
    from bcirl_cli.cli.app import app

    runner = CliRunner()
    res = runner.invoke(app, ["--registry", str(root), "report", "--table", "pointmass", "--format", "json"])
    assert res.exit_code == 0, res.output
    with Registry(root) as reg:
        assert json.loads(res.stdout) == json.loads(render(build_table(reg, "pointmass"), "json"))
    out = tmp_path / "t" / "table.tex"
    res = runner.invoke(
        app, ["--registry", str(root), "report", "--table", "pointmass", "--format", "latex", "--out", str(out)]
    )
    assert res.exit_code == 0 and out.read_text().startswith("% Point mass")
    res = runner.invoke(app, ["--registry", str(root), "report", "--table", "pointmass"])
    assert res.exit_code == 0 and "BC-IRL" in res.stdout and "0.040 ± 0.012" in res.stdout


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--table", "fetch"], "unknown table"),
        (["--table", "pointmass", "--format", "yaml"], "unknown format"),
        ([], "exactly one of"),
        (["--table", "pointmass", "--figure", "frames"], "exactly one of"),  # reward/rollouts/curves draw a table
    ],
)
def test_cli_report_errors(root, args, needle):
    from bcirl_cli.cli.app import app

    res = CliRunner().invoke(app, ["--registry", str(root), "report", *args])
    assert isinstance(res.exception, BcirlError) and needle in str(res.exception)


def test_a_column_not_run_with_its_preset_is_named_in_the_notes(root, tmp_path):
    with Registry(root) as reg:
        t = build_table(reg, "pointmass")
    assert not any(n.startswith("BC-IRL: not the preset") for n in t.notes)  # registered with its preset
    airl = [n for n in t.notes if n.startswith("AIRL: not the preset config")]  # registered with BC-IRL's
    assert len(airl) == 1 and "logprob=null" in airl[0] and "more)" in airl[0]
    with Registry(tmp_path / "reg") as reg:
        cfg = preset("pointmass", "bcirl").model_copy(update={"reward_lr": 3e-4})
        reg.register(
            "reward",
            env="pointmass",
            method="bcirl",
            config=cfg,
            seed=0,
            reward=RewardNet(RewardSpec(obs_dim=2)),
            metrics={"train_distance": 0.1},
        )
        t = build_table(reg, "pointmass")
    assert "BC-IRL: not the preset config (reward_lr=0.0003)" in t.notes

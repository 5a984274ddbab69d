"""bcirl sweep: the grid is planned and checked whole before any run, a rerun reuses what is
registered, and bad input is one line, exit 2, with the registry untouched."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from demo_helpers import write_proportional_demos

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import config_hash
from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.studies import table_def, variant_config
from bcirl_cli.runs.sweep import parse_grid, plan_sweep, split_values, sweep

ROOT = Path(__file__).resolve().parents[2]
#: a tiny BC-IRL run: 32 envs x 5 steps x 4 inner updates = 640 env steps an iteration, 2 iterations
TINY = dict(env_id="pointmass", method="bcirl", steps=1280, overrides=("ppo.num_envs=32",))
GRID = ("ppo.lr=1e-4,1e-3", "reward_lr=1e-4,1e-3")


def test_grid_values_split_at_top_level_commas_only():
    assert split_values("1e-4,[64,64], 3") == ["1e-4", "[64,64]", "3"]
    assert parse_grid(["ppo.hidden=[64,64],[128]", "reward_lr=1e-3"]) == (
        ("ppo.hidden", ("[64,64]", "[128]")),
        ("reward_lr", ("1e-3",)),
    )


@pytest.mark.parametrize(
    "grid, words",
    [
        (["ppo.lr"], "expected KEY=VALUE"),
        (["ppo.lr=1e-4,"], "expected KEY=VALUE"),
        (["ppo.lr=1e-4", "ppo.lr=1e-3"], "given twice"),
        (["ppo.lr=1e-4,1e-4"], "listed twice"),
        (["ppo.nope=1"], "no setting 'nope'"),
        (["ppo.lr=-1"], "greater than 0"),
        (["ppo.lr=1e-4,0.0001"], "the same run"),
        (["ppo.num_envs=8"], "also set by --set"),
    ],
)
def test_a_bad_grid_fails_in_planning_naming_the_grid(tmp_path, grid, words):
    demos = write_proportional_demos(tmp_path / "pm.h5")
    with pytest.raises(BcirlError) as e:
        plan_sweep(**TINY, grid=grid, seeds=[0], demos_path=demos)
    assert e.value.field == "grid" and words in e.value.message


def test_the_reach_lr_grid_plans_the_runs_the_study_table_reads():
    """A sweep over the study's two learning rates makes the configs ``reproduce --table reach-lr`` finds."""
    lrs = "1e-4,1e-3,1e-2,1e-1"
    plan = plan_sweep(
        env_id="fetch",
        method="bcirl",
        grid=[f"ppo.lr={lrs}", f"reward_lr={lrs}"],
        seeds=[0],
        demos_path=ROOT / "demos" / "fetch.h5",
    )
    tdef = table_def("reach-lr")
    study = {config_hash(variant_config("fetch", "bcirl", row, col)) for row in tdef.rows for col in tdef.columns}
    assert len(plan.points) == 16 and {config_hash(p.job.cfg) for p in plan.points} == study


def test_a_rerun_of_a_sweep_reuses_every_run(tmp_path):
    demos = write_proportional_demos(tmp_path / "pm.h5")
    plan = plan_sweep(**TINY, grid=["reward_lr=1e-4,1e-3"], seeds=[0], demos_path=demos)
    events: list = []
    with Registry(tmp_path / "reg") as reg:
        first = sweep(plan, registry=reg)
        again = sweep(plan, registry=reg, emit=events.append)
        assert [m.id for m in reg.find("reward")] == ["r1", "r2"]
    assert [(r.artefact_id, r.reused) for r in first.runs] == [("r1", False), ("r2", False)]
    assert [(r.artefact_id, r.reused) for r in again.runs] == [("r1", True), ("r2", True)]
    assert [e.event for e in events] == ["done", "done"]  # nothing started


def _main(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    from bcirl_cli import cli

    monkeypatch.setattr(sys, "argv", ["bcirl", *args])
    with pytest.raises(SystemExit) as exit_info:
        cli.main()
    out = capsys.readouterr()
    return exit_info.value.code, out.out, out.err


@pytest.mark.parametrize(
    "args, flag",
    [
        (["--grid", "ppo.lr=1e-4,abc"], "--grid:"),
        (["--grid", "ppo.lr=1e-4", "--seeds", "0,x"], "--seeds:"),
        (["--grid", "ppo.lr=1e-4", "--backend", "spark"], "--backend:"),
        (["--grid", "ppo.lr=1e-4", "--num-cpus", "2"], "--backend:"),
        (["--grid", "ppo.lr=1e-4", "--env-backend", "pybullet"], "--env-backend:"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2_and_no_registry(tmp_path, monkeypatch, capsys, args, flag):
    demos = write_proportional_demos(tmp_path / "pm.h5")
    root = tmp_path / "reg"
    code, _, err = _main(
        monkeypatch, capsys, "--registry", str(root), "sweep", "--env", "pointmass", "--demos", str(demos), *args
    )
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"error: {flag}"), err
    assert not root.exists()  # nothing was written, not even an empty index


def test_cli_bad_grid_leaves_an_existing_registry_as_it_was(tmp_path, monkeypatch, capsys):
    demos = write_proportional_demos(tmp_path / "pm.h5")
    root = tmp_path / "reg"
    base = [
        "--registry",
        str(root),
        "sweep",
        "--env",
        "pointmass",
        "--demos",
        str(demos),
        "--steps",
        "1280",
        "--set",
        "ppo.num_envs=32",
        "--json",
    ]
    code, out, _ = _main(monkeypatch, capsys, *base, "--grid", "reward_lr=1e-3")
    assert code == 0 and [r["id"] for r in json.loads(out)["runs"]] == ["r1"]
    before = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    code, _, err = _main(monkeypatch, capsys, *base, "--grid", "reward_lr=1e-3,0")
    assert code == 2 and "--grid:" in err
    assert {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()} == before


def test_cli_backend_ray_without_ray_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError, as when not installed
    demos = write_proportional_demos(tmp_path / "pm.h5")
    for cmd in (
        ["sweep", "--env", "pointmass", "--grid", "reward_lr=1e-3", "--demos", str(demos)],
        ["reproduce", "--table", "pointmass", "--demos", str(demos)],
    ):
        code, _, err = _main(monkeypatch, capsys, "--registry", str(tmp_path / "reg"), *cmd, "--backend", "ray")
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2 and len(lines) == 1 and "ray is not installed" in lines[0], err
    assert not (tmp_path / "reg").exists()

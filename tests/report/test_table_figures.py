"""A table's figures (``report --figure reward|rollouts|curves --table T``): the runs each panel
draws are the table's cells', one panel per column with runs, and bad requests fail in one line."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import torch
from cli_helpers import bcirl, bcirl_here
from demo_helpers import write_proportional_demos
from hand_made import add_learned
from matplotlib.image import imread
from run_helpers import run_transfer
from typer.testing import CliRunner

from bcirl_cli.cli.app import app
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.shipped import open_layered
from bcirl_cli.report.arena import demo_file
from bcirl_cli.report.table_figures import column_runs, table_figure
from bcirl_cli.report.tables import build_table
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.variants import variant_config

CURVE = [{"step": 1280 * k, "distance": 1.0 / k} for k in range(1, 6)]


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    """BC-IRL seeds 0-1 with a policy each and real transfers of seed 0 to train and test;
    AIRL (the preset) seed 0 with a real transfer to test; AIRL (executed-action log pi) seed 1 only."""
    torch.set_num_threads(1)
    base = tmp_path_factory.mktemp("table-figures")
    demos = write_proportional_demos(base / "pm.h5")
    root = base / "reg"
    with Registry(root) as reg:
        for seed in (0, 1):
            cfg = preset("pointmass", "bcirl")
            policy = Agent.create(obs_dim=2, act_dim=2, cfg=cfg.ppo, seed=seed).to_bytes()
            reg.register(
                "reward",
                env="pointmass",
                method="bcirl",
                config=cfg,
                seed=seed,
                demos=demos,
                files={"policy.pt": policy},
                metrics={"train_distance": 0.1 + seed},
                curve=CURVE,
                reward=RewardNet(RewardSpec(obs_dim=2)),
            )
        for dist in ("train", "test"):
            run_transfer(reg, reward_id="r1", dist=dist, steps=1280, episodes=8)
        airl = add_learned(reg, env="pointmass", method="airl", seed=0, metrics={"train_distance": 0.07})
        run_transfer(reg, reward_id=airl, dist="test", steps=1280, episodes=8)
        add_learned(
            reg,
            env="pointmass",
            method="airl",
            seed=1,
            metrics={"train_distance": 0.02},
            cfg=variant_config("pointmass", "airl", "executed-logprob"),
        )
    return root


def test_column_runs_are_the_tables_cells(root):
    with Registry(root) as reg:
        t = build_table(reg, "pointmass")
        cols = {c.key: c for c in column_runs(reg, t)}
    # GCL, MaxEnt, f-IRL have no runs: no panels; each variant is a column of its own
    assert list(cols) == ["bcirl", "airl", "airl/executed-logprob"]
    assert cols["bcirl"].rewards == {0: "r1", 1: "r2"}
    assert cols["bcirl"].transfers == {"train": {0: "t1"}, "test": {0: "t2"}}
    assert cols["bcirl"].values["test"][0] == t.cell("Eval (Test)", "bcirl").values[0]
    assert cols["airl"].rewards == {0: "r3"} and cols["airl"].transfers == {"test": {0: "t3"}}
    assert cols["airl/executed-logprob"].rewards == {1: "r4"}, "the variant's run is not the preset's column"


@pytest.mark.parametrize("name", ["reward", "rollouts", "curves"])
def test_table_figures_are_written_one_panel_per_column(root, tmp_path, name):
    with Registry(root) as reg:
        paths = table_figure(name, registry=reg, table="pointmass", out_dir=tmp_path / "all")
    assert sorted(p.name for p in paths) == [f"{name}-pointmass.pdf", f"{name}-pointmass.png"]
    img = imread(next(p for p in paths if p.suffix == ".png"))[..., :3].mean(axis=-1)
    assert img.var() > 1e-3, "blank image"
    if name == "curves":
        return
    # one column fewer (the variant's run removed): one panel less in the grid, a smaller picture
    small = tmp_path / "reg"
    shutil.copytree(root, small)
    with Registry(small) as reg:
        reg.remove("r4")
        fewer = table_figure(name, registry=reg, table="pointmass", out_dir=tmp_path / "fewer")
    h, w = imread(next(p for p in fewer if p.suffix == ".png")).shape[:2]
    assert h * w < img.shape[0] * img.shape[1]


def test_the_demos_are_found_beside_a_shipped_run(root, tmp_path, monkeypatch):
    """A shipped run's recorded demos path is another machine's: demos/ENV.h5 is used if its sha256 matches."""
    with Registry(root) as reg:
        meta = reg.get("r1")
    gone = meta.model_copy(update={"demos": str(tmp_path / "elsewhere" / "pm.h5")})
    monkeypatch.chdir(tmp_path)
    assert demo_file(gone) is None
    (tmp_path / "demos").mkdir()
    shutil.copy(meta.demos, tmp_path / "demos" / "pointmass.h5")
    assert demo_file(gone) == Path("demos") / "pointmass.h5"
    assert demo_file(gone.model_copy(update={"demos_sha256": "0" * 64})) is None, "another file's sha256"


def test_rollouts_of_a_shipped_transfer_read_its_policy_through_the_layer(root, tmp_path, monkeypatch):
    shipped = tmp_path / "shipped"
    shutil.copytree(root, shipped / "pm")
    monkeypatch.setenv("BCIRL_SHIPPED", str(shipped))
    with open_layered(tmp_path / "mine", create=False) as reg:
        paths = table_figure("rollouts", registry=reg, table="pointmass", out_dir=tmp_path / "f")
    assert paths[0].is_file() and not (tmp_path / "mine").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--figure", "curves", "--table", "pointmass", "--reward", "r1"], "either --table NAME's columns"),
        (["--figure", "reward", "--table", "reach"], "2-D point-mass arena"),
        (["--figure", "rollouts", "--table", "pointmass-obstacle"], "no runs in this registry"),
        (["--figure", "frames", "--table", "pointmass"], "exactly one of"),
    ],
)
def test_cli_table_figure_errors(root, tmp_path, args, message, capsys):
    res = bcirl_here(capsys, "report", *args, "--out", str(tmp_path / "f"), registry=root)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "f").exists()


def test_cli_table_figure(root, tmp_path):
    res = CliRunner().invoke(
        app,
        ["--registry", str(root), "report", "--figure", "curves", "--table", "pointmass", "--out", str(tmp_path / "f")],
    )
    assert res.exit_code == 0, res.output
    assert {Path(p).name for p in res.stdout.split()} == {"curves-pointmass.png", "curves-pointmass.pdf"}


def test_unknown_table_figure():
    with pytest.raises(BcirlError, match="not drawn per table"):
        table_figure("frames", registry=None, table="pointmass", out_dir=Path("unused"))  # type: ignore[arg-type]


def test_probes_figure_draws_each_learner_once_with_its_probe(tmp_path):
    """``--figure probes --table T`` works on every table (here TriFinger's, no 2-D arena): one line a
    learner (columns that share its runs drawn once), its own policy and its probes, per env step
    a learner took (a population's steps divided by its size)."""
    from hand_made import add_transfer

    root = tmp_path / "reg"
    probed = [
        {"step": 40_000 * k, "distance": 0.05 / k, "probe_distance": 0.08 / k, "probe_success": 0.0} for k in (1, 2, 3)
    ]
    with Registry(root) as reg:
        for seed in (0, 1):
            add_learned(reg, env="trifinger", method="bcirl", seed=seed, metrics={"train_distance": 0.03}, curve=probed)
            rid = add_learned(
                reg,
                env="trifinger",
                method="bcirl",
                seed=seed,
                metrics={"train_distance": 0.01},
                curve=[{**p, "step": 4 * p["step"]} for p in probed],
                cfg=variant_config("trifinger", "bcirl", "population"),
            )
            add_transfer(reg, env="trifinger", parent=rid, seed=seed, dist="hard", metrics={"distance": 0.02})
        paths = table_figure("probes", registry=reg, table="trifinger", out_dir=tmp_path / "fig")
    assert [p.suffix for p in paths] == [".png", ".pdf"] and imread(paths[0]).shape[0] > 200
    res = bcirl("report", "--figure", "probes", registry=root)
    assert res.returncode == 2 and "--table" in res.stderr and len(res.stderr.strip().splitlines()) == 1

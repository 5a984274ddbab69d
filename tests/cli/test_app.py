"""The CLI end to end on tiny budgets: exit codes, one-line errors, --json, nothing lost."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from cli_helpers import bcirl, bcirl_here

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "demos" / "pointmass.h5"


def test_help_lists_the_commands(tmp_path):
    res = bcirl("--help", registry=tmp_path)
    assert res.returncode == 0
    for cmd in ("collect-demos", "learn-reward", "transfer", "report", "rewards"):
        assert cmd in res.stdout


def _bad_demos(tmp_path: Path) -> dict[str, Path]:
    files = {}
    files["missing"] = tmp_path / "nope.h5"
    (tmp_path / "text.h5").write_text("not hdf5")
    files["not-hdf5"] = tmp_path / "text.h5"
    good = h5py.File(SHIPPED, "r")
    for name, edit in {
        "nan": lambda f: f["episodes/000000/observations"].__setitem__((0, 0), np.nan),
        "wrong-size": None,
    }.items():
        path = tmp_path / f"{name}.h5"
        path.write_bytes(SHIPPED.read_bytes())
        with h5py.File(path, "r+") as f:
            if name == "wrong-size":
                for ep in f["episodes"].values():
                    data = ep["observations"][...]
                    del ep["observations"]
                    ep["observations"] = np.concatenate([data, data[:, :1]], axis=1)
                f.attrs["obs_dim"] = 3
            else:
                edit(f)
        files[name] = path
    good.close()
    return files


@pytest.mark.parametrize("case", ["missing", "not-hdf5", "nan", "wrong-size"])
def test_bad_demos_give_one_line_exit_2_and_registry_intact(tmp_path, case, capsys):
    registry = tmp_path / "reg"
    path = _bad_demos(tmp_path)[case]
    res = bcirl_here(
        capsys, "learn-reward", "--env", "pointmass", "--demos", str(path), "--steps", "1280", registry=registry
    )
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert path.name in lines[0]
    assert not (registry / "r1").exists()


@pytest.mark.parametrize(
    "args, needle",
    [
        (["learn-reward", "--env", "cartpole"], "--env"),
        (["collect-demos", "--env", "cartpole"], "--env"),
        (["learn-reward", "--env", "pointmass", "--method", "sorcery"], "sorcery"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, args, needle, capsys):
    res = bcirl_here(capsys, *args, registry=tmp_path / "reg")
    assert res.returncode == 2
    assert needle in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["rewards", "list", "--registry", "x"], "--registry"),  # a global option after the subcommand
        (["learn-reward", "--env", "pointmass", "--steps", "abc"], "--steps"),
        (["frobnicate"], "frobnicate"),
        (["transfer"], "--reward"),
    ],
)
def test_usage_errors_are_one_line_exit_2(tmp_path, args, needle, capsys):
    res = bcirl_here(capsys, *args, registry=tmp_path / "reg")
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert res.returncode == 2, res.stderr
    assert len(lines) == 1 and needle in lines[0] and "--help" in lines[0], res.stderr


def test_learn_reward_registers_r1_with_lineage(tmp_path):
    registry = tmp_path / "reg"
    res = bcirl(
        "learn-reward", "--env", "pointmass", "--steps", str(1280 * 20), "--seed", "3", "--json", registry=registry
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["id"] == "r1" and out["metrics"]["train_distance"] is not None
    show = bcirl("rewards", "show", "r1", "--json", registry=registry)
    assert show.returncode == 0, show.stderr
    meta = json.loads(show.stdout)
    text = json.dumps(meta)
    for needle in ("pointmass", "bcirl", "demos_sha256", "git_revision", "package_version", "train_distance"):
        assert needle in text
    # a second run gets the next id and leaves r1 intact
    res2 = bcirl("learn-reward", "--env", "pointmass", "--steps", "1280", "--json", registry=registry)
    assert json.loads(res2.stdout)["id"] == "r2"
    verify = bcirl("rewards", "verify", "--json", registry=registry)
    assert verify.returncode == 0, verify.stdout + verify.stderr


def test_learn_reward_runs_on_the_obstacle_task(tmp_path):
    registry = tmp_path / "reg"
    res = bcirl("learn-reward", "--env", "pointmass-obstacle", "--steps", "6400", "--json", registry=registry)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["id"] == "r1" and out["env"] == "pointmass-obstacle"
    assert 0.0 <= out["metrics"]["train_distance"] < 3.0


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--method", "airl", "--inner-updates", "2"], "--inner-updates"),
        (["--method", "maxent", "--steps", "1280"], "--steps"),
        (["--method", "gcl", "--steps", "100"], "--steps"),
        (["--env", "fetch", "--method", "maxent"], "maxent"),
        (["--inner-updates", "2", "--steps", "1280"], "--steps"),  # K = 2 makes an iteration 2560 steps
        (["--method", "airl", "--set", "logprob=raww"], "--set"),
        (["--method", "airl", "--set", "ppo.lrr=1e-3"], "lrr"),
        (["--env", "trifinger", "--set", "reward_inputs=fetch-relative"], "reward_inputs"),
        (["--env", "trifinger", "--method", "airl", "--set", "reward_inputs=centred"], "unknown reward input"),
    ],
)
def test_baseline_option_errors_are_one_line_exit_2(tmp_path, args, needle, capsys):
    registry = tmp_path / "reg"
    env = [] if "--env" in args else ["--env", "pointmass"]
    res = bcirl_here(capsys, "learn-reward", *env, *args, registry=registry)
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert res.returncode == 2 and len(lines) == 1 and needle in lines[0], res.stderr
    assert not (registry / "r1").exists()


def test_set_changes_the_recorded_config_and_the_report_says_so(tmp_path):
    registry = tmp_path / "reg"
    res = bcirl(
        "learn-reward",
        "--env",
        "pointmass",
        "--method",
        "airl",
        "--steps",
        "1280",
        "--json",
        "--set",
        "logprob=executed",
        "--set",
        "ppo.lr=3e-4",
        registry=registry,
    )
    assert res.returncode == 0, res.stderr
    meta = json.loads(bcirl("rewards", "show", "r1", "--json", registry=registry).stdout)["artefact"]
    assert meta["config"]["logprob"] == "executed" and meta["config"]["ppo"]["lr"] == 3e-4
    assert meta["config"]["reward_lr"] == 1e-3  # the rest is the preset
    report = bcirl("report", "--table", "pointmass", "--format", "markdown", registry=registry)
    assert report.returncode == 0, report.stderr
    assert 'AIRL: not the preset config (logprob="executed", ppo.lr=0.0003, total_steps=1280)' in report.stdout


def test_bc_registers_a_policy_that_transfers_zero_shot_only(tmp_path):
    registry = tmp_path / "reg"
    res = bcirl("learn-reward", "--env", "pointmass", "--method", "bc", "--json", registry=registry)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["id"] == "p1" and out["kind"] == "policy"
    assert out["metrics"]["train_distance"] < 0.2  # cloned from 4 demos that end 0.002 from the goal
    zero = bcirl("transfer", "--reward", "p1", "--mode", "policy", "--dist", "train", "--json", registry=registry)
    assert zero.returncode == 0, zero.stderr
    assert abs(json.loads(zero.stdout)["metrics"]["distance"] - out["metrics"]["train_distance"]) < 0.05
    bad = bcirl("transfer", "--reward", "p1", "--dist", "train", registry=registry)
    assert bad.returncode == 2 and "--mode: artefact p1 is a bc policy with no reward: only zero-shot" in bad.stderr
    assert not (registry / "t2").exists()


def _commands(group, path=()):
    for name, cmd in group.commands.items():
        yield (*path, name)
        if hasattr(cmd, "commands"):
            yield from _commands(cmd, (*path, name))


def test_help_text_renders_as_written():
    """Rich turns ``:name:`` into an emoji (``gym:ID:`` became an ID sign): every help page stays
    text; and flags, typer's own --help too, show bare, without a ``<bool>`` type."""
    import typer
    from typer.testing import CliRunner

    from bcirl_cli.cli.app import app

    group = typer.main.get_command(app)
    paths = list(_commands(group))
    assert {("learn-reward",), ("rewards", "verify"), ("reproduce",)} <= set(paths)
    for path in paths:
        res = CliRunner().invoke(app, [*path, "--help"], terminal_width=100)
        assert res.exit_code == 0, (path, res.output)
        # ASCII and rich's box drawing (U+2500..U+257F) only
        odd = {c for c in res.output if ord(c) > 127 and not 0x2500 <= ord(c) <= 0x257F}
        assert not odd, (path, odd)
        assert "<bool>" not in res.output, path

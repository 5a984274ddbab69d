"""Bad input at the boundary: seeds, damaged or implausible demo files, options and ids. Each is a
one-line error (exit 2) before any work starts, and the registry is left as it was."""

from __future__ import annotations

import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from cli_helpers import cli, one_line

from bcirl_cli.demos.hdf5 import read_demos
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.nets import RewardNet, RewardSpec

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "demos" / "pointmass.h5"


@pytest.mark.parametrize("seed", ["9223372036854775808", "99999999999999999999", "-1"])
@pytest.mark.parametrize(
    "command",
    [
        ["learn-reward", "--env", "pointmass", "--steps", "1280"],
        ["transfer", "--reward", "gt-dense", "--env", "pointmass", "--dist", "train", "--steps", "1280"],
        ["collect-demos", "--env", "pointmass"],
    ],
)
def test_seed_out_of_range(seed: str, command: list[str], tmp_path: Path, capsys) -> None:
    code, out, err = cli(capsys, "--registry", str(tmp_path / "reg"), *command, "--seed", seed)
    line = one_line(err)
    assert code == 2 and "--seed" in line and "2^63" in line, err
    assert not (tmp_path / "reg").exists()  # refused before anything was opened or trained


def _episode_edit(path: Path, fn) -> Path:
    with h5py.File(path, "r+") as f:
        fn(f, f["episodes/000000"])
    return path


def _replace(g, name: str, **kw) -> None:
    del g[name]
    g.create_dataset(name, **kw)


def _resize_all(g, steps: int) -> None:
    for name in list(g.keys()):
        data = g[name][()]
        reps = -(-steps // data.shape[0])
        _replace(g, name, data=np.concatenate([data] * reps)[:steps])


DAMAGE = {
    "2 GiB shape claim": (
        lambda f, g: _replace(g, "observations", shape=(2**28, 2), dtype="f4"),
        "268435456 steps, expected 5",
    ),
    "2^40-row claim": (
        lambda f, g: _replace(g, "observations", shape=(2**40, 2), dtype="f4", chunks=(1024, 2)),
        "1099511627776 steps, expected 5",
    ),
    "0-d observations": (lambda f, g: _replace(g, "observations", data=np.float32(1.0)), "a scalar"),
    "int observations": (
        lambda f, g: _replace(g, "observations", data=g["observations"][()].astype(np.int32)),
        "expected float32",
    ),
    "2-step episode": (lambda f, g: _resize_all(g, 2), "2 steps, expected 5"),
    "1000-step episode": (lambda f, g: _resize_all(g, 1000), "1000 steps, expected 5"),
    "values of 3e38": (lambda f, g: g["next_observations"].__setitem__((0, 0), 3e38), "3e+38"),
    "format_version 1.0": (lambda f, g: f.attrs.__setitem__("format_version", 1.0), "format_version"),
}


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_implausible_demo_files_are_refused(kind: str, tmp_path: Path) -> None:
    path = tmp_path / "demos.h5"
    shutil.copyfile(SHIPPED, path)
    edit, needle = DAMAGE[kind]
    _episode_edit(path, edit)
    assert path.stat().st_size < 10 * 2**20  # the big claims are claims: nothing that size is on disk
    for env in ("pointmass", None):
        with pytest.raises(BcirlError) as info:
            read_demos(path, env=env)
        assert needle in str(info.value) and str(path) in str(info.value) and "\n" not in str(info.value)


def test_cli_refuses_a_bad_demo_file_before_the_registry(tmp_path: Path, capsys) -> None:
    path = tmp_path / "demos.h5"
    shutil.copyfile(SHIPPED, path)
    _episode_edit(path, DAMAGE["2 GiB shape claim"][0])
    code, _, err = cli(
        capsys,
        "--registry",
        str(tmp_path / "reg"),
        "learn-reward",
        "--env",
        "pointmass",
        "--steps",
        "1280",
        "--demos",
        str(path),
    )
    assert code == 2 and str(path) in one_line(err)
    assert not (tmp_path / "reg").exists()


@pytest.fixture
def one_reward(tmp_path: Path) -> Path:
    with Registry(tmp_path / "reg") as reg:
        reg.register(
            "reward",
            env="pointmass",
            method="bcirl",
            config={},
            seed=0,
            reward=RewardNet(RewardSpec(obs_dim=2, hidden=(8,))),
        )
    return tmp_path / "reg"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["learn-reward", "--env", "pointmass", "--set", "reward_lr=Infinity"], "finite"),
        (["learn-reward", "--env", "pointmass", "--set", "ppo.lr=NaN"], "finite"),
        (["transfer", "--reward", "gt-dense", "--env", "pointmass", "--dist", "train", "--steps", "-1"], "--steps"),
        (["transfer", "--reward", "r1", "--dist", "train", "--steps", "-1"], "--steps"),
        (["rewards", "export", "r1", "/proc/foo.pt2"], "/proc/foo.pt2"),
        (["rewards", "show", "r1\n"], "is not an artefact id"),
        (["rewards", "show", " r1"], "is not an artefact id"),
    ],
)
def test_bad_options_are_one_line(args: list[str], needle: str, one_reward: Path, capsys) -> None:
    before = sorted(p.name for p in one_reward.rglob("*"))
    code, _, err = cli(capsys, "--registry", str(one_reward), *args)
    assert code == 2 and needle in one_line(err), err
    assert sorted(p.name for p in one_reward.rglob("*")) == before
    code, out, err = cli(capsys, "--registry", str(one_reward), "rewards", "show", "r1", "--json")
    assert code == 0 and '"id": "r1"' in out

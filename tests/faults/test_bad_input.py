"""Cases 10 and 11 of the fault trial (issue 28): every config setting is bounded and checked
before anything starts (one line, exit 2, nothing written), and a registry on a read-only file
system refuses ``rm`` and ``verify --clean`` in one line."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from cli_helpers import cli, one_line, tiny_registry
from fault_helpers import SHIPPED, small_disk, snapshot

LEARN = ["learn-reward", "--env", "pointmass", "--demos", str(SHIPPED), "--steps", "2560"]

#: (arguments, a word the one-line error holds): each was a traceback or an accepted run before
BAD = [
    (["--set", "reward_hidden=[-5]"], "reward_hidden"),
    (["--set", "ppo.hidden=[0]"], "ppo.hidden"),
    (["--set", "reward_hidden=[0]"], "reward_hidden"),
    (["--set", "ppo.gamma=5"], "ppo.gamma"),
    (["--set", "ppo.gamma=0"], "ppo.gamma"),
    (["--set", "ppo.clip=-1"], "ppo.clip"),
    (["--set", "ppo.max_grad_norm=-1"], "ppo.max_grad_norm"),
    (["--set", "reward_batch=1000000000"], "reward_batch"),
    (["--set", "eval_episodes=1000000000"], "eval_episodes"),
    (["--set", "ppo.num_envs=true"], "ppo.num_envs"),
    (["--set", "ppo.num_envs=100000", "--set", "ppo.num_steps=100"], "batch"),
    (["--set", "ppo.lr=1e999"], "ppo.lr"),
    (["--set", "ppo.lr=NaN"], "ppo.lr"),
    (["--steps", "18446744073709551616"], "--steps"),
]


@pytest.mark.parametrize("extra, word", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_setting_is_one_line_before_anything(tmp_path: Path, extra: list[str], word: str, capsys) -> None:
    root = tmp_path / "reg"
    code, out, err = cli(capsys, "--registry", str(root), *LEARN, *extra)
    line = one_line(err)
    assert code == 2 and word in line and out == "", err
    assert not (root / "checkpoints").exists() and not (root / "r1").exists()  # nothing started


@pytest.mark.parametrize(
    "args, word",
    [
        (
            ["transfer", "--reward", "gt-dense", "--env", "pointmass", "--dist", "train", "--episodes", "1000000000"],
            "--episodes",
        ),
        (
            ["transfer", "--reward", "gt-dense", "--env", "pointmass", "--dist", "train", "--steps", str(10**12)],
            "--steps",
        ),
        (["reproduce", "--table", "pointmass", "--steps-scale", "inf"], "--steps-scale"),
        (["reproduce", "--table", "pointmass", "--steps-scale", "nan"], "--steps-scale"),
    ],
)
def test_bad_budget_is_one_line(tmp_path: Path, args: list[str], word: str, capsys) -> None:
    code, out, err = cli(capsys, "--registry", str(tmp_path / "reg"), *args)
    assert code == 2 and word in one_line(err) and out == "", err


@pytest.fixture
def read_only_registry(tmp_path: Path):
    """A registry of r1, t1, t2 on a tmpfs remounted read-only (EROFS: root's permissions do not help)."""
    with small_disk(tmp_path / "mnt", "4m") as mnt:
        root = tiny_registry(mnt / "reg")
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        yield root


@pytest.mark.parametrize("args", [("rewards", "rm", "t2"), ("rewards", "verify", "--clean"), ("rewards", "reindex")])
def test_read_only_registry_refuses_in_one_line(read_only_registry: Path, args: tuple[str, ...], capsys) -> None:
    before = snapshot(read_only_registry)
    code, out, err = cli(capsys, "--registry", str(read_only_registry), *args)
    line = one_line(err)
    assert code == 2 and str(read_only_registry) in line, err
    assert snapshot(read_only_registry) == before
    code, _, err = cli(capsys, "--registry", str(read_only_registry), "rewards", "verify")  # reading still works
    assert code == 0, err

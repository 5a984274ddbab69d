"""``--seeds`` on learn-reward and transfer: one artefact per seed, with its single run's bytes."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import bcirl_here

ROOT = Path(__file__).resolve().parents[2]
TINY = ["--steps", "1280", "--set", "ppo.num_envs=16", "--set", "eval_episodes=4"]


def bcirl(*args: str, registry: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def ids(res: subprocess.CompletedProcess) -> list[str]:
    assert res.returncode == 0, res.stderr
    return [json.loads(line)["id"] for line in res.stdout.splitlines()]


@pytest.fixture(scope="module")
def stacked_and_single(tmp_path_factory) -> tuple[Path, Path]:
    """Seeds 0 and 2 learned side by side in one registry, and one by one in another."""
    a, b = tmp_path_factory.mktemp("stacked"), tmp_path_factory.mktemp("single")
    assert ids(
        bcirl("learn-reward", "--env", "pointmass", "--method", "bcirl", *TINY, "--seeds", "0,2", "--json", registry=a)
    ) == ["r1", "r2"]
    for seed in ("0", "2"):
        ids(
            bcirl(
                "learn-reward", "--env", "pointmass", "--method", "bcirl", *TINY, "--seed", seed, "--json", registry=b
            )
        )
    return a, b


def test_learn_reward_seeds_registers_each_seeds_single_run_bytes(stacked_and_single) -> None:
    a, b = stacked_and_single
    for rid, seed in (("r1", 0), ("r2", 2)):
        for name in ("reward.safetensors", "policy.pt"):
            assert sha(a / rid / name) == sha(b / rid / name)
        meta = json.loads((a / rid / "meta.json").read_text())
        assert meta["seed"] == seed and meta["info"]["stacked_with"] == [0, 2]
    assert sha(a / "r1" / "reward.safetensors") != sha(a / "r2" / "reward.safetensors")


def test_transfer_seeds_pairs_rewards_with_seeds(stacked_and_single) -> None:
    a, b = stacked_and_single
    steps = ["--dist", "test", "--steps", "1280", "--episodes", "8"]
    assert ids(bcirl("transfer", "--reward", "r1,r2", "--seeds", "0,2", *steps, "--json", registry=a)) == ["t1", "t2"]
    for rid, seed in (("r1", "0"), ("r2", "2")):
        ids(bcirl("transfer", "--reward", rid, "--seed", seed, *steps, "--json", registry=b))
    for tid, parent in (("t1", "r1"), ("t2", "r2")):
        assert sha(a / tid / "policy.pt") == sha(b / tid / "policy.pt")
        meta_a, meta_b = (json.loads((r / tid / "meta.json").read_text()) for r in (a, b))
        assert meta_a["parent"] == parent and meta_a["metrics"] == meta_b["metrics"]


@pytest.mark.parametrize(
    "args,message",
    [
        (
            ["learn-reward", "--env", "pointmass", "--method", "bcirl", "--seeds", "0,x"],
            "--seeds: wants comma-separated",
        ),
        (["learn-reward", "--env", "pointmass", "--method", "bcirl", "--seeds", "1,1"], "--seeds: lists a seed twice"),
        (["learn-reward", "--env", "pointmass", "--method", "bcirl", "--seeds", "0,1", "--resume"], "--seeds: a stack"),
        (["transfer", "--reward", "r1,r2,r1", "--seeds", "0,1", "--dist", "test"], "--reward: names 3 rewards for 2"),
    ],
)
def test_bad_seeds_are_one_line_and_change_nothing(stacked_and_single, args: list[str], message: str, capsys) -> None:
    a, _ = stacked_and_single
    before = {p: p.read_bytes() for p in sorted(a.rglob("*")) if p.is_file()}
    res = bcirl_here(capsys, *args, registry=a)
    assert res.returncode == 2 and res.stderr.strip().startswith(f"error: {message}"), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert {p: p.read_bytes() for p in sorted(a.rglob("*")) if p.is_file()} == before

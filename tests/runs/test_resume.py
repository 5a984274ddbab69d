"""Checkpoint and resume (``rl/resume.py``, ``checkpoints.py``): a run killed mid-way and resumed
ends with the same bytes as an uninterrupted run; concurrent runs never share a checkpoint file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from run_helpers import run_learn, run_transfer

from bcirl_cli.registry.checkpoints import RunCheckpoints
from bcirl_cli.registry.core import Registry

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "demos" / "pointmass.h5"
TINY = ["ppo.num_envs=16", "eval_episodes=4", "checkpoint_every=1"]

#: a tiny budget per method: three outer iterations (or three gradient steps)
SETTINGS = {
    "bcirl": (TINY, 240),
    "airl": (TINY, 240),
    "gail": (TINY, 240),
    "firl": (TINY + ["disc_updates=2"], 240),
    "gcl": (TINY + ["demo_density_steps=5"], 240),
    "bc": (["ppo.num_envs=16", "eval_episodes=4", "iterations=3", "eval_every=2"], None),
    "maxent": (["iterations=3", "grid=16", "eval_every=2"], None),
    "bcirl-mpc": (["iterations=3", "eval_episodes=4", "eval_every=2", "plan_steps=2"], None),
}


class Killed(BaseException):
    """Stands in for SIGKILL inside this process: raised right after a checkpoint is on disk."""


def _result_bytes(reg: Registry, aid: str) -> dict[str, torch.Tensor] | bytes:
    meta = reg.get(aid)
    if meta.kind == "reward":
        return reg.path(aid, "reward.safetensors").read_bytes()
    return torch.load(reg.path(aid, "policy.pt"), weights_only=True)


def _learn(reg: Registry, method: str, **kw):
    overrides, steps = SETTINGS[method]
    return run_learn(
        reg,
        env_id="pointmass",
        method=method,
        steps=steps,
        overrides=overrides,
        demos_path=SHIPPED,
        seed=3,
        checkpoint_every=1,
        **kw,
    )


@pytest.mark.parametrize("method", list(SETTINGS))
def test_killed_run_resumes_to_the_same_bytes(method: str, tmp_path: Path, monkeypatch) -> None:
    with Registry(tmp_path / "a") as reg:
        straight = _result_bytes(reg, _learn(reg, method).meta.id)
    original = RunCheckpoints.write

    def write_then_die(self, snap):
        original(self, snap)
        raise Killed

    with Registry(tmp_path / "b") as reg:
        monkeypatch.setattr(RunCheckpoints, "write", write_then_die)
        with pytest.raises(Killed):
            _learn(reg, method)
        monkeypatch.undo()
        assert reg.list() == [] and len(list((reg.root / "checkpoints").glob("*/*/latest.pt"))) == 1
        outcome = _learn(reg, method, resume=True)
        assert outcome.resumed_from == 1
        resumed = _result_bytes(reg, outcome.meta.id)
        assert not list((reg.root / "checkpoints").glob("*/*"))  # removed once registered
    if isinstance(straight, bytes):
        assert resumed == straight
    else:
        assert straight.keys() == resumed.keys()
        assert all(torch.equal(straight[k][n], resumed[k][n]) for k in straight for n in straight[k])


@pytest.mark.parametrize("method", ["bcirl", "airl"])
def test_sigkilled_cli_run_resumes_byte_identical(method: str, tmp_path: Path) -> None:
    args = [
        "--env",
        "pointmass",
        "--method",
        method,
        "--steps",
        "240",
        "--seed",
        "1",
        "--demos",
        str(SHIPPED),
        *[x for kv in TINY for x in ("--set", kv)],
    ]

    def run(registry: Path, *extra: str, fault: str | None = None) -> subprocess.CompletedProcess:
        env = {**os.environ, **({"BCIRL_FAULT": fault} if fault else {})}
        return subprocess.run(
            [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), "learn-reward", *args, *extra],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
            cwd=ROOT,
        )

    with Registry(tmp_path / "a") as reg:  # the uninterrupted run, in this process (the same config)
        run_learn(reg, env_id="pointmass", method=method, steps=240, overrides=TINY, demos_path=SHIPPED, seed=1)
    killed = run(tmp_path / "b", fault="checkpoint-written:2")
    assert killed.returncode == -signal.SIGKILL
    again = run(tmp_path / "b", "--resume")
    assert again.returncode == 0 and "resumed from iteration 2" in again.stderr, again.stderr
    a, b = (tmp_path / d / "r1" / "reward.safetensors" for d in "ab")
    assert a.read_bytes() == b.read_bytes()


def test_concurrent_runs_never_share_a_checkpoint(tmp_path: Path) -> None:
    live, _ = RunCheckpoints.open(tmp_path, "key", resume=False)
    live.write({"iteration": 4})
    other, state = RunCheckpoints.open(tmp_path, "key", resume=True)  # the first run is alive: not taken
    assert state is None and other.folder != live.folder
    other.write({"iteration": 2})
    other.release()  # dies
    third, state = RunCheckpoints.open(tmp_path, "key", resume=True)
    assert third.folder == other.folder and state == {"iteration": 2}
    live.finish()
    third.finish()
    assert not (tmp_path / "key").exists()


@pytest.mark.parametrize("mode", ["reward", "policy+reward"])
def test_killed_transfer_resumes_to_the_same_bytes(mode: str, tmp_path: Path, monkeypatch) -> None:
    def run(reg: Registry, reward_id: str, **kw):
        return run_transfer(
            reg,
            reward_id=reward_id,
            dist="test",
            mode=mode,
            steps=3 * 1280,
            seed=2,
            episodes=4,
            checkpoint_every=1,
            **kw,
        )

    original = RunCheckpoints.write

    def write_then_die(self, snap):
        original(self, snap)
        raise Killed

    policies = []
    for name, kill in (("a", False), ("b", True)):
        with Registry(tmp_path / name) as reg:
            rid = _learn(reg, "airl").meta.id  # a reward with its policy
            if kill:
                monkeypatch.setattr(RunCheckpoints, "write", write_then_die)
                with pytest.raises(Killed):
                    run(reg, rid)
                monkeypatch.undo()
            out = run(reg, rid, resume=kill)
            policies.append(reg.path(out.meta.id, "policy.pt"))
            assert out.meta.curve == reg.get(out.meta.id).curve
    a, b = (torch.load(p, weights_only=True) for p in policies)
    assert all(torch.equal(a[k][n], b[k][n]) for k in a for n in a[k])


def test_checkpoints_by_time_change_neither_the_bytes_nor_the_hashes(tmp_path: Path, monkeypatch) -> None:
    """A checkpoint after every iteration by time (``checkpoint_seconds=0``, every=1000) gives the
    bytes of a run that takes none, and the run's identity and checkpoint key are the same."""
    from bcirl_cli.registry.artefacts import config_hash
    from bcirl_cli.runs.learn import prepare_learn

    written: list[int] = []
    original = RunCheckpoints.write
    monkeypatch.setattr(
        RunCheckpoints, "write", lambda self, snap: (written.append(snap["iteration"]), original(self, snap))
    )
    got = {}
    for name, seconds in (("timed", "0"), ("none", "null")):
        settings = ["ppo.num_envs=16", "eval_episodes=4", "checkpoint_every=1000", f"checkpoint_seconds={seconds}"]
        with Registry(tmp_path / name) as reg:
            out = run_learn(reg, env_id="pointmass", method="bcirl", steps=240, overrides=settings, demos_path=SHIPPED)
            got[name] = _result_bytes(reg, out.meta.id)
        plan = prepare_learn(env_id="pointmass", method="bcirl", steps=240, overrides=settings, demos_path=SHIPPED)
        got[name + "-hashes"] = (config_hash(plan.cfg), plan.key)
    assert written == [1, 2]  # three iterations: a snapshot after each but the last, all by time
    assert got["timed"] == got["none"]
    assert got["timed-hashes"] == got["none-hashes"]
    default = prepare_learn(env_id="pointmass", method="bcirl", steps=240, overrides=TINY[:2], demos_path=SHIPPED)
    assert "checkpoint_seconds" not in default.cfg.model_dump()  # at its default: the dump (and hash) of before


def test_a_run_that_ends_leaves_no_lock(tmp_path: Path) -> None:
    """An ended run removes its lock (and its folder when there is no snapshot); a folder a
    SIGKILLed run left without a snapshot goes at the next run of its key."""
    empty, _ = RunCheckpoints.open(tmp_path, "key", resume=False)
    empty.release()
    assert not (tmp_path / "key").exists()
    kept, _ = RunCheckpoints.open(tmp_path, "key", resume=False)
    kept.write({"iteration": 3})
    kept.release()
    assert sorted(p.name for p in kept.folder.iterdir()) == ["latest.pt"]
    killed = tmp_path / "key" / "deadbeef"
    killed.mkdir()
    (killed / "lock").touch()
    os.utime(killed, (0, 0))  # old: not a run between its mkdir and its lock
    again, state = RunCheckpoints.open(tmp_path, "key", resume=True)
    assert state == {"iteration": 3} and again.folder == kept.folder and not killed.exists()
    again.finish()
    assert not (tmp_path / "key").exists()

"""Ctrl-C (SIGINT) and kill (SIGTERM) of a real ``bcirl learn-reward`` process: the message says
what is on disk and the command it prints continues the run to the bytes of an uninterrupted one."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

from run_helpers import run_learn

from bcirl_cli.registry.core import Registry

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "demos" / "pointmass.h5"
TINY = ["ppo.num_envs=16", "eval_episodes=4"]
ITERATIONS = 100  # long enough (about 7 s) that the signal lands in training even on a loaded machine
STEPS = ITERATIONS * 80  # outer iterations of 16 envs x 5 steps


def _args(*settings: str) -> list[str]:
    sets = [x for kv in (*TINY, *settings) for x in ("--set", kv)]
    return ["learn-reward", "--env", "pointmass", "--steps", str(STEPS), "--seed", "4", "--demos", str(SHIPPED), *sets]


def _start(registry: Path, args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "COLUMNS": "200"},
        # SIGINT as a terminal would deliver it, whatever this process inherited (a shell's
        # background job starts with it ignored, and Python then never raises KeyboardInterrupt)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _wait_for(pattern: str, root: Path, proc: subprocess.Popen, timeout: float = 300) -> None:
    end = time.monotonic() + timeout
    while not list(root.glob(pattern)):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"no {pattern} under {root}"
        time.sleep(0.05)


def _command(stderr: str) -> list[str]:
    """The command the message says to run, as this interpreter runs the package."""
    line = re.search(r"run:\n  (bcirl .*)$", stderr, re.M)
    assert line, stderr
    words = shlex.split(line.group(1))
    return [sys.executable, "-m", "bcirl_cli.cli", *words[1:]]


def test_sigint_says_which_checkpoint_and_its_command_resumes_to_the_same_bytes(tmp_path: Path) -> None:
    """The checkpoint is one by time (every second, not every 1,000 iterations): the resumed run
    has the bytes of one that took none, its info the wall time of both parts, and no lock stays."""
    with Registry(tmp_path / "a") as reg:  # the uninterrupted run
        settings = TINY + ["checkpoint_every=1000", "checkpoint_seconds=null"]
        run_learn(reg, env_id="pointmass", method="bcirl", steps=STEPS, overrides=settings, demos_path=SHIPPED, seed=4)
    registry = tmp_path / "b"
    proc = _start(registry, _args("checkpoint_every=1000", "checkpoint_seconds=1"))
    _wait_for("checkpoints/*/*/latest.pt", registry, proc)
    time.sleep(0.5)  # past the first iteration after it, so the run is further than its checkpoint
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    said = re.search(
        rf"interrupted at iteration (\d+) of {ITERATIONS}, .* the checkpoint of iteration (\d+) is on disk", stderr
    )
    assert said, stderr
    done, saved = int(said.group(1)), int(said.group(2))
    assert 1 <= saved <= done < ITERATIONS
    command = _command(stderr)
    assert command[-1] == "--resume" and "--steps" in command

    again = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"resuming from the checkpoint of iteration {saved}" in again.stderr
    assert f"resumed from iteration {saved}" in again.stderr
    a, b = (tmp_path / d / "r1" / "reward.safetensors" for d in "ab")
    assert a.read_bytes() == b.read_bytes()
    assert not list((registry / "checkpoints").iterdir())  # the folder, its snapshot and lock: gone
    with Registry(registry) as reg:
        info = reg.get("r1").info
    parts = info["wall_parts"]  # the killed part up to its checkpoint, then the resumed part
    assert len(parts) == 2 and all(p > 0 for p in parts)
    assert abs(info["wall_seconds"] - sum(parts)) <= 0.15 + 1e-9  # each of the three rounded to 0.1 s


def test_sigterm_before_a_checkpoint_says_there_is_none_and_when_the_first_comes(tmp_path: Path) -> None:
    registry = tmp_path / "r"
    proc = _start(registry, _args("checkpoint_every=1000", "checkpoint_seconds=600"))
    _wait_for("checkpoints/*/*/lock", registry, proc)
    time.sleep(1.0)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert "terminated " in stderr and "nothing was registered, and no checkpoint is on disk" in stderr, stderr
    assert "checkpoints come every 1,000 iterations and every 600 s" in stderr
    command = _command(stderr)
    assert command[3:] == ["--registry", str(registry), *_args("checkpoint_every=1000", "checkpoint_seconds=600")]
    assert not (registry / "checkpoints").exists() or not list((registry / "checkpoints").iterdir())  # no lock stays

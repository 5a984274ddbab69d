"""What the fault suite shares: a real SIGKILL at a ``BCIRL_FAULT`` point in a ``bcirl`` subprocess,
a snapshot of every artefact file, and the tiny learning run the trial used (scaled down)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "demos" / "pointmass.h5"

#: a learning run of three iterations, a checkpoint at each
LEARN = [
    "learn-reward",
    "--env",
    "pointmass",
    "--steps",
    "240",
    "--seed",
    "7",
    "--demos",
    str(SHIPPED),
    *("--set", "ppo.num_envs=16", "--set", "eval_episodes=4", "--set", "checkpoint_every=1"),
]


def run_bcirl(registry: Path, *args: str, fault: str | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, **({"BCIRL_FAULT": fault} if fault else {})}
    return subprocess.run(
        [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=ROOT,
    )


def kill_at(registry: Path, point: str, *args: str) -> None:
    """Run ``bcirl ARGS`` until it SIGKILLs itself at ``point`` (asserting it did)."""
    res = run_bcirl(registry, *args, fault=point)
    assert res.returncode == -signal.SIGKILL, (point, res.returncode, res.stderr[-2000:])


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file of every artefact folder, by path (the index and leftovers excluded)."""
    from bcirl_cli.registry.artefacts import parse_id

    return {
        str(p.relative_to(root)): p.read_bytes()
        for folder in sorted(root.iterdir())
        if folder.is_dir() and parse_id(folder.name)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@contextmanager
def small_disk(folder: Path, size: str) -> Iterator[Path]:
    """A tmpfs of ``size`` mounted at ``folder`` (a real full disk or read-only file system; root
    only, else the test skips saying why), unmounted after."""
    folder.mkdir()
    try:
        mounted = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True
        )
    except FileNotFoundError:
        pytest.skip("no mount command here")
    if mounted.returncode:
        pytest.skip("cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN)")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def fill(folder: Path, leave: int) -> None:
    """Fill ``folder``'s file system until ``leave`` bytes are free."""
    import shutil

    free = shutil.disk_usage(folder).free
    with open(folder / "fill", "wb") as f:
        f.write(b"\0" * max(0, free - leave))

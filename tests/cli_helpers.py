"""Ways tests run the CLI: in a subprocess (``bcirl``) or in this process (``cli``), and a
small registry to run it on."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from bcirl_cli.cli.app import main
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.nets import RewardNet, RewardSpec

ROOT = Path(__file__).resolve().parents[1]


def bcirl(*args: str, registry: Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), *args],
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        timeout=600,
    )


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """``bcirl ARGS`` in this process (no interpreter start-up): exit code, stdout, stderr."""
    old = sys.argv
    sys.argv = ["bcirl", *args]
    try:
        main()
        code = 0
    except SystemExit as e:
        code = int(e.code or 0)
    finally:
        sys.argv = old
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def bcirl_here(capsys, *args: str, registry: Path) -> subprocess.CompletedProcess:
    """``bcirl --registry REGISTRY ARGS`` in this process, shaped as ``bcirl``'s result: for the
    refusals that end before any work, where an interpreter's start-up is most of the cost."""
    code, out, err = cli(capsys, "--registry", str(registry), *args)
    return subprocess.CompletedProcess(["bcirl", *args], code, out, err)


def one_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


def tiny_registry(root: Path, *, transfers: int = 2) -> Path:
    """A registry holding r1 (a small point-mass reward) and ``transfers`` transfers of it (t1, t2, ...)."""
    with Registry(root) as reg:
        reg.register(
            "reward",
            env="pointmass",
            method="bcirl",
            config={"k": 0},
            seed=0,
            reward=RewardNet(RewardSpec(obs_dim=2, hidden=(8,))),
        )
        for k in range(1, transfers + 1):
            reg.register(
                "transfer",
                env="pointmass",
                method="ppo",
                config={"k": k},
                seed=k,
                parent="r1",
                files={"policy.pt": bytes([k]) * 1000},
            )
    return root

"""Off a terminal (a pipe, here) every command writes plain lines: tables as markdown, one line
per row whatever the width, and progress as log lines with the iteration, env steps/s, the
metrics and an ETA. Run through real pipes, as CI or ``| tee`` would."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "demos" / "pointmass.h5"


def _bcirl(registry: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "80", **env}
    for k in ("FORCE_TERMINAL", "TTY_COMPATIBLE", "BCIRL_SHIPPED"):
        env.pop(k, None)
    cmd = [sys.executable, "-m", "bcirl_cli.cli", "--registry", str(registry), *args]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)


def test_learn_reward_through_a_pipe_logs_lines_and_prints_a_line_per_field(tmp_path: Path) -> None:
    sets = [x for kv in ("ppo.num_envs=16", "eval_episodes=4", "eval_every=1") for x in ("--set", kv)]
    args = ["learn-reward", "--env", "pointmass", "--steps", "240", "--seed", "2", "--demos", str(SHIPPED), *sets]
    run = _bcirl(tmp_path / "r", *args, BCIRL_PROGRESS_SECONDS="0")
    assert run.returncode == 0, run.stderr
    logs = [ln for ln in run.stderr.splitlines() if ln.startswith("bcirl on pointmass: iteration")]
    assert [re.match(r"bcirl on pointmass: iteration (\d)/3", ln).group(1) for ln in logs] == ["1", "2", "3"]
    for ln in logs:  # whole figures, never cut at 80 columns
        assert re.search(r"eval dist \d\.\d{3}  [\d,]+ env steps/s  elapsed \d+ s", ln), ln
        assert "…" not in ln
    assert "ETA" in logs[0] and "ETA" not in logs[-1]  # the last line has nothing left to wait for
    out = run.stdout.splitlines()
    assert out[:4] == ["**registered r1**", "", "| field | value |", "|---|---|"]
    assert "train_success: the fraction of episodes ending within 0.05 of the goal" in run.stderr  # each metric
    assert "train_distance: the distance to the goal" in run.stderr and "over the 4 deterministic" in run.stderr
    assert "| id | r1 |" in out and any(re.fullmatch(r"\| train_distance \| \d\.\d{4} \|", ln) for ln in out)

    show = _bcirl(tmp_path / "r", "rewards", "show", "r1")
    assert show.returncode == 0, show.stderr
    assert "id: r1" in show.stdout.splitlines() and "| file | sha256 |" in show.stdout
    assert "bc_loss: behaviour-cloning loss" in show.stdout


def test_report_through_a_pipe_is_one_line_per_row_at_80_columns(tmp_path: Path) -> None:
    run = _bcirl(tmp_path / "empty", "report", "--table", "reach")  # the shipped study the install finds
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    rows = [ln for ln in lines if ln.startswith("| ")]
    assert rows[0].startswith("| | BC-IRL") and "(Reward)" in rows[0]  # the headers whole
    assert len(rows) == 1 + 7  # the header and the table's seven rows (Train, 3 starts, 3 regions), a line each
    assert "…" not in run.stdout and all(ln.count("|") == rows[0].count("|") for ln in rows)

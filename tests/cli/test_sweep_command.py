"""The run board: a live row per run on a terminal, a line per change in a file."""

from __future__ import annotations

import io

from rich.console import Console

from bcirl_cli.cli.sweep import RunBoard
from bcirl_cli.runs.jobs import RunEvent


def _events() -> list[RunEvent]:
    return [
        RunEvent("queued", 0, "bcirl seed 0: reward_lr=1e-3", total=1280),
        RunEvent("queued", 1, "bcirl seed 0: reward_lr=1e-2", total=1280),
        RunEvent("queued", 2, "bcirl seed 1: reward_lr=1e-3", total=1280),
        RunEvent("start", 0, "bcirl seed 0: reward_lr=1e-3", total=1280),
        RunEvent(
            "progress", 0, "bcirl seed 0: reward_lr=1e-3", steps=640, total=1280, stats={"bc_loss": 0.25, "secret": 1.0}
        ),
        RunEvent("done", 1, "bcirl seed 0: reward_lr=1e-2", steps=1280, total=1280, artefact_id="r7", reused=True),
        RunEvent("failed", 2, "bcirl seed 1: reward_lr=1e-3", total=1280, error="boom"),
    ]


def test_the_live_table_has_a_row_per_run_with_its_state():
    console = Console(file=io.StringIO(), force_terminal=True, width=150, height=40, color_system=None)
    board = RunBoard(console, "sweep")
    for ev in _events():
        board(ev)
    console.print(board._render())
    text = console.file.getvalue()
    assert "sweep: 1 running, 1 reused, 1 failed" in text
    row = {ln.split("  ")[0]: ln for ln in text.splitlines() if ln.startswith("bcirl")}
    assert "running" in row["bcirl seed 0: reward_lr=1e-3"] and "640/1,280" in row["bcirl seed 0: reward_lr=1e-3"]
    assert "bc_loss 0.250" in row["bcirl seed 0: reward_lr=1e-3"] and "secret" not in text
    assert "reused" in row["bcirl seed 0: reward_lr=1e-2"] and "r7" in row["bcirl seed 0: reward_lr=1e-2"]
    assert "failed" in row["bcirl seed 1: reward_lr=1e-3"] and "boom" in row["bcirl seed 1: reward_lr=1e-3"]


def test_a_file_gets_a_line_per_start_finish_or_failure():
    console = Console(file=io.StringIO(), force_terminal=False, width=150)
    with RunBoard(console, "sweep", every=3600) as board:  # no progress line falls due
        for ev in _events():
            board(ev)
    lines = console.file.getvalue().splitlines()
    assert [ln.split()[0] for ln in lines] == ["running", "reused", "failed", "sweep:"]
    assert lines[1].startswith("reused  bcirl seed 0: reward_lr=1e-2: 1,280/1,280 env steps") and lines[1].endswith(
        "r7"
    )
    assert lines[-1].startswith("sweep: 1 running, 1 reused, 1 failed")


def test_a_file_gets_a_running_runs_progress_every_so_often():
    console = Console(file=io.StringIO(), force_terminal=False, width=150)
    label = "bcirl seed 0: reward_lr=1e-3"
    with RunBoard(console, "sweep", every=0) as board:
        board(RunEvent("start", 0, label, total=1280))
        for steps in (320, 640):
            board(RunEvent("progress", 0, label, steps=steps, total=1280, stats={"bc_loss": 0.25}))
    lines = console.file.getvalue().splitlines()
    assert lines[0].startswith(f"running {label}: 0/1,280 env steps")
    assert lines[1].startswith(f"running {label}: 320/1,280 env steps") and lines[1].endswith("bc_loss 0.250")
    assert lines[2].startswith(f"running {label}: 640/1,280 env steps")


def test_quiet_prints_nothing():
    console = Console(file=io.StringIO(), force_terminal=False)
    with RunBoard(console, "sweep", quiet=True) as board:
        for ev in _events():
            board(ev)
    assert console.file.getvalue() == ""

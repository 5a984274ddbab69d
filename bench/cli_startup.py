"""Benchmark: how long the CLI takes to answer ``--help``, per command, in fresh processes, and
``report --table reach`` from the shipped layers (a real answer: it reads the registry).

    python bench/cli_startup.py [--repeats 5]

Each row runs ``bcirl [COMMAND] --help`` ``repeats`` times in a new interpreter and reports the
best and the median wall time (the best is the least-disturbed run on a shared machine), the
best CPU time of the process (user + system: what it costs on a quiet core, roughly), and
whether torch was imported on the way (it must not be, for --help). The target is under 0.5 s
on a quiet core for --help, 2 s for the report. Writes bench/results/cli_startup.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

COMMANDS = (
    [],
    ["collect-demos"],
    ["learn-reward"],
    ["transfer"],
    ["report"],
    ["reproduce"],
    ["rewards"],
    ["rewards", "verify"],
)
TARGET_S = 0.5
#: commands that answer (no --help): (argv, a word the answer holds, the target in seconds)
ANSWERS = ((["report", "--table", "reach"], "Fetch reach", 2.0),)
#: imports the --help path (or runs the command, with BENCH_ANSWER set), then says whether torch came with it
PROBE = (
    "import os, sys, runpy\n"
    "sys.argv = ['bcirl', *sys.argv[1:], *([] if os.environ.get('BENCH_ANSWER') else ['--help'])]\n"
    "try:\n    runpy.run_module('bcirl_cli.cli', run_name='__main__')\nexcept SystemExit:\n    pass\n"
    "print('TORCH' if 'torch' in sys.modules else 'NOTORCH', file=sys.stderr)"
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "cli_startup.json")
    args = ap.parse_args()
    from rich.console import Console
    from rich.table import Table

    rows = []
    runs = [(cmd, "Usage", TARGET_S, True) for cmd in COMMANDS] + [(c, w, t, False) for c, w, t in ANSWERS]
    for cmd, word, target, help_ in runs:
        times, cpu, torch_loaded = [], [], False
        for _ in range(args.repeats):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            r = subprocess.run(
                [sys.executable, "-c", PROBE, *cmd],
                capture_output=True,
                text=True,
                env={**os.environ, "COLUMNS": "100", **({} if help_ else {"BENCH_ANSWER": "1"})},
            )
            times.append(time.perf_counter() - start)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
            torch_loaded |= "NOTORCH" not in r.stderr
            if r.returncode != 0 or word not in r.stdout:
                raise SystemExit(f"bcirl {' '.join(cmd)} failed: {r.stderr.strip()[-300:]}")
        rows.append(
            {
                "command": " ".join(["bcirl", *cmd, *(["--help"] if help_ else [])]),
                "best_s": min(times),
                "median_s": statistics.median(times),
                "best_cpu_s": min(cpu),
                "imports_torch": torch_loaded,
                "target_s": target,
                "meets_target": min(times) < target,
            }
        )
    table = Table(title=f"CLI wall time ({args.repeats} runs each; target: --help < {TARGET_S} s, report < 2 s)")
    for col in ("command", "best s", "median s", "best CPU s", "imports torch", "meets target"):
        table.add_column(col)
    for r in rows:
        table.add_row(
            r["command"],
            f"{r['best_s']:.3f}",
            f"{r['median_s']:.3f}",
            f"{r['best_cpu_s']:.3f}",
            str(r["imports_torch"]),
            "yes" if r["meets_target"] else "no",
        )
    Console().print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    args.out.write_text(
        json.dumps({"rows": rows, "python": platform.python_version(), "load_1min": load}, indent=2) + "\n"
    )


if __name__ == "__main__":
    main()

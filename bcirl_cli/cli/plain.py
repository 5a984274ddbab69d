"""One choice for every command: a terminal gets rich's boxed tables and live progress bars;
anything else (a pipe, a file, CI, ``script``) gets plain lines that no width cuts: a table as
markdown, one line per row, and progress as a log line every ``BCIRL_PROGRESS_SECONDS`` (30).

Whether a console is a terminal is rich's call (``Console.is_terminal``: a TTY, or
``FORCE_TERMINAL`` / ``TTY_COMPATIBLE`` set), so the one switch is the same everywhere."""

from __future__ import annotations

import os
import time
from typing import Any

from rich.console import Console
from rich.table import Table
from rich.text import Text

#: seconds between the plain progress lines (the first and the last are always written)
EVERY_ENV = "BCIRL_PROGRESS_SECONDS"


def plain(console: Console) -> bool:
    """Lines rather than live displays and boxes: the console is not a terminal."""
    return not console.is_terminal


def _text(cell: Any) -> str:
    if isinstance(cell, Text):
        return cell.plain
    if isinstance(cell, str):
        return Text.from_markup(cell).plain
    return str(cell)


def table_lines(table: Table) -> str:
    """A rich table as markdown: its title, a header line, one line per row, its caption."""
    cols = table.columns
    rows = list(zip(*(list(c.cells) for c in cols))) if cols else []

    def line(cells: Any) -> str:
        return "| " + " | ".join(_text(c).replace("\n", " ").replace("|", "\\|") for c in cells) + " |"

    if not table.show_header and len(cols) == 2 and table.title is None:  # a grid of fields: "name: value"
        return "".join(f"{_text(k)}: {_text(v)}\n" for k, v in rows)
    lines = [] if table.title is None else [f"**{_text(table.title)}**", ""]
    if table.show_header:
        lines += [line(c.header for c in cols), "|" + "---|" * len(cols)]
    lines += [line(r) for r in rows]
    if table.caption is not None:
        lines += ["", _text(table.caption)]
    return "\n".join(lines) + "\n"


def print_table(console: Console, table: Table) -> None:
    """``table`` boxed on a terminal, else as markdown lines."""
    if plain(console):
        console.file.write(table_lines(table))
        console.file.flush()
    else:
        console.print(table)


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:,.0f} s"
    return f"{s / 60:,.1f} min" if s < 7200 else f"{s / 3600:,.1f} h"


class LogProgress:
    """What a rich ``Progress`` does, as log lines: one at the first update, then one every
    ``every`` seconds and one at the end (iteration, its info: metrics, env steps/s; elapsed, ETA).
    Answers the part of ``Progress``'s interface the commands use."""

    def __init__(self, console: Console, *, every: float | None = None, unit: str = "iteration") -> None:
        self.console, self.unit = console, unit
        self.every = float(os.environ.get(EVERY_ENV, "30")) if every is None else every
        self.tasks: list[dict[str, Any]] = []
        self.start = time.perf_counter()

    def __enter__(self) -> "LogProgress":
        return self

    def __exit__(self, *exc: object) -> None:
        for task in self.tasks:
            if task["said"] != (task["completed"], task["info"]) and task["completed"]:
                self._say(task)

    def add_task(self, description: str, total: float | None = None, **fields: Any) -> int:
        task = dict(description=description, total=total, completed=0, info=fields.get("info", ""), first=None)
        self.tasks.append({**task, "said": None, "last": -float("inf")})
        return len(self.tasks) - 1

    def update(self, task_id: int, *, completed: float | None = None, **fields: Any) -> None:
        task = self.tasks[task_id]
        if completed is not None:
            task["completed"] = completed
            if task["first"] is None:  # a fresh run counts from the start, a resumed one from here
                task["first"], task["t0"] = (0, self.start) if completed <= 1 else (completed, time.perf_counter())
        for k in ("total", "info", "description"):
            if fields.get(k) is not None:
                task[k] = fields[k]
        now = time.perf_counter()
        if task["said"] is None or now - task["last"] >= self.every or task["completed"] == task["total"]:
            self._say(task)

    def _say(self, task: dict[str, Any]) -> None:
        now = time.perf_counter()
        done, total = task["completed"], task["total"]
        where = f"{self.unit} {done:,.0f}" + ("" if total is None else f"/{total:,.0f}")
        parts = [f"{task['description']}: {where}", task["info"], f"elapsed {_duration(now - self.start)}"]
        ran = done - (task["first"] or 0)
        if total and ran > 0 and done < total:
            parts.append(f"ETA {_duration((now - task['t0']) / ran * (total - done))}")
        self.console.print("  ".join(p for p in parts if p), highlight=False, soft_wrap=True, markup=False)
        task["said"], task["last"] = (done, task["info"]), now

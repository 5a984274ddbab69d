"""The paper's point-mass tables (Table 1 and the appendix's obstacle table), from the registry.

Rows:

* ``Train``: the policy trained during reward learning, on the train distribution
  (the reward artefact's ``metrics["train_distance"]``);
* ``Eval (Train)`` / ``Eval (Test)``: a new policy trained from scratch with the frozen learned
  reward on the train / test distribution (transfer artefacts with ``mode = reward``).

A column per method, in the paper's order. A cell is the mean +- standard error over seeds, where
each seed contributes one value (the mean final distance over that run's evaluation episodes);
when a seed has several runs the most recent one counts. The assembled numbers
(:class:`PaperTable`) are rendered to every format from the same values.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from typing import Any, Iterable

from rich.console import Console
from rich.table import Table

from bcirl_cli.artefacts import ArtefactMeta
from bcirl_cli.config import config_changes, preset
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import METHODS
from bcirl_cli.registry import Registry

FORMATS = ("rich", "markdown", "latex", "csv", "json")
ROWS = ("Train", "Eval (Train)", "Eval (Test)")
#: transfer distribution of each evaluation row
ROW_DIST = {"Eval (Train)": "train", "Eval (Test)": "test"}
PAPER_ORDER = ("bcirl", "airl", "gcl", "maxent", "firl")
METHOD_LABELS = {name: spec.label for name, spec in METHODS.items()}
#: table name -> env the table is about
TABLES = {"pointmass": "pointmass", "pointmass-obstacle": "pointmass-obstacle"}

_PAPER_ROWS = {
    # Table 1 of the paper: final distance, mean over 3 seeds x 100 episodes (None = "NA")
    "pointmass": {
        "Train": (0.03, 0.08, 0.00, None, 0.07),
        "Eval (Train)": (0.03, 0.08, 2.07, 0.30, 0.08),
        "Eval (Test)": (0.04, 0.53, 1.60, 0.36, 1.04),
    },
    # appendix: point mass with obstacle
    "pointmass-obstacle": {
        "Train": (0.08, 0.62, 1.30, None, 0.41),
        "Eval (Train)": (0.62, 1.42, 2.02, 1.07, 0.61),
        "Eval (Test)": (0.79, 1.42, 2.01, 0.83, 1.53),
    },
}
#: PAPER[table][row][method] = the paper's value (None where the paper says NA)
PAPER: dict[str, dict[str, dict[str, float | None]]] = {
    t: {row: dict(zip(PAPER_ORDER, vals)) for row, vals in rows.items()} for t, rows in _PAPER_ROWS.items()
}
# appendix, BC-IRL with a gradient-based MPC inner loop on point mass (no Train figure given)
PAPER["pointmass"]["Eval (Train)"]["bcirl-mpc"] = 0.06
PAPER["pointmass"]["Eval (Test)"]["bcirl-mpc"] = 0.07


@dataclass
class Cell:
    """One (row, method) entry: a value per seed and their mean and standard error."""

    row: str
    method: str
    values: list[float] = field(default_factory=list)  # one per seed, in seed order
    seeds: list[int | None] = field(default_factory=list)
    ids: list[str] = field(default_factory=list)  # the artefact each value comes from
    paper: float | None = None
    na: bool = False  # the method has no value for this row by design (exact MaxEnt's Train)

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def mean(self) -> float | None:
        return sum(self.values) / self.n if self.values else None

    @property
    def se(self) -> float | None:
        """Standard error of the mean over seeds (sample std / sqrt(n)); None below 2 seeds."""
        if self.n < 2:
            return None
        m = self.mean
        assert m is not None
        var = sum((v - m) ** 2 for v in self.values) / (self.n - 1)
        return math.sqrt(var / self.n)

    def as_dict(self) -> dict[str, Any]:
        return {"row": self.row, "method": self.method, "mean": self.mean, "se": self.se, "n": self.n, "na": self.na,
                "paper": self.paper, "values": self.values, "seeds": self.seeds, "ids": self.ids}


@dataclass
class PaperTable:
    table: str
    env: str
    methods: list[str]
    cells: dict[tuple[str, str], Cell]
    rows: tuple[str, ...] = ROWS
    metric: str = "final distance to the goal (Euclidean norm; lower is better)"
    notes: list[str] = field(default_factory=list)

    def cell(self, row: str, method: str) -> Cell:
        return self.cells[(row, method)]

    def as_dict(self) -> dict[str, Any]:
        return {"table": self.table, "env": self.env, "metric": self.metric, "rows": list(self.rows),
                "methods": self.methods, "notes": self.notes,
                "cells": [self.cells[(r, m)].as_dict() for r in self.rows for m in self.methods]}


# -- assembly ------------------------------------------------------------------------------------
def _latest_per_seed(metas: Iterable[ArtefactMeta]) -> tuple[list[ArtefactMeta], int]:
    """One artefact per seed (the most recently registered), in seed order; and how many were dropped."""
    by_seed: dict[int | None, ArtefactMeta] = {}
    count = 0
    for m in metas:  # registry order: oldest first
        count += 1
        by_seed[m.seed] = m
    kept = sorted(by_seed.values(), key=lambda m: (m.seed is None, m.seed or 0))
    return kept, count - len(kept)


def _preset_changes(env: str, method: str, runs: list[ArtefactMeta], limit: int = 6) -> list[str]:
    """Settings in which the counted runs differ from the current preset (``--set``, or a preset
    changed since they ran), so a column is never silently a variant."""
    try:
        base = preset(env, method).model_dump(mode="json")
    except BcirlError:
        return []
    changed: dict[str, set[str]] = {}
    for r in runs:
        for key, value in config_changes(base, r.config).items():
            changed.setdefault(key, set()).add(json.dumps(value))
    shown = [f"{k}={' | '.join(sorted(v))}" for k, v in sorted(changed.items())[:limit]]
    return shown + ([f"and {len(changed) - limit} more"] if len(changed) > limit else [])


def _num(id_: str) -> int:
    return int("".join(c for c in id_ if c.isdigit()) or 0)


def order_methods(methods: Iterable[str]) -> list[str]:
    """The paper's column order; methods it does not have go last, alphabetically."""
    ms = set(methods)
    return [m for m in PAPER_ORDER if m in ms] + sorted(ms - set(PAPER_ORDER))


def build_table(
    registry: Registry, table: str, *, methods: Iterable[str] | None = None,
    reward_ids: Iterable[str] | None = None, transfer_ids: Iterable[str] | None = None,
) -> PaperTable:
    """Assemble ``table`` from the registry.

    ``methods`` fixes the columns (default: the methods of the env's reward artefacts, or the
    paper's five when there are none). ``reward_ids`` / ``transfer_ids`` restrict the runs used
    (``reproduce`` passes the runs it made); by default every run in the registry counts.
    """
    if table not in TABLES:
        raise BcirlError(f"--table: unknown table {table!r}; choose one of {', '.join(TABLES)}")
    env = TABLES[table]
    rewards = registry.find("reward", env=env)
    if reward_ids is not None:
        wanted = set(reward_ids)
        rewards = [m for m in rewards if m.id in wanted]
    transfers = registry.find("transfer", env=env)
    if transfer_ids is not None:
        wanted_t = set(transfer_ids)
        transfers = [m for m in transfers if m.id in wanted_t]
    cols = order_methods(methods) if methods is not None else (order_methods({m.method for m in rewards}) or list(PAPER_ORDER))

    by_parent: dict[tuple[str, str], list[ArtefactMeta]] = {}
    for t in transfers:
        if t.parent is None or t.config.get("mode", t.info.get("mode")) != "reward":
            continue
        dist = t.config.get("dist", t.info.get("dist"))
        by_parent.setdefault((t.parent, dist), []).append(t)

    cells: dict[tuple[str, str], Cell] = {}
    notes: list[str] = []
    episodes: set[int] = set()
    for method in cols:
        kept, dropped = _latest_per_seed(m for m in rewards if m.method == method)
        if dropped:
            notes.append(f"{METHOD_LABELS.get(method, method)}: {dropped} older reward run(s) of a seed already "
                         f"counted were left out (the latest run per seed counts)")
        budgets = sorted({r.config.get("total_steps") for r in kept if r.config.get("total_steps")})
        if len({r.config_hash for r in kept}) > 1:
            notes.append(f"{METHOD_LABELS.get(method, method)}: runs with different configs are mixed "
                         f"(reward-learning budgets {', '.join(f'{b:,}' for b in budgets)} env steps)")
        changed = _preset_changes(env, method, kept)
        if changed:
            notes.append(f"{METHOD_LABELS.get(method, method)}: not the preset config "
                         f"({', '.join(changed)})")
        for row in ROWS:
            cell = Cell(row=row, method=method, paper=PAPER.get(table, {}).get(row, {}).get(method),
                        na=row == "Train" and method in METHODS and not METHODS[method].has_train_row)
            for r in kept:
                if row == "Train":
                    value, source = r.metrics.get("train_distance"), r
                else:
                    runs = by_parent.get((r.id, ROW_DIST[row]), [])
                    if not runs:
                        continue
                    source = max(runs, key=lambda m: _num(m.id))
                    value = source.metrics.get("distance")
                    if source.metrics.get("episodes"):
                        episodes.add(int(source.metrics["episodes"]))  # type: ignore[arg-type]
                if value is None:
                    continue
                cell.values.append(float(value))
                cell.seeds.append(r.seed)
                cell.ids.append(source.id)
            cells[(row, method)] = cell
    if episodes:
        notes.append("evaluation episodes per transfer run: " + ", ".join(str(e) for e in sorted(episodes)))
    return PaperTable(table=table, env=env, methods=cols, cells=cells, notes=notes)


# -- rendering -----------------------------------------------------------------------------------
DIGITS = 3


def _f(x: float | None, digits: int = DIGITS) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _paper(x: float | None) -> str:
    return "NA" if x is None else f"{x:.2f}"


def cell_text(c: Cell, *, pm: str = "±") -> str:
    """``mean ± se`` (just the mean for one seed), ``NA`` or ``no runs``."""
    if c.na:
        return "NA"
    if c.n == 0:
        return "no runs"
    return _f(c.mean) + ("" if c.se is None else f" {pm} {_f(c.se)}")


def _label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


def _title(t: PaperTable) -> str:
    name = "Point mass" if t.env == "pointmass" else "Point mass with obstacle"
    return f"{name}: {t.metric}; mean ± s.e. over seeds, with the paper's value"


def rich_table(t: PaperTable) -> Table:
    table = Table(title=_title(t), show_lines=True)
    table.add_column("")
    for m in t.methods:
        table.add_column(_label(m), justify="right")
    for row in t.rows:
        cells = []
        for m in t.methods:
            c = t.cell(row, m)
            text = cell_text(c) if c.n == 0 else f"{cell_text(c)}  n={c.n}"
            cells.append(f"{text}\n[dim]paper {_paper(c.paper)}[/dim]")
        table.add_row(row, *cells)
    if t.notes:
        table.caption = "; ".join(t.notes)
    return table


def _markdown(t: PaperTable) -> str:
    lines = [f"**{_title(t)}**", "", "| | " + " | ".join(_label(m) for m in t.methods) + " |",
             "|---|" + "---|" * len(t.methods)]
    for row in t.rows:
        cells = []
        for m in t.methods:
            c = t.cell(row, m)
            extra = f"n={c.n}; " if c.n else ""
            cells.append(f"{cell_text(c)} ({extra}paper {_paper(c.paper)})")
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    lines += [""] + [f"- {n}" for n in t.notes]
    return "\n".join(lines).rstrip() + "\n"


def _latex(t: PaperTable) -> str:
    lines = [f"% {_title(t)}", "\\begin{tabular}{l" + "c" * len(t.methods) + "}", "\\toprule",
             " & " + " & ".join(_label(m) for m in t.methods) + " \\\\", "\\midrule"]
    for row in t.rows:
        cells = []
        for m in t.methods:
            c = t.cell(row, m)
            ours = cell_text(c) if c.n == 0 else f"${cell_text(c, pm=chr(92) + 'pm')}$"
            n = f" $n{{=}}{c.n}$" if c.n else ""
            cells.append(f"{ours}{n} ({_paper(c.paper)})")
        lines.append(f"{row} & " + " & ".join(cells) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}"] + [f"% {n}" for n in t.notes]
    return "\n".join(lines) + "\n"


def _csv(t: PaperTable) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["table", "row", "method", "mean", "se", "n", "paper", "seeds", "ids"])
    for row in t.rows:
        for m in t.methods:
            c = t.cell(row, m)
            w.writerow([t.table, row, m, "" if c.mean is None else repr(c.mean), "" if c.se is None else repr(c.se),
                        c.n, "" if c.paper is None else repr(c.paper),
                        " ".join(str(s) for s in c.seeds), " ".join(c.ids)])
    return buf.getvalue()


def render(t: PaperTable, fmt: str = "markdown", *, width: int = 160) -> str:
    """The table as text in ``fmt`` (rich: the rich table rendered without colour)."""
    if fmt == "rich":
        console = Console(file=io.StringIO(), width=width, color_system=None, highlight=False)
        console.print(rich_table(t))
        return console.file.getvalue()  # type: ignore[attr-defined]
    if fmt == "markdown":
        return _markdown(t)
    if fmt == "latex":
        return _latex(t)
    if fmt == "csv":
        return _csv(t)
    if fmt == "json":
        return json.dumps(t.as_dict(), indent=2) + "\n"
    raise BcirlError(f"--format: unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")


__all__ = ["FORMATS", "PAPER", "PAPER_ORDER", "ROWS", "TABLES", "Cell", "PaperTable", "build_table",
           "cell_text", "order_methods", "render", "rich_table"]

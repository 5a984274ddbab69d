"""A ``PaperTable`` as text, every format from the same values: a rich table, markdown, LaTeX, CSV
and JSON."""

from __future__ import annotations

import csv
import io
import json

from rich.console import Console
from rich.table import Table

from bcirl_cli.errors import BcirlError
from bcirl_cli.report.table_cells import Cell, PaperTable

FORMATS = ("rich", "markdown", "latex", "csv", "json")


def _f(x: float | None, digits: int) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _paper(c: Cell, digits: int = 2) -> str:
    """The paper's value; ``NA`` where the paper says so, ``not given`` where it has none."""
    if not c.paper_given:
        return "not given"
    return "NA" if c.paper is None else f"{c.paper:.{digits}f}"


def cell_text(c: Cell, *, pm: str = "±", digits: int = 3) -> str:
    """``mean ± se`` (just the mean for one seed), ``NA`` or ``no runs``."""
    if c.na:
        return "NA"
    if c.n == 0:
        return "no runs"
    return _f(c.mean, digits) + ("" if c.se is None else f" {pm} {_f(c.se, digits)}")


def _title(t: PaperTable) -> str:
    return f"{t.title or t.table}: {t.metric}; mean ± s.e. over seeds, with the paper's value"


def rich_table(t: PaperTable) -> Table:
    table = Table(title=_title(t), show_lines=True)
    table.add_column("")
    for m in t.methods:
        table.add_column(t.label(m), justify="right")
    for row in t.rows:
        cells = []
        for m in t.methods:
            c = t.cell(row, m)
            text = cell_text(c, digits=t.digits)
            text = text if c.n == 0 else f"{text}  n={c.n}"
            cells.append(f"{text}\n[dim]paper {_paper(c, t.paper_digits)}[/dim]")
        table.add_row(row, *cells)
    if t.notes:
        table.caption = "; ".join(t.notes)
    return table


def _markdown(t: PaperTable) -> str:
    lines = [
        f"**{_title(t)}**",
        "",
        "| | " + " | ".join(t.label(m) for m in t.methods) + " |",
        "|---|" + "---|" * len(t.methods),
    ]
    for row in t.rows:
        cells = []
        for m in t.methods:
            c = t.cell(row, m)
            extra = f"n={c.n}; " if c.n else ""
            cells.append(f"{cell_text(c, digits=t.digits)} ({extra}paper {_paper(c, t.paper_digits)})")
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    lines += [""] + [f"- {n}" for n in t.notes]
    return "\n".join(lines).rstrip() + "\n"


def _latex(t: PaperTable) -> str:
    lines = [
        f"% {_title(t)}",
        "\\begin{tabular}{l" + "c" * len(t.methods) + "}",
        "\\toprule",
        " & " + " & ".join(t.label(m) for m in t.methods) + " \\\\",
        "\\midrule",
    ]
    for row in t.rows:
        cells = []
        for m in t.methods:
            c = t.cell(row, m)
            ours = cell_text(c) if c.n == 0 else f"${cell_text(c, pm=chr(92) + 'pm', digits=t.digits)}$"
            n = f" $n{{=}}{c.n}$" if c.n else ""
            cells.append(f"{ours}{n} ({_paper(c, t.paper_digits)})")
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
            w.writerow(
                [
                    t.table,
                    row,
                    m,
                    "" if c.mean is None else repr(c.mean),
                    "" if c.se is None else repr(c.se),
                    c.n,
                    "" if c.paper is None else repr(c.paper),
                    " ".join(str(s) for s in c.seeds),
                    " ".join(c.ids),
                ]
            )
    return buf.getvalue()


def render(t: PaperTable, fmt: str = "markdown", *, width: int = 160) -> str:
    """The table as text in ``fmt`` (rich: the rich table rendered without colour)."""
    if fmt == "rich":
        buf = io.StringIO()
        console = Console(file=buf, width=width, color_system=None, highlight=False)
        console.print(rich_table(t))
        return buf.getvalue()
    if fmt == "markdown":
        return _markdown(t)
    if fmt == "latex":
        return _latex(t)
    if fmt == "csv":
        return _csv(t)
    if fmt == "json":
        return json.dumps(t.as_dict(), indent=2) + "\n"
    raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")

"""A paper table as a bar chart: one group per row, one bar per column (mean over seeds, +-1 s.e.),
the paper's value as a black bar across its bar (error bars are grey). Drawn from the same cells
``report --table`` prints."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from bcirl_cli.report.tables import PaperTable


def table_figure(t: PaperTable, out_dir: Path) -> list[Path]:
    rows, cols = list(t.rows), list(t.methods)
    fig = Figure(figsize=(min(12.0, 1.4 * len(rows) + 3.0), 4.2), dpi=150)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(1, len(cols))
    colours = [f"C{i % 10}" for i in range(len(cols))]
    paper_drawn = False
    for j, key in enumerate(cols):
        xs, means, errs = [], [], []
        for i, row in enumerate(rows):
            c = t.cell(row, key)
            x = i - 0.4 + width * (j + 0.5)
            if c.mean is not None:
                xs.append(x)
                means.append(c.mean)
                errs.append(c.se or 0.0)
            if c.paper_given and c.paper is not None:
                ax.plot(
                    [x - width / 2, x + width / 2],
                    [c.paper, c.paper],
                    color="black",
                    lw=2.5,
                    label=None if paper_drawn else "paper",
                    zorder=3,
                )
                paper_drawn = True
        n = max((t.cell(r, key).n for r in rows), default=0)
        ax.bar(
            xs,
            means,
            width=width * 0.95,
            yerr=errs,
            capsize=2,
            color=colours[j],
            ecolor="0.45",
            label=f"{t.label(key)} (n={n})",
        )
    ax.set_xticks(range(len(rows)), rows)
    metric = t.metric.split(" (")[0]
    ax.set_ylabel(metric)
    ax.set_title(f"{t.title or t.table}: mean over seeds, error bar = ±1 s.e.", fontsize=10)
    if "success" in t.metric:
        ax.set_ylim(0, 1.05)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"table-{t.table}.{ext}" for ext in ("png", "pdf")]
    for p in paths:
        fig.savefig(p)
    return paths

"""A point-mass table's figures: one panel (or line) per column, from the runs the table counts.

``report --figure NAME --table T`` draws, for every column of ``T`` that has runs:

* ``reward``: the column's learned reward (seed ``seed``'s run) as a heatmap, with the demos, the
  start regions and the goal (the paper's reward figures);
* ``rollouts``: deterministic rollouts of that seed's transferred policies (Eval (Train) on the
  train starts, Eval (Test) on the test starts) over the reward in grey;
* ``curves``: the learning curves of every column, mean over seeds with a +-1 s.e. band: reward
  learning (the policy trained alongside the reward) and the transfers to each distribution.

The runs are the table's cells' (``build_table``), so a figure shows what the table counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.figure import Figure

from bcirl_cli.envs import env_class
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.arena import (
    POINTMASS_ENVS,
    colormap,
    draw_arena,
    draw_demos,
    draw_rollouts,
    heatmap,
    policy_rollouts,
)
from bcirl_cli.report.figures import mean_band, save_figure
from bcirl_cli.report.names import TABLE_FIGURES
from bcirl_cli.report.tables import PaperTable, build_table
from bcirl_cli.runs.studies import table_def

PANEL = 3.3  # inches per arena panel
PANELS_PER_ROW = 2  # readable at a docs page's width
#: colours of the rollouts per distribution (the start regions' colours in ``figures._arena``)
DIST_CMAP = {"train": "Blues_r", "test": "Oranges_r"}


@dataclass
class ColumnRuns:
    """One column's runs, per seed: its reward and its transfer per distribution."""

    key: str
    label: str
    rewards: dict[int, str] = field(default_factory=dict)  # seed -> reward id
    transfers: dict[str, dict[int, str]] = field(default_factory=dict)  # dist -> seed -> transfer id
    values: dict[str, dict[int, float]] = field(default_factory=dict)  # dist -> seed -> the cell's value


def column_runs(registry: Registry, t: PaperTable) -> list[ColumnRuns]:
    """Each column's runs as the table counts them; columns without any run are left out."""
    tdef = table_def(t.table)
    out = []
    for key in t.methods:
        col = ColumnRuns(key, t.label(key))
        for row in tdef.rows:
            cell = t.cell(row.label, key)
            for seed, id_, value in zip(cell.seeds, cell.ids, cell.values):
                if seed is None:
                    continue
                meta = registry.get(id_)
                if meta.kind == "reward":
                    col.rewards.setdefault(seed, meta.id)
                elif meta.kind == "transfer":
                    col.transfers.setdefault(row.dist, {})[seed] = meta.id
                    col.values.setdefault(row.dist, {})[seed] = value
                    if meta.parent is not None:
                        col.rewards.setdefault(seed, meta.parent)
        if col.rewards or col.transfers:
            out.append(col)
    return out


def _table(registry: Registry, table: str) -> tuple[PaperTable, list[ColumnRuns]]:
    t = build_table(registry, table)
    if t.env not in POINTMASS_ENVS:
        raise BcirlError(
            f"table {table!r} is on {t.env!r}: its reward and rollouts figures need the 2-D point-mass "
            f"arena (use --figure table)",
            field="figure",
        )
    cols = column_runs(registry, t)
    if not cols:
        raise BcirlError(
            f"table {table!r} has no runs in this registry yet (bcirl reproduce --table {table})", field="table"
        )
    return t, cols


def _grid(n: int, *, width: float = PANEL, height: float = PANEL) -> tuple[Figure, list]:
    ncols = min(n, PANELS_PER_ROW)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(width * ncols, height * nrows + 0.6))
    return fig, [fig.add_subplot(nrows, ncols, i + 1) for i in range(n)]


def _legend_below(fig: Figure, axes: list, ncol: int) -> None:
    """One legend for the figure, below the panels, so it covers no data."""
    seen: dict[str, Artist] = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    if seen:
        fig.legend(
            list(seen.values()),
            list(seen.keys()),
            loc="upper center",
            bbox_to_anchor=(0.5, 0.0),
            ncol=min(ncol, len(seen)),
            fontsize=8,
            frameon=False,
        )


def _seed_of(col: ColumnRuns, seed: int) -> int | None:
    """``seed`` if the column has it; else None (the panel says so: no other seed is picked)."""
    return seed if seed in col.rewards else None


def reward_panels(registry: Registry, table: str, out_dir: Path, *, seed: int = 0) -> list[Path]:
    t, cols = _table(registry, table)
    fig, axes = _grid(len(cols), width=PANEL + 0.9, height=PANEL + 0.3)  # + the colour bar
    for ax, col in zip(axes, cols):
        s = _seed_of(col, seed)
        if s is None:
            ax.text(0.5, 0.5, f"no seed-{seed} run", transform=ax.transAxes, ha="center")
            ax.set_title(col.label, fontsize=9)
            continue
        meta = registry.get(col.rewards[s])
        heatmap(ax, fig, registry, meta)
        draw_demos(ax, meta, ms=2.5, lw=1.0)
        draw_arena(ax, meta)
        ax.set_title(f"{col.label}\n{meta.id}", fontsize=9)
    _legend_below(fig, axes, 5)
    fig.suptitle(f"{t.title}: learned reward r(s') of each method, seed {seed} (colour scale per panel)", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, out_dir, f"reward-{table}")


def rollout_panels(registry: Registry, table: str, out_dir: Path, *, seed: int = 0, episodes: int = 24) -> list[Path]:
    from bcirl_cli.registry.policy_store import load_policy

    t, cols = _table(registry, table)
    fig, axes = _grid(len(cols), height=PANEL + 0.4)  # + a two-line title
    for ax, col in zip(axes, cols):
        s = _seed_of(col, seed)
        if s is not None:
            heatmap(ax, fig, registry, registry.get(col.rewards[s]), alpha=0.45, cmap="Greys", colorbar=False)
        parts = []
        for dist, cmap in DIST_CMAP.items():
            tid = col.transfers.get(dist, {}).get(seed)
            if tid is None:
                parts.append(f"{dist}: no run")
                continue
            meta = registry.get(tid)
            paths = policy_rollouts(load_policy(registry, tid), meta.env, dist, episodes=episodes, seed=seed)
            draw_rollouts(ax, paths, cmap)
            ax.plot([], [], color=colormap(cmap)(0.3), lw=2, label=f"new policy, {dist} starts")
            parts.append(f"{dist} {col.values[dist][seed]:.3f}")
        draw_arena(ax, _any_meta(registry, col), starts=False)
        ax.set_title(f"{col.label}\nfinal distance: {', '.join(parts)}", fontsize=8.5)
    _legend_below(fig, axes, 3)
    fig.suptitle(
        f"{t.title}: policies trained from scratch on each frozen reward (seed {seed})\n"
        f"{episodes} deterministic episodes per start set, early steps darker; "
        f"grey: the reward (darker = higher)",
        fontsize=10,
    )
    fig.tight_layout()
    return save_figure(fig, out_dir, f"rollouts-{table}")


def _any_meta(registry: Registry, col: ColumnRuns):
    """One of the column's runs (the arena needs its env); a column has at least one."""
    return registry.get([*col.rewards.values(), *(i for d in col.transfers.values() for i in d.values())][0])


def curve_panels(registry: Registry, table: str, out_dir: Path) -> list[Path]:
    t, cols = _table(registry, table)
    tdef = table_def(table)
    panels = [("reward learning: its own policy on train", None)] + [
        (f"transfer: new policy on {r.dist} starts", r.dist) for r in tdef.rows if not r.learning
    ]
    fig = Figure(figsize=(4.3 * len(panels), 4.3))
    axes = [fig.add_subplot(1, len(panels), 1)]
    axes += [fig.add_subplot(1, len(panels), i + 1, sharey=axes[0]) for i in range(1, len(panels))]
    for j, col in enumerate(cols):
        colour, seeds, modelled = f"C{j % 10}", [], False
        for ax, (_, dist) in zip(axes, panels):
            ids = list(col.rewards.values()) if dist is None else list(col.transfers.get(dist, {}).values())
            metas = [registry.get(i) for i in ids]
            if dist is None and metas and all(m.info.get("env_steps") == 0 for m in metas):
                modelled = True  # BC-IRL (MPC) plans on the env's model: its curve has no env-step axis
                seeds.append("-")
                continue
            curves = [m.curve for m in metas if any(p.get("distance") is not None for p in m.curve)]
            band = mean_band(curves, "distance")
            seeds.append(str(len(curves)))
            if band is None:
                continue
            steps, mean, se = band
            ax.plot(steps / 1e6, mean, "-", color=colour, lw=1.5)
            if len(curves) > 1:
                ax.fill_between(steps / 1e6, np.maximum(mean - se, 1e-4), mean + se, color=colour, alpha=0.2)
        note = " (reward learning takes no env steps: not drawn)" if modelled else ""
        axes[0].plot([], [], "-", color=colour, lw=1.5, label=f"{col.label}: seeds {' / '.join(seeds)}{note}")
    for ax, (title, _) in zip(axes, panels):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("env steps (millions)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
        if not ax.lines:
            ax.text(0.5, 0.5, "no curves recorded", transform=ax.transAxes, ha="center")
    axes[0].set_ylabel("final distance to the goal (log scale)")
    _legend_below(fig, axes, 2)
    fig.suptitle(
        f"{t.title}: learning curves, mean over seeds (per panel), band = ±1 s.e. (lower is better)", fontsize=11
    )
    fig.tight_layout()
    return save_figure(fig, out_dir, f"curves-{table}")


def probe_panels(registry: Registry, table: str, out_dir: Path) -> list[Path]:
    """Does each learner's reward train a new policy while it is learnt: per reward-learning run of
    the table (columns that share one are drawn once), the policy learnt alongside the reward
    (left) and the reward probe's new policy (right, ``rl/probe.py``), mean over seeds +- 1 s.e.,
    against the env steps each learner took (a population's steps divided by its size)."""
    t, tdef = build_table(registry, table), table_def(table)
    columns = {
        c.key: c for c in tdef.columns or tdef.method_columns(list(dict.fromkeys(k.split("/")[0] for k in t.methods)))
    }
    learners: dict[tuple[str, str], tuple[str, set[str]]] = {}  # (method, variant) -> (label, reward ids)
    for key in t.methods:
        col = columns[key]
        for row in t.rows:
            for id_ in t.cell(row, key).ids:
                if id_ is None:
                    continue
                meta = registry.get(id_)
                rid = meta.id if meta.kind == "reward" else meta.parent
                if rid is not None and registry.get(rid).kind == "reward":
                    label = col.label.replace(" (Reward)", "").replace(" (Policy)", "").replace(", pybullet", "")
                    learners.setdefault((col.method, col.variant), (label, set()))[1].add(rid)
    if not learners:
        raise BcirlError(
            f"table {table!r} has no reward-learning runs in this registry yet (bcirl reproduce --table {table})",
            field="table",
        )
    metric = env_class(t.env).metric_name
    key = "success" if metric == "success rate" else "distance"
    fig = Figure(figsize=(11, 4.6))
    axes = [fig.add_subplot(1, 2, 1)]
    axes.append(fig.add_subplot(1, 2, 2, sharey=axes[0]))
    for j, (label, ids) in enumerate(learners.values()):
        metas = [registry.get(i) for i in sorted(ids)]
        colour, counts = f"C{j % 10}", []
        for ax, k in zip(axes, (key, f"probe_{key}")):
            curves = [
                [{**pt, "step": pt["step"] / m.config.get("population", 1)} for pt in m.curve]
                for m in metas
                if any(pt.get(k) is not None for pt in m.curve)
            ]
            counts.append(len(curves))
            band = mean_band(curves, k)
            if band is None:
                continue
            steps, mean, se = band
            ax.plot(steps / 1e6, mean, "-" if k == key else "--", marker="o", ms=3, color=colour, lw=1.5)
            if len(curves) > 1:
                ax.fill_between(steps / 1e6, mean - se, mean + se, color=colour, alpha=0.2)
        axes[0].plot([], [], "-", color=colour, lw=1.5, label=f"{label}: seeds {counts[0]} / probed {counts[1]}")
    titles = (
        "the policy learnt alongside the reward (train)",
        "probe: a new policy trained on the reward so far (train)",
    )
    for ax, title in zip(axes, titles):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("reward learning: env steps per learner (millions)")
        ax.grid(alpha=0.3)
        if not ax.lines:
            ax.text(0.5, 0.5, "no curves recorded", transform=ax.transAxes, ha="center")
    if key == "distance" and t.env in POINTMASS_ENVS + ("trifinger",):
        axes[0].set_yscale("log")
    axes[0].set_ylabel(metric)
    _legend_below(fig, axes, 2)
    fig.suptitle(
        f"{t.title}: does the reward train a new policy while it is learnt? Mean over seeds, band = ±1 s.e.",
        fontsize=11,
    )
    fig.tight_layout()
    return save_figure(fig, out_dir, f"probes-{table}")


def table_figure(name: str, *, registry: Registry, table: str, out_dir: Path) -> list[Path]:
    """Figure ``name`` of ``table``'s columns, PNG and PDF in ``out_dir``."""
    if name == "probes":
        return probe_panels(registry, table, out_dir)
    if name == "reward":
        return reward_panels(registry, table, out_dir)
    if name == "rollouts":
        return rollout_panels(registry, table, out_dir)
    if name == "curves":
        return curve_panels(registry, table, out_dir)
    raise BcirlError(
        f"figure {name!r} is not drawn per table; with --table choose one of table, {', '.join(TABLE_FIGURES)}",
        field="figure",
    )

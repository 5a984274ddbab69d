"""The paper's tables, from the registry (their rows and columns: ``studies.py``).

* a ``Train`` row: the policy trained during reward learning, on the train distribution (the
  reward artefact's own metric), unless the column says its Train cell is a transfer too;
* every other row: a transfer run on that row's distribution in the column's mode (``reward``:
  a new policy trained from scratch on the frozen reward; ``policy``: the reward-learning policy
  zero-shot), evaluated on the column's backend.

A cell is the mean +- standard error over seeds, where each seed contributes one value (that
run's mean over its evaluation episodes); when a seed has several runs the most recent one
counts. A cell without runs stays empty ("no runs"), never zero. The assembled numbers
(:class:`PaperTable`, ``report/table_cells.py``) are rendered to every format from the same values
(``report/table_text.py``); this module builds them.
"""

from __future__ import annotations

import json
from typing import Any, Iterable

from bcirl_cli.config import OBSERVING_KEYS
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import METHODS
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import ArtefactMeta, config_hash
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.table_cells import METHOD_LABELS, ROWS, Cell, PaperTable
from bcirl_cli.report.table_text import FORMATS, cell_text, render, rich_table
from bcirl_cli.runs.studies import PAPER_ORDER, TABLE_DEFS, Column, Row, TableDef, table_def, variant_config
from bcirl_cli.runs.variants import describe, identify
from bcirl_cli.util import config_changes

#: the transfer distribution of each evaluation row of the point-mass tables
ROW_DIST = {r.label: r.dist for r in TABLE_DEFS["pointmass"].rows if not r.learning}
#: table name -> env the table is about
TABLES = {name: t.env for name, t in TABLE_DEFS.items()}
#: PAPER[table][row][column] = the paper's value (None where the paper says NA)
PAPER: dict[str, dict[str, dict[str, float | None]]] = {
    name: {r.label: {c: v for (row, c), v in t.paper.items() if row == r.label} for r in t.rows}
    for name, t in TABLE_DEFS.items()
}


# -- assembly ------------------------------------------------------------------------------------
def _latest_per_seed(metas: Iterable[ArtefactMeta], prefer: str | None = None) -> tuple[list[ArtefactMeta], int]:
    """One artefact per seed (the most recently registered, but one with config hash ``prefer``
    before any other), in seed order; and how many were dropped."""
    by_seed: dict[int | None, ArtefactMeta] = {}
    count = 0
    for m in metas:  # registry order: oldest first
        count += 1
        held = by_seed.get(m.seed)
        if held is None or m.config_hash == prefer or held.config_hash != prefer:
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
            if key not in OBSERVING_KEYS:  # a probe observes a run; it never makes it a variant
                changed.setdefault(key, set()).add(json.dumps(value))
    shown = [f"{k}={' | '.join(sorted(v))}" for k, v in sorted(changed.items())[:limit]]
    return shown + ([f"and {len(changed) - limit} more"] if len(changed) > limit else [])


#: a study's cell counts a run of its variant whatever its budget (a scaled reproduction); said in a note
_BUDGETS = frozenset({"total_steps", "iterations"})


def _is_variant(config: dict[str, Any], want: dict[str, Any]) -> bool:
    return not set(config_changes(want, config)) - _BUDGETS


def _num(id_: str) -> int:
    return int("".join(c for c in id_ if c.isdigit()) or 0)


def order_methods(methods: Iterable[str]) -> list[str]:
    """The paper's column order; methods it does not have go last, alphabetically."""
    ms = set(methods)
    return [m for m in PAPER_ORDER if m in ms] + sorted(ms - set(PAPER_ORDER))


def _learning_runs(registry: Registry, env: str) -> list[ArtefactMeta]:
    """Reward artefacts and pure-imitation policies (BC) of ``env``, oldest first."""
    return sorted(registry.find("reward", env=env) + registry.find("policy", env=env), key=lambda m: m.created_at)


def _transfer_key(t: ArtefactMeta) -> tuple[str | None, Any, Any, Any]:  # (parent, dist, mode, eval backend)
    cfg = t.config
    mode = cfg.get("mode", t.info.get("mode"))
    return t.parent, cfg.get("dist", t.info.get("dist")), mode, cfg.get("eval_backend", "torch")


def build_table(
    registry: Registry,
    table: str,
    *,
    methods: Iterable[str] | None = None,
    reward_ids: Iterable[str] | None = None,
    transfer_ids: Iterable[str] | None = None,
) -> PaperTable:
    """Assemble ``table`` from the registry.

    ``methods`` fixes the columns: a per-method table's (default: the methods of the env's reward
    artefacts, or the paper's when there are none), or a fixed table's columns of those methods.
    ``reward_ids`` / ``transfer_ids`` restrict the runs used (``reproduce`` passes the runs it
    made); by default every run in the registry counts.
    """
    tdef = table_def(table)
    env = tdef.env
    learned = _learning_runs(registry, env)
    if reward_ids is not None:
        wanted = set(reward_ids)
        learned = [m for m in learned if m.id in wanted]
    transfers = registry.find("transfer", env=env)
    if transfer_ids is not None:
        wanted_t = set(transfer_ids)
        transfers = [m for m in transfers if m.id in wanted_t]
    if tdef.columns is not None:
        cols = tdef.method_columns(list(methods) if methods is not None else tdef.methods)
    else:
        found = {m.method for m in learned if m.kind == "reward"}
        names = order_methods(methods) if methods is not None else (order_methods(found) or list(tdef.default_methods))
        cols = tdef.method_columns(names)

    by_key: dict[tuple[str | None, Any, Any, Any], list[ArtefactMeta]] = {}
    for t in transfers:
        if t.parent is not None:
            by_key.setdefault(_transfer_key(t), []).append(t)

    cells: dict[tuple[str, str], Cell] = {}
    notes: list[str] = list(tdef.notes)
    study_budgets: set[tuple[int | None, int | None]] = set()  # (a counted run's budget, its variant's)
    episodes: set[int] = set()
    for method in dict.fromkeys(c.method for c in cols):
        label = METHOD_LABELS.get(method, method)
        # the method's own column counts none of the runs its variant columns count
        taken = {c.variant for c in cols if c.method == method and c.variant}
        named = {m.id: identify(env, method, m.config) for m in learned if m.method == method} if taken else {}
        try:  # a seed's run of the preset itself counts before its runs of a study's grid
            base_hash = config_hash(preset(env, method))
        except BcirlError:
            base_hash = None
        candidates = [m for m in learned if m.method == method and named.get(m.id) not in taken]
        kept, dropped = _latest_per_seed(candidates, prefer=base_hash)
        if dropped and not tdef.variants:  # in a study the runs of a seed are different variants
            counted = {m.id for m in kept}
            notes.append(
                f"{label}: {dropped} older reward run(s) of a seed already counted were left out "
                f"({', '.join(m.id for m in candidates if m.id not in counted)}): per seed the table "
                f"counts one run, the latest of the preset config, else the latest"
            )
        budgets = sorted({r.config["total_steps"] for r in kept if r.config.get("total_steps")})
        if len({r.config_hash for r in kept}) > 1 and not tdef.variants:
            notes.append(
                f"{label}: runs with different configs are mixed "
                f"(reward-learning budgets {', '.join(f'{b:,}' for b in budgets)} env steps)"
            )
        changed = [] if tdef.variants else _preset_changes(env, method, kept)
        if changed:
            notes.append(f"{label}: not the preset config ({', '.join(changed)})")
        for col in (c for c in cols if c.method == method):
            if col.variant:
                notes.append(f"{col.label}: variant {describe(env, method, col.variant)}")
            for row in tdef.rows:
                runs_here = kept
                if col.variant:  # a named variant's column: its runs, at any budget
                    runs_here = _latest_per_seed(m for m in learned if named.get(m.id) == col.variant)[0]
                elif tdef.variants:  # a study's cell: only runs of its variant (the preset's, if none)
                    want = variant_config(env, method, row, col).model_dump(mode="json")
                    runs_here = _latest_per_seed(
                        m for m in learned if m.method == method and _is_variant(m.config, want)
                    )[0]
                    study_budgets.update((r.config.get("total_steps"), want.get("total_steps")) for r in runs_here)
                from_learning = row.learning and not col.train_by_transfer
                given = (row.label, col.key) in tdef.paper
                cell = Cell(
                    row=row.label,
                    method=col.key,
                    paper=tdef.paper[(row.label, col.key)] if given else None,
                    paper_given=given,
                    na=from_learning and method in METHODS and not METHODS[method].has_train_row,
                )
                for r in runs_here:
                    if from_learning:
                        value, source = r.metrics.get(tdef.learn_metric), r
                    else:
                        runs = by_key.get((r.id, row.dist, col.mode, col.eval_backend), [])
                        if not runs:
                            continue
                        source = max(runs, key=lambda m: _num(m.id))
                        value = source.metrics.get(tdef.transfer_metric)
                        n_episodes = source.metrics.get("episodes")
                        if n_episodes:
                            episodes.add(int(n_episodes))
                    if value is None:
                        continue
                    cell.values.append(float(value))
                    cell.seeds.append(r.seed)
                    cell.ids.append(source.id)
                cells[(row.label, col.key)] = cell
    off_budget = sorted({b for b, want in study_budgets if b != want and b is not None})
    if off_budget:
        notes.append(
            "reward-learning budgets other than the preset's: " + ", ".join(f"{b:,}" for b in off_budget) + " env steps"
        )
    if episodes:
        notes.append("evaluation episodes per transfer run: " + ", ".join(str(e) for e in sorted(episodes)))
    return PaperTable(
        table=table,
        env=env,
        methods=[c.key for c in cols],
        cells=cells,
        rows=tuple(r.label for r in tdef.rows),
        metric=tdef.metric,
        notes=notes,
        labels={c.key: c.label for c in cols},
        title=tdef.title,
        digits=tdef.digits,
        paper_digits=tdef.paper_digits,
    )


__all__ = [
    "FORMATS",
    "PAPER",
    "PAPER_ORDER",
    "ROWS",
    "TABLES",
    "Cell",
    "Column",
    "PaperTable",
    "Row",
    "TableDef",
    "build_table",
    "cell_text",
    "order_methods",
    "render",
    "rich_table",
    "table_def",
]

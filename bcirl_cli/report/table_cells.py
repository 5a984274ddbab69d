"""An assembled paper table's values: a ``Cell`` per (row, column), one value per seed with their
mean and standard error, and the ``PaperTable`` that holds them (``report/tables.py`` builds one
from the registry; ``report/table_text.py`` renders it)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from bcirl_cli.methods import METHODS
from bcirl_cli.runs.studies import TABLE_DEFS

#: the point-mass tables' rows
ROWS = tuple(r.label for r in TABLE_DEFS["pointmass"].rows)
METHOD_LABELS = {name: spec.label for name, spec in METHODS.items()}


@dataclass
class Cell:
    """One (row, column) entry: a value per seed and their mean and standard error."""

    row: str
    method: str  # the column's key (the method's name in the point-mass tables)
    values: list[float] = field(default_factory=list)  # one per seed, in seed order
    seeds: list[int | None] = field(default_factory=list)
    ids: list[str] = field(default_factory=list)  # the artefact each value comes from
    paper: float | None = None
    na: bool = False  # the method has no value for this row by design (exact MaxEnt's Train)
    paper_given: bool = True  # False: the paper reports no value for this cell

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
        return {
            "row": self.row,
            "method": self.method,
            "mean": self.mean,
            "se": self.se,
            "n": self.n,
            "na": self.na,
            "paper": self.paper,
            "paper_given": self.paper_given,
            "values": self.values,
            "seeds": self.seeds,
            "ids": self.ids,
        }


@dataclass
class PaperTable:
    table: str
    env: str
    methods: list[str]  # the column keys, in order
    cells: dict[tuple[str, str], Cell]
    rows: tuple[str, ...] = ROWS
    metric: str = "final distance to the goal (Euclidean norm; lower is better)"
    notes: list[str] = field(default_factory=list)
    labels: dict[str, str] = field(default_factory=dict)  # column key -> header
    title: str = ""
    digits: int = 3
    paper_digits: int = 2

    def cell(self, row: str, method: str) -> Cell:
        return self.cells[(row, method)]

    def label(self, key: str) -> str:
        return self.labels.get(key) or METHOD_LABELS.get(key, key)

    def as_dict(self) -> dict[str, Any]:
        return {
            "table": self.table,
            "env": self.env,
            "metric": self.metric,
            "rows": list(self.rows),
            "methods": self.methods,
            "labels": {m: self.label(m) for m in self.methods},
            "notes": self.notes,
            "cells": [self.cells[(r, m)].as_dict() for r in self.rows for m in self.methods],
        }

"""The bounds of every config setting beyond its own (``config.py``): true/false is never a number,
inf/nan never a value, and every count has a stated ceiling, past which a run would exhaust
memory or never end (docs/reliability.md). Checked when a config is validated, so before any run."""

from __future__ import annotations

import math
from typing import Any, get_args

#: the stated ceilings of every count a config holds (docs/reliability.md): past them a run would
#: exhaust memory or never end, so they are refused before anything starts. Named fields first,
#: then by the field name's ending, then ``MAX_COUNT``.
CEILINGS: dict[str, int] = {
    "num_envs": 100_000,
    "population": 1_024,
    "inner_updates": 1_000,
    "grid": 4_096,
    "epochs": 10_000,
}
CEILING_BY_ENDING: dict[str, int] = {"episodes": 100_000, "batch": 1_000_000, "steps": 10**10}
MAX_COUNT = 10**9
#: a network's hidden layers: at most this many, each at most this wide
MAX_LAYERS, MAX_WIDTH = 16, 65_536


def ceiling(name: str) -> int:
    """The largest value the integer setting ``name`` takes."""
    if name in CEILINGS:
        return CEILINGS[name]
    return next((v for end, v in CEILING_BY_ENDING.items() if name.endswith(end)), MAX_COUNT)


def plain_value(v: Any, name: str, annotation: Any) -> Any:
    """``v`` for the setting ``name`` (of type ``annotation``), or a ValueError saying what is wrong."""
    takes_bool = annotation is bool or bool in get_args(annotation)
    for x in v if isinstance(v, (list, tuple)) else [v]:
        if isinstance(x, bool) and not takes_bool:  # pydantic's lax mode would read true as 1
            raise ValueError(f"must be a number, not {str(x).lower()}")
        if isinstance(x, float) and not math.isfinite(x):
            raise ValueError("must be a finite number")
    if isinstance(v, int) and not isinstance(v, bool) and v > ceiling(name):
        raise ValueError(f"must be at most {ceiling(name):,}")
    if isinstance(v, (list, tuple)) and "hidden" in name:
        if len(v) > MAX_LAYERS or any(not isinstance(x, int) or not 1 <= x <= MAX_WIDTH for x in v):
            raise ValueError(f"must list at most {MAX_LAYERS} layer widths, each 1 .. {MAX_WIDTH:,}")
    return v

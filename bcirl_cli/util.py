"""Small helpers more than one layer needs; this module imports nothing of the package."""

from __future__ import annotations

import hashlib
from datetime import datetime, timezone
from functools import lru_cache
from pathlib import Path
from typing import Any


def sha256_file(path: Path | str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def utc_now() -> str:
    """ISO-8601, UTC, to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


@lru_cache(maxsize=1)
def package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("bcirl")
    except PackageNotFoundError:  # running from a source tree without an install
        return "0.0.0+source"


#: the data the package ships, by name -> the repository folder that holds it. pyproject.toml maps
#: each folder into the wheel as ``bcirl_cli/data/NAME``; a checkout (or an editable install) reads
#: the folder itself, so git keeps one copy.
SHIPPED_DATA = {"demos": "demos", "study": "rewards/study"}


def shipped_data(name: str) -> Path:
    """The folder of shipped data ``name`` (``demos``, ``study``), wherever the package is installed."""
    package = Path(__file__).resolve().parent
    installed = package / "data" / name
    return installed if installed.is_dir() else package.parent / SHIPPED_DATA[name]


#: an env name ``gym:ID[kwargs]`` names a gymnasium env (``envs/gym_env.py``); any other, one of the
#: package's own tasks. Here, not in ``envs/``, so that the CLI and the presets read it without
#: importing an env.
GYM_PREFIX = "gym:"


def is_gym(name: object) -> bool:
    """Whether ``name`` names a gymnasium env (``gym:ID``, with or without kwargs)."""
    return isinstance(name, str) and name.startswith(GYM_PREFIX)


def config_changes(base: dict[str, Any], other: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """The dotted settings where the JSON config ``other`` differs from ``base``, with other's
    values (a setting ``other`` lacks, e.g. from an older version, shows as None)."""
    out: dict[str, Any] = {}
    for key in sorted(set(base) | set(other)):
        a, b = base.get(key), other.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out.update(config_changes(a, b, f"{prefix}{key}."))
        elif a != b:
            out[f"{prefix}{key}"] = b
    return out

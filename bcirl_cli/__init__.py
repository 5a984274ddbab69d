"""bcirl: learn reward functions from demonstrations that generalise (BC-IRL and baselines)."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("bcirl")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0+source"

from bcirl_cli import envs as _envs  # noqa: E402,F401  (registers the gymnasium ids)


def __getattr__(name: str):  # lazy: keep `import bcirl_cli` light
    if name in {"load_reward", "LearnedRewardWrapper"}:
        from bcirl_cli import api

        return getattr(api, name)
    raise AttributeError(name)

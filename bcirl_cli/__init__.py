"""bcirl: learn reward functions from demonstrations that generalise (BC-IRL and baselines).

Importing the package is light (no torch, no gymnasium): the CLI answers ``--help`` at once. The
gymnasium ids (``bcirl/PointMass-v0``, ...) are registered when gymnasium is imported, before or
after this package.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys

from bcirl_cli.util import package_version

__version__ = package_version()

#: gymnasium id -> CLI env name (the classes load on first make)
GYM_IDS = {
    "bcirl/PointMass-v0": "pointmass",
    "bcirl/PointMassObstacle-v0": "pointmass-obstacle",
    "bcirl/FetchReach-v0": "fetch",
    "bcirl/TriFingerReach-v0": "trifinger",
}


def register_gym_ids() -> None:
    import gymnasium as gym

    for gym_id, name in GYM_IDS.items():
        if gym_id not in gym.registry:
            gym.register(
                id=gym_id,
                entry_point="bcirl_cli.envs:make_single",
                vector_entry_point="bcirl_cli.envs:make_vector",
                kwargs={"env": name},
            )


class _RegisterWhenGymnasiumLoads(importlib.abc.MetaPathFinder):
    """Registers the ids right after ``import gymnasium`` runs, once, then leaves sys.meta_path."""

    def find_spec(self, name, path=None, target=None):  # noqa: ANN001 - the finder protocol
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            exec_module = spec.loader.exec_module

            def exec_then_register(module):  # noqa: ANN001
                exec_module(module)
                register_gym_ids()

            spec.loader.exec_module = exec_then_register
        return spec


if "gymnasium" in sys.modules:
    register_gym_ids()
else:
    sys.meta_path.insert(0, _RegisterWhenGymnasiumLoads())


def __getattr__(name: str):  # lazy: keep `import bcirl_cli` light
    if name in {"load_reward", "LearnedRewardWrapper"}:
        from bcirl_cli import api

        return getattr(api, name)
    raise AttributeError(name)

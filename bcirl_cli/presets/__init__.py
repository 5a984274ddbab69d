"""The paper's hyperparameters (its appendix tables) as named presets, one module per task.

A preset is the config a run uses when the user changes nothing. Every choice the paper does not
make is a named field of the config with its reason beside it; docs/methods.md lists them all and
the task pages say what each was measured to do.
"""

from __future__ import annotations

from bcirl_cli.config import _Config
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import fetch, pointmass, trifinger
from bcirl_cli.util import is_gym

#: env -> method (or "expert", "transfer") -> config
PRESETS: dict[str, dict[str, _Config]] = {
    "pointmass": pointmass.POINTMASS,
    "pointmass-obstacle": pointmass.OBSTACLE,
    "fetch": fetch.PRESETS,
    "trifinger": trifinger.PRESETS,
}


def preset(env: str, method: str) -> _Config:
    """The paper's config for (env, method); a clear error when there is none."""
    if is_gym(env):  # a user's gymnasium env: the generic presets
        from bcirl_cli.presets.gym import gym_preset

        return gym_preset(env, method)
    try:
        return PRESETS[env][method]
    except KeyError:
        have = ", ".join(sorted(PRESETS.get(env, {}))) or "none"
        raise BcirlError(f"env {env!r} has no preset for method {method!r} (have: {have})") from None

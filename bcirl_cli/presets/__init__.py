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


#: The reward probe (``rl/probe.py``) every reward learner that trains a policy takes, per task:
#: a new policy trained on the reward so far every ``probe_every`` outer iterations (about a third
#: of the run, so the last probe sees the final reward), for ``probe_steps`` env steps. Each budget
#: keeps the probes under a quarter of a run's wall time (docs/benchmarks.md); exact MaxEnt and
#: BC-IRL (MPC) take no env steps to learn, so a probe would cost more than their run: off there.
PROBES: dict[str, dict[str, int]] = {
    "pointmass": {"probe_every": 1302, "probe_steps": 500_000},  # 3906 iterations of 1,280 steps
    "pointmass-obstacle": {"probe_every": 781, "probe_steps": 1_000_000},  # 2343 of 6,400
    "fetch": {"probe_every": 121, "probe_steps": 200_000},  # 243 of 4,100: two probes
    "trifinger": {"probe_every": 3125, "probe_steps": 50_000},  # 12,500 of 40: half a transfer each
}
PROBED_METHODS = ("bcirl", "airl", "gail", "gcl", "firl")


def preset(env: str, method: str) -> _Config:
    """The paper's config for (env, method), with the task's reward probe; a clear error when
    there is none."""
    if is_gym(env):  # a user's gymnasium env: the generic presets
        from bcirl_cli.presets.gym import gym_preset

        return gym_preset(env, method)
    try:
        cfg = PRESETS[env][method]
    except KeyError:
        have = ", ".join(sorted(PRESETS.get(env, {}))) or "none"
        raise BcirlError(f"env {env!r} has no preset for method {method!r} (have: {have})") from None
    return cfg.model_copy(update=PROBES[env]) if method in PROBED_METHODS else cfg

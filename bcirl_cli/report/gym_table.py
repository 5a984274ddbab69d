"""The table of a ``gym:ID`` env: one column per method, a Train row and a row per distribution.

No paper table exists for a user's env, so its table is built from what is asked for
(``reproduce --env gym:ID --transfer-kwargs g=15``) or found (``report --table gym:ID``) and
registered under the env's name for this process; cells are mean episode returns.
"""

from __future__ import annotations

from typing import Iterable

from bcirl_cli.runs.studies import TABLE_DEFS, Row, TableDef

METRIC = "mean episode return of the env's own reward (higher is better)"


def gym_table(env: str, dists: Iterable[str]) -> TableDef:
    rows = (
        Row("Train", "train", learning=True),
        Row("Eval (train)", "train"),
        *(Row(f"Eval ({d})", d) for d in dict.fromkeys(dists) if d != "train"),
    )
    return TableDef(
        name=env,
        env=env,
        title=env,
        metric=METRIC,
        learn_metric="train_distance",
        transfer_metric="distance",
        rows=rows,
        default_methods=("bcirl", "airl"),
        digits=1,
    )


def register_gym_table(env: str, dists: Iterable[str]) -> str:
    """Make ``env``'s table known to ``table_def`` (and so to reproduce and report); its name."""
    TABLE_DEFS[env] = gym_table(env, dists)
    return env


def plan_gym_table(env: str, transfer_kwargs: Iterable[str]) -> str:
    """Check and register the table ``reproduce --env`` fills: every distribution is made once here,
    so a kwarg the env rejects fails before any run."""
    from bcirl_cli.envs import env_class
    from bcirl_cli.envs.gym_env import GymEnv, is_gym_name, kwargs_label, parse_kwargs
    from bcirl_cli.errors import BcirlError

    if not is_gym_name(env):
        raise BcirlError(f"is for gym:ID envs, not {env!r}; the paper's tasks use --table", field="env")
    dists = [kwargs_label(parse_kwargs([k], field="transfer_kwargs")) for k in transfer_kwargs]
    cls = env_class(env)
    assert issubclass(cls, GymEnv)  # a gym:ID name (checked above)
    for d in dists:
        cls.check_dist(d)
    return register_gym_table(env, dists)


def register_from_registry(registry, env: str) -> str:
    """``env``'s table with a row for every distribution its registered transfers ran on."""
    dists = sorted({t.config.get("dist", "train") for t in registry.find("transfer", env=env)})
    return register_gym_table(env, dists)

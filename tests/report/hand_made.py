"""Hand-made registries for the table and claim tests: artefacts with chosen metrics, no training."""

from __future__ import annotations

from typing import Any

from bcirl_cli.envs import env_class
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.transfer_plan import transfer_config

#: one PPO update of each env's transfer preset (the budget only enters the config hash here)
STEPS = {"pointmass": 1280, "fetch": 4100, "trifinger": 40}


def add_learned(
    reg: Registry,
    *,
    env: str,
    method: str,
    seed: int,
    metrics: dict[str, Any],
    cfg: Any = None,
    curve: list[dict[str, Any]] | None = None,
) -> str:
    """A reward (or, for BC, a policy) artefact of ``method`` with these metrics (and curve); the
    preset by default."""
    kind = "policy" if method == "bc" else "reward"
    extra = {} if kind == "policy" else {"reward": RewardNet(RewardSpec(obs_dim=env_class(env).obs_dim))}
    return reg.register(
        kind,
        env=env,
        method=method,
        config=cfg if cfg is not None else preset(env, method),
        seed=seed,
        metrics=metrics,
        curve=curve or (),
        **extra,
    ).id


def add_transfer(
    reg: Registry,
    *,
    env: str,
    parent: str,
    seed: int,
    dist: str,
    metrics: dict[str, Any],
    mode: str = "reward",
    eval_backend: str = "torch",
    method: str = "ppo",
) -> str:
    """A transfer of ``parent`` to ``dist`` with these metrics (100 episodes)."""
    cfg = transfer_config(env, mode=mode, dist=dist, steps=STEPS[env], eval_backend=eval_backend)
    return reg.register(
        "transfer",
        env=env,
        method=method,
        config=cfg,
        seed=seed,
        parent=parent,
        metrics={**metrics, "episodes": 100},
        info={"mode": mode, "dist": dist},
    ).id

"""What each printed metric measures, in a line a newcomer can check a number against: its name,
what it is, which way is better and the env's success threshold. ``learn-reward``, ``transfer``
and ``rewards show`` print these under their metrics; counts print as integers."""

from __future__ import annotations

from typing import Any

#: metrics that count things: printed as integers
COUNTS = frozenset({"episodes", "env_steps", "id", "seed"})


def value_text(key: str, v: Any, *, digits: int = 4) -> str:
    """A metric's value as printed: a count as an integer, a number to ``digits`` decimals."""
    if v is None:
        return "-"
    if isinstance(v, float) and (key in COUNTS or key.endswith("_steps")) and v.is_integer():
        return f"{int(v):,}"
    if isinstance(v, int) and not isinstance(v, bool):
        return f"{v:,}" if key in COUNTS or key.endswith("_steps") else str(v)
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def _task(env_id: str) -> tuple[str, str]:
    """(what the distance is, the success rule) of an env, from its class."""
    from bcirl_cli.envs import env_class

    cls = env_class(env_id)
    if cls.metric_name == "episode return":
        return "the episode return (higher is better)", "no success criterion: success is 0"
    unit = " m" if env_id.startswith(("fetch", "trifinger")) else ""  # the reach tasks' distances are metres
    return (
        f"the distance to the goal at the episode's last step{' (m)' if unit else ''}, lower is better",
        f"the fraction of episodes ending within {cls.success_threshold:g}{unit} of the goal",
    )


def explanations(
    env_id: str, metrics: dict[str, Any], *, dist: str = "train", episodes: int | None = None
) -> list[str]:
    """One line per metric in ``metrics`` (in its order): name, what it measures, its threshold."""
    distance, success = _task(env_id)
    over = (
        f"the {episodes} deterministic {dist}-distribution evaluation episodes" if episodes else f"the {dist} episodes"
    )
    words = {
        "train_distance": f"{distance}; mean over {over} after training",
        "distance": f"{distance}; mean over {over} of the final policy",
        "train_distance_se": "its standard error over those episodes (0 when they all end alike: one start, say)",
        "distance_se": "its standard error over those episodes (0 when they all end alike: one start, say)",
        "train_success": f"{success} (the success threshold), over those episodes",
        "success_rate": f"{success} (the success threshold), over those episodes",
        "bc_loss": "behaviour-cloning loss of the trained policy on the demos (mean squared action error)",
        "loss": "the method's own objective at its last step (lower is better; not comparable across methods)",
        "log_partition": "log Z of the reward before it was normalised (the offset removed)",
        "episodes": "evaluation episodes the metrics are taken over",
        "env_steps": "env steps of PPO training in this run",
    }
    return [f"{k}: {words[k]}" for k in metrics if k in words]


def say(console: Any, env_id: str, metrics: dict[str, Any], **where: Any) -> None:
    """The explanations, a line each, on ``console`` (an unknown env: none)."""
    from bcirl_cli.errors import BcirlError

    try:
        lines = explanations(env_id, metrics, **where)
    except BcirlError:
        return
    for line in lines:
        console.print(line, highlight=False, soft_wrap=True, markup=False)

"""Figures from the registry (matplotlib, Agg; each written as PNG and PDF).

* ``reward``: a point-mass reward as a heatmap over the arena [-1.5, 1.5]^2, with the demos it was
  learned from (when the demos file is still there), the start regions, the goal and, on the
  obstacle task, the obstacle (paper Fig. 1 / 2);
* ``rollouts``: deterministic rollouts of a policy (a transfer run's, or with a reward id alone the
  policy trained during reward learning, on the train and test starts) over the reward, early steps
  darker;
* ``curves``: learning curves (metric vs env steps), the mean over seeds with a +-1 s.e. band:
  reward learning of the reward's seeds (same env, method and config), with the reward probe's new
  policies where the run has them (dashed), and their transfer runs;
* ``frames``: a few pybullet camera frames of one deterministic episode of a reach-task policy
  (a transfer run's, or the one trained during reward learning).

Figures are built on ``matplotlib.figure.Figure`` directly (no pyplot global state).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.arena import draw_arena, draw_demos, draw_rollouts, heatmap, policy_rollouts, require_pointmass
from bcirl_cli.report.names import FIGURES

DPI = 120


def save_figure(fig: Figure, out_dir: Path, stem: str) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "pdf"):
        p = out_dir / f"{stem}.{ext}"
        fig.savefig(p, dpi=DPI, bbox_inches="tight")
        paths.append(p)
    return paths


def reward_figure(registry: Registry, reward_id: str, out_dir: Path) -> list[Path]:
    meta = registry.get(reward_id)
    if meta.kind != "reward":
        raise BcirlError(f"{reward_id} is a {meta.kind}, not a reward", field="reward")
    require_pointmass(meta, "reward")
    fig = Figure(figsize=(5.6, 5))
    ax = fig.add_subplot()
    heatmap(ax, fig, registry, meta)
    draw_demos(ax, meta)
    draw_arena(ax, meta)
    ax.set_title(f"{meta.id}: {meta.method} reward on {meta.env} (seed {meta.seed})")
    ax.legend(loc="lower left", fontsize=7, framealpha=0.8)
    return save_figure(fig, out_dir, f"reward-{meta.id}")


def rollouts_figure(
    registry: Registry,
    reward_id: str | None,
    out_dir: Path,
    *,
    transfer_id: str | None = None,
    episodes: int = 24,
    seed: int = 0,
) -> list[Path]:
    from bcirl_cli.registry.policy_store import load_policy

    if transfer_id is not None:
        t = registry.get(transfer_id)
        if t.kind != "transfer":
            raise BcirlError(f"{transfer_id} is a {t.kind}, not a transfer run", field="transfer")
        require_pointmass(t, "rollouts")
        agent = load_policy(registry, transfer_id)
        panels = [(t.info.get("dist") or t.config.get("dist") or "train", f"{t.id} ({t.info.get('mode', '?')} mode)")]
        meta, background = t, (registry.get(t.parent) if t.parent else None)
        stem = f"rollouts-{t.id}"
    else:
        if reward_id is None:
            raise BcirlError("rollouts needs a reward id or a transfer id", field="figure")
        meta = registry.get(reward_id)
        if meta.kind != "reward":
            raise BcirlError(f"{reward_id} is a {meta.kind}, not a reward", field="reward")
        require_pointmass(meta, "rollouts")
        agent = load_policy(registry, reward_id)
        panels = [(d, f"{meta.id}'s policy") for d in env_class(meta.env).distributions]
        background, stem = meta, f"rollouts-{meta.id}"
    fig = Figure(figsize=(5.2 * len(panels), 5))
    for i, (dist, what) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1)
        if background is not None and background.kind == "reward":
            heatmap(ax, fig, registry, background, alpha=0.45, cmap="Greys", colorbar=False)
        paths = policy_rollouts(agent, meta.env, dist, episodes=episodes, seed=seed)
        draw_rollouts(ax, paths, "Blues_r")
        draw_arena(ax, meta, starts=False)
        final = np.linalg.norm(paths[:, -1], axis=1).mean()
        ax.set_title(f"{what} on {dist}: final distance {final:.3f}", fontsize=9)
    return save_figure(fig, out_dir, stem)


def mean_band(curves: list[list[dict[str, Any]]], key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Curves interpolated onto the first one's steps: (steps, mean, se)."""
    series = []
    for c in curves:
        pts = [(p["step"], p[key]) for p in c if p.get(key) is not None and p.get("step") is not None]
        if pts:
            series.append(np.array(pts, dtype=float))
    if not series:
        return None
    steps = np.unique(np.concatenate([s[:, 0] for s in series]))
    vals = np.stack([np.interp(steps, s[:, 0], s[:, 1]) for s in series])
    se = vals.std(axis=0, ddof=1) / math.sqrt(len(series)) if len(series) > 1 else np.zeros(len(steps))
    return steps, vals.mean(axis=0), se


def _plot_group(
    ax: Any, curves: list[list[dict[str, Any]]], key: str, label: str, *, style: str = "-o", colour: str | None = None
) -> bool:
    band = mean_band(curves, key)
    if band is None:
        return False
    steps, mean, se = band
    n = sum(any(p.get(key) is not None for p in c) for c in curves)
    (line,) = ax.plot(steps, mean, style, ms=3, color=colour, label=f"{label} (n={n})")
    if len(curves) > 1:
        ax.fill_between(steps, mean - se, mean + se, color=line.get_color(), alpha=0.25)
    return True


def curves_figure(
    registry: Registry, reward_id: str | None, out_dir: Path, *, transfer_id: str | None = None
) -> list[Path]:
    chosen = None
    if transfer_id is not None:
        chosen = registry.get(transfer_id)
        if chosen.kind != "transfer":
            raise BcirlError(f"{transfer_id} is a {chosen.kind}, not a transfer run", field="transfer")
        reward_id = reward_id or chosen.parent
    if reward_id is None:
        if chosen is None:
            raise BcirlError("curves needs a reward id or a transfer id", field="figure")
        siblings: list[ArtefactMeta] = []
        meta = chosen
    else:
        meta = registry.get(reward_id)
        if meta.kind != "reward":
            raise BcirlError(f"{reward_id} is a {meta.kind}, not a reward", field="reward")
        siblings = registry.find("reward", env=meta.env, method=meta.method, config_hash=meta.config_hash)
    ids = {s.id for s in siblings}
    transfers = [t for t in registry.find("transfer", env=meta.env) if t.parent in ids]
    if chosen is not None:
        transfers = [
            t
            for t in registry.find("transfer", env=chosen.env, config_hash=chosen.config_hash)
            if t.parent == chosen.parent or t.parent in ids or t.id == chosen.id
        ]
    groups: dict[tuple[str, str, str], list[list[dict[str, Any]]]] = {}
    for t in transfers:
        group = (
            str(t.config.get("mode", t.info.get("mode"))),
            str(t.config.get("dist", t.info.get("dist"))),
            t.config_hash,
        )
        groups.setdefault(group, []).append(t.curve)
    metric = env_class(meta.env).metric_name
    key = "success" if metric == "success rate" else "distance"
    fig = Figure(figsize=(11, 4.2))
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    if siblings and not _plot_group(
        ax1, [s.curve for s in siblings], key, f"{meta.method}'s own policy on train", colour="C0"
    ):
        ax1.text(0.5, 0.5, "no curve recorded", transform=ax1.transAxes, ha="center")
    if siblings:  # the reward probe (rl/probe.py): a new policy trained on the reward as it was then
        _plot_group(
            ax1,
            [s.curve for s in siblings],
            f"probe_{key}",
            "probe: a new policy on the reward so far",
            style="--s",
            colour="C3",
        )
    elif not siblings:
        ax1.text(0.5, 0.5, "no reward runs", transform=ax1.transAxes, ha="center")
    ax1.set_title(f"reward learning ({meta.method}, {len(siblings)} seed(s))", fontsize=10)
    drawn = False
    for (mode, dist, _), curves in sorted(groups.items()):
        drawn |= _plot_group(ax2, curves, key, f"{mode} on {dist}")
    if not drawn:
        ax2.text(0.5, 0.5, "no transfer runs yet", transform=ax2.transAxes, ha="center")
    ax2.set_title("transfer (new policy / fine-tuning, frozen reward)", fontsize=10)
    for ax in (ax1, ax2):
        ax.set_xlabel("env steps")
        ax.set_ylabel(metric)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # below the axes: inside, it covered the curves
            ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.suptitle(f"{meta.env}: mean over seeds, band = ±1 s.e.", fontsize=11)
    return save_figure(fig, out_dir, f"curves-{transfer_id or reward_id}")


def frames_figure(
    registry: Registry,
    reward_id: str | None,
    out_dir: Path,
    *,
    transfer_id: str | None = None,
    dist: str = "train",
    count: int = 5,
    seed: int = 0,
) -> list[Path]:
    """``count`` frames, evenly spaced over one episode, rendered by pybullet's camera."""
    from bcirl_cli.registry.policy_store import load_policy

    source = transfer_id or reward_id
    if source is None:
        raise BcirlError("frames needs a reward id or a transfer id", field="figure")
    meta = registry.get(source)
    cls = env_class(meta.env)
    if "pybullet" not in cls.backends:
        raise BcirlError(f"frames: env {meta.env!r} has no pybullet camera (reach tasks only)", field="figure")
    agent = load_policy(registry, source)
    dist = meta.info.get("dist") or dist
    env = make_env(meta.env, num_envs=1, dist=dist, seed=seed, backend="pybullet")
    render = getattr(env, "render_rgb", None)  # the reach tasks' pybullet camera
    if render is None:
        raise BcirlError(f"frames: env {meta.env!r} has no pybullet camera (reach tasks only)", field="figure")
    obs = env.reset_torch(seed)
    shots = {0, *np.linspace(0, env.horizon, count).round().astype(int).tolist()}
    frames: list[tuple[int, np.ndarray]] = [(0, render())]
    t = 0
    while True:
        step = env.step_torch(agent.act(obs, deterministic=True))
        obs, t = step.obs, t + 1
        if t in shots:
            frames.append((t, render()))
        if step.done:
            break
    env.close()
    fig = Figure(figsize=(2.6 * len(frames), 2.8))
    for k, (step_no, img) in enumerate(frames):
        ax = fig.add_subplot(1, len(frames), k + 1)
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(f"step {step_no}", fontsize=9)
    fig.suptitle(
        f"{source} on {meta.env} ({dist}), final distance {float(step.info['distance'][0]):.3f} m", fontsize=10
    )
    return save_figure(fig, out_dir, f"frames-{source}")


def make_figure(
    name: str,
    *,
    registry: Registry,
    reward_id: str | None,
    transfer_id: str | None = None,
    out_dir: Path = Path("figures"),
) -> list[Path]:
    """Write figure ``name`` as PNG and PDF into ``out_dir``; returns the paths."""
    if name == "reward":
        if reward_id is None:
            if transfer_id is None:
                raise BcirlError("reward needs a reward id", field="figure")
            reward_id = registry.get(transfer_id).parent
            if reward_id is None:
                raise BcirlError(f"transfer {transfer_id} used a hand-engineered reward; there is nothing to draw")
        return reward_figure(registry, reward_id, out_dir)
    if name == "rollouts":
        return rollouts_figure(registry, reward_id, out_dir, transfer_id=transfer_id)
    if name == "curves":
        return curves_figure(registry, reward_id, out_dir, transfer_id=transfer_id)
    if name == "frames":
        return frames_figure(registry, reward_id, out_dir, transfer_id=transfer_id)
    raise BcirlError(f"unknown figure {name!r}; choose one of {', '.join(FIGURES)}", field="figure")

"""The point-mass arena drawn on a matplotlib axis: the obstacle, the start regions, the goal, a
learned reward as a heatmap, the demos it was learned from, and a policy's rollouts (the pieces
of ``report/figures.py``'s reward and rollouts figures)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from bcirl_cli.envs import env_class, make_env
from bcirl_cli.envs.pointmass import ARENA, OBSTACLE_ANGLE, OBSTACLE_CENTRE, OBSTACLE_SIZE
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry

POINTMASS_ENVS = ("pointmass", "pointmass-obstacle")
GRID = 151  # heatmap resolution per axis


def obstacle_corners() -> np.ndarray:
    """The obstacle rectangle's 4 corners (4, 2), from the env's constants."""
    (cx, cy), (length, thick), a = OBSTACLE_CENTRE, OBSTACLE_SIZE, OBSTACLE_ANGLE
    along = np.array([math.cos(a), math.sin(a)])
    across = np.array([-math.sin(a), math.cos(a)])
    c = np.array([cx, cy])
    return np.stack(
        [c + sx * length / 2 * along + sy * thick / 2 * across for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )


def require_pointmass(meta: ArtefactMeta, figure: str) -> None:
    if meta.env not in POINTMASS_ENVS:
        raise BcirlError(
            f"figure {figure!r} draws the 2-D point-mass arena; {meta.id} is for {meta.env!r} (use --figure curves)"
        )


def reward_grid(registry: Registry, reward_id: str, n: int = GRID) -> tuple[np.ndarray, np.ndarray]:
    """(xs, values (n, n)) of the reward on an n x n grid over the arena; values[i, j] at (xs[j], xs[i])."""
    net = registry.load_reward(reward_id)
    xs = np.linspace(-ARENA, ARENA, n)
    gx, gy = np.meshgrid(xs, xs)
    pts = torch.tensor(np.stack([gx.ravel(), gy.ravel()], axis=1), dtype=torch.float32)
    with torch.no_grad():
        values = net(pts).reshape(n, n).numpy()
    return xs, values


def demo_file(meta: ArtefactMeta) -> Path | None:
    """The artefact's demos file: the path it recorded, else the env's default file (a shipped
    run's recorded path is another machine's) if its sha256 is the one recorded."""
    from bcirl_cli.runs.collect import default_demos
    from bcirl_cli.util import sha256_file

    if meta.demos and Path(meta.demos).is_file():
        return Path(meta.demos)
    fallback = default_demos(meta.env)
    if meta.demos_sha256 and fallback.is_file() and sha256_file(fallback) == meta.demos_sha256:
        return fallback
    return None


def demo_paths(meta: ArtefactMeta) -> list[np.ndarray]:
    """The demos' state sequences (T+1, 2), if the artefact's demos file is found and reads."""
    path = demo_file(meta)
    if path is None:
        return []
    from bcirl_cli.demos.hdf5 import read_demos

    try:
        ds = read_demos(path, env=meta.env)
    except BcirlError:
        return []
    return [np.concatenate([ep.observations.numpy(), ep.next_observations[-1:].numpy()]) for ep in ds.episodes]


def draw_demos(ax: Any, meta: ArtefactMeta, *, ms: float = 3, lw: float = 1.2) -> None:
    """The demos of ``meta``'s run as white paths over a heatmap (labelled once, for a legend)."""
    for k, path in enumerate(demo_paths(meta)):
        ax.plot(
            path[:, 0],
            path[:, 1],
            "-o",
            color="white",
            mec="black",
            ms=ms,
            lw=lw,
            zorder=3,
            label="demos" if k == 0 else None,
        )


def draw_arena(ax: Any, meta: ArtefactMeta, *, starts: bool = True) -> None:
    cls = env_class(meta.env)
    if meta.env == "pointmass-obstacle":
        ax.add_patch(
            Polygon(
                obstacle_corners(), closed=True, facecolor="0.15", edgecolor="white", lw=1.0, zorder=4, label="obstacle"
            )
        )
    if starts:
        for dist, style in (("train", "-"), ("test", "--")):
            angles = getattr(cls, "start_angles", {}).get(dist, ())
            noise = getattr(cls, "start_noise", {}).get(dist, 0.0)
            for k, deg in enumerate(angles):
                th = np.linspace(math.radians(deg) - noise, math.radians(deg) + noise, 20)
                ax.plot(
                    np.cos(th),
                    np.sin(th),
                    style,
                    color="red" if dist == "train" else "orange",
                    lw=4,
                    zorder=5,
                    label=f"{dist} starts" if k == 0 else None,
                )
    ax.plot([0], [0], marker="*", ms=14, color="gold", mec="black", zorder=6, ls="", label="goal")
    ax.set_xlim(-ARENA, ARENA)
    ax.set_ylim(-ARENA, ARENA)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def heatmap(
    ax: Any,
    fig: Figure,
    registry: Registry,
    meta: ArtefactMeta,
    *,
    alpha: float = 1.0,
    cmap: str = "viridis",
    colorbar: bool = True,
) -> None:
    _, values = reward_grid(registry, meta.id)
    im = ax.imshow(
        values,
        origin="lower",
        extent=(-ARENA, ARENA, -ARENA, ARENA),
        cmap=cmap,
        alpha=alpha,
        interpolation="bilinear",
        zorder=0,
    )
    if colorbar:
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="learned reward r(s')")


def policy_rollouts(agent: Any, env_id: str, dist: str, *, episodes: int, seed: int) -> np.ndarray:
    """Deterministic rollouts: positions (episodes, T+1, 2)."""
    env = make_env(env_id, num_envs=episodes, dist=dist, seed=seed)
    obs = env.reset_torch(seed)
    states = [obs]
    while True:
        step = env.step_torch(agent.act(obs, deterministic=True))
        obs = step.obs
        states.append(obs)
        if step.done:
            break
    return torch.stack(states, dim=1).numpy()


def draw_rollouts(ax: Any, paths: np.ndarray, cmap: str) -> None:
    T = paths.shape[1] - 1
    t = np.linspace(0.0, 0.75, T)  # 0 = darkest (first step); stop short of white
    for p in paths:
        segs = np.stack([p[:-1], p[1:]], axis=1)
        ax.add_collection(LineCollection(list(segs), colors=[colormap(cmap)(x) for x in t], lw=1.5, zorder=3))
        ax.plot(p[0, 0], p[0, 1], "o", color=colormap(cmap)(0.0), ms=3, zorder=3)


def colormap(name: str) -> Callable[[float], Any]:
    from matplotlib import colormaps

    return colormaps[name]

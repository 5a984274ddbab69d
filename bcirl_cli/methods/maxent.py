"""Exact MaxEnt IRL over the state marginal (the form the authors' release uses on point mass).

The expert's states are modelled as p_psi(s) = exp r_psi(s) / Z(psi), and the reward is fitted by
maximum likelihood on the demo states s'. On a 2-D arena Z need not be estimated from policy
samples (as GCL does): it is a sum over a fixed grid of cell centres times the cell area, exact up
to the grid's resolution. So no policy is trained and the env is never stepped.
"""

from __future__ import annotations

import math
from typing import Callable

import torch

from bcirl_cli.config import MaxEntConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.envs.pointmass import ARENA, inside_obstacle
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.rl.loop import Progress, run_loop
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.probe import Probe
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds

Box = tuple[tuple[float, float], ...]  # (low, high) per state dimension

#: envs whose state space is a bounded 2-D box this method can grid. Kept here rather than on the
#: env classes: it is a property only this method needs.
GRID_BOXES: dict[str, Box] = {
    "pointmass": ((-ARENA, ARENA), (-ARENA, ARENA)),
    "pointmass-obstacle": ((-ARENA, ARENA), (-ARENA, ARENA)),
}

#: per env, a predicate (N, 2) -> (N,) bool marking states the agent can never occupy
_UNREACHABLE: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {"pointmass-obstacle": inside_obstacle}


def grid_unsupported(env_id: str, obs_dim: int | None = None) -> str | None:
    """Why exact MaxEnt cannot grid ``env_id``'s state space, or None when it can."""
    box = GRID_BOXES.get(env_id)
    if box is not None and (obs_dim is None or obs_dim == len(box)):
        return None
    dims = f"{obs_dim}-D observations" if obs_dim is not None else "no grid box"
    return (
        f"maxent needs a state space it can grid: env {env_id!r} has {dims}, and exact MaxEnt sums its "
        f"partition function over a 2-D grid; it works on {', '.join(GRID_BOXES)} (use gcl for the sampled "
        f"MaxEnt variant)"
    )


def grid_box(env_id: str, obs_dim: int | None = None) -> Box:
    reason = grid_unsupported(env_id, obs_dim)
    if reason is not None:
        raise BcirlError(reason, field="method")
    return GRID_BOXES[env_id]


def grid_states(env_id: str, n: int) -> tuple[torch.Tensor, float]:
    """Centres of the n x n cells over ``env_id``'s state box that Z sums over, and the cell area.

    Cells whose centre the agent can never occupy (inside the obstacle) are dropped. p_psi is a
    density over the states the expert *could* visit: counting unreachable cells in Z would make
    the model put mass where no demo can ever lie, so the likelihood would spend its gradient
    pushing the reward down inside the wall instead of shaping it where the agent moves.
    """
    box = grid_box(env_id)
    axes = [lo + (torch.arange(n, dtype=torch.float32) + 0.5) * (hi - lo) / n for lo, hi in box]
    pts = torch.cartesian_prod(*axes)
    unreachable = _UNREACHABLE.get(env_id)
    if unreachable is not None:
        pts = pts[~unreachable(pts)]
    area = math.prod((hi - lo) / n for lo, hi in box)
    return pts, area


#: grid points per forward/backward pass: a chunk's activations (4096 x 128 floats) stay in cache,
#: which makes a step on the preset's 96,100-point grid ~2x faster than one batched pass
_CHUNK = 4096


def log_partition(
    reward: RewardNet, grid: torch.Tensor, log_area: float, *, grad: bool = False
) -> tuple[torch.Tensor, list[torch.Tensor] | None]:
    """log Z = logsumexp_grid r + log(cell area), and (if ``grad``) d log Z / d psi.

    Chunks combine exactly: d log Z = sum_c softmax_c(log Z_c) d log Z_c, and psi is small (a few
    hundred numbers), so keeping one gradient per chunk costs nothing.
    """
    params = list(reward.parameters())
    parts, grads = [], []
    for chunk in grid.split(_CHUNK):
        with torch.set_grad_enabled(grad):
            part = torch.logsumexp(reward(chunk), dim=0)
        if grad:
            grads.append(torch.cat([g.reshape(-1) for g in torch.autograd.grad(part, params)]))
        parts.append(part.detach())
    lse = torch.stack(parts)
    log_z = torch.logsumexp(lse, dim=0) + log_area
    if not grad:
        return log_z, None
    flat = torch.softmax(lse, dim=0) @ torch.stack(grads)
    return log_z, [g.view_as(p) for g, p in zip(flat.split([p.numel() for p in params]), params)]


def _step(
    reward: RewardNet, opt: torch.optim.Optimizer, demo_states: torch.Tensor, grid: torch.Tensor, log_area: float
) -> tuple[float, float]:
    """One Adam step on the negative log-likelihood log Z - mean r(s'); returns (loss, log Z)."""
    log_z, dlog_z = log_partition(reward, grid, log_area, grad=True)
    assert dlog_z is not None  # asked for (grad=True)
    opt.zero_grad(set_to_none=True)
    demo_reward = reward(demo_states).mean()
    (-demo_reward).backward()
    for p, g in zip(reward.parameters(), dlog_z):
        assert p.grad is not None  # set by the backward pass above
        p.grad += g
    opt.step()
    return float(log_z - demo_reward.detach()), float(log_z)


def learn_maxent(
    *,
    env: BatchedEnv,
    eval_env: BatchedEnv,
    demos: Demos,
    cfg: MaxEntConfig,
    seeds: Seeds,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    probe: Probe | None = None,
) -> MethodResult:
    """Adam on the exact negative log-likelihood; ``eval_env`` is unused (no policy).

    The reward returned is log p_psi (offset pinned so that log Z = 0 on the grid);
    ``metrics["log_partition"]`` is the log Z the trained network had before that.
    """
    grid_box(env.env_id, env.obs_dim)
    demos.check_env(env)
    grid, area = grid_states(env.env_id, cfg.grid)  # built once: the same tensor every step
    log_area = math.log(area)
    seeds.seed_reward_init()
    reward = RewardNet(RewardSpec(obs_dim=env.obs_dim, hidden=cfg.reward_hidden))
    opt = torch.optim.Adam(reward.parameters(), lr=cfg.reward_lr)
    gen = seeds.generator()
    states = demos.next_obs

    def iteration(it: int) -> dict[str, float]:
        idx = torch.randperm(len(demos), generator=gen)[: cfg.reward_batch]
        loss, log_z = _step(reward, opt, states[idx], grid, log_area)
        return {"loss": loss, "log_partition": log_z}

    loop = run_loop(
        iterations=cfg.iterations,
        step=iteration,
        parts=dict(reward=reward, opt=opt, generator=gen),
        seeds=seeds,
        eval_every=cfg.eval_every,
        curve_stats=("loss", "log_partition"),
        progress=progress,
        checkpoint=checkpoint,
        probe=None if probe is None else probe.on(env, reward),
    )

    with torch.no_grad():
        # The loss cannot see a constant offset of r, and Adam's normalised steps on its ~0
        # gradient let the offset drift (by tens over a run). Pin it: the returned reward is the
        # log-density itself (log Z = 0), so exported rewards are comparable across runs.
        log_z, _ = log_partition(reward, grid, log_area)
        out = reward.net[-1]
        assert isinstance(out, torch.nn.Linear)  # the reward's output layer
        out.bias.sub_(log_z)
        loss = log_partition(reward, grid, log_area)[0] - reward(states).mean()  # on every demo state
    metrics: dict[str, float | None] = {
        "train_distance": None,
        "loss": float(loss),
        "log_partition": float(log_z),
    }  # the offset removed
    return MethodResult(reward=reward, agent=None, curve=loop.curve, metrics=metrics, env_steps=0)

"""Scripted experts for the reach tasks, computed from the torch kinematic models.

They are deterministic functions of the observation (plus the env's fixed goal for TriFinger),
batched over envs, and work on either backend since they only read the observation. They serve
as a calibration of the tasks (every distribution must be solvable within the horizon at the
chosen action scale) and as a reference for the learned experts.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from bcirl_cli.envs.fetch import JOINT_STEP, FetchReachEnv
from bcirl_cli.envs.trifinger import TARGET_STEP, TriFingerReachEnv


def dls_step(jac: torch.Tensor, err: torch.Tensor, damping: float) -> torch.Tensor:
    """Damped least squares: dq = J^T (J J^T + damping^2 I)^-1 err, batched. jac (N, 3, d), err (N, 3)."""
    jjt = jac @ jac.transpose(1, 2)
    jjt = jjt + damping**2 * torch.eye(jac.shape[1], dtype=jac.dtype)
    return (jac.transpose(1, 2) @ torch.linalg.solve(jjt, err[:, :, None])).squeeze(-1)


def fetch_expert(
    env: FetchReachEnv, obs: torch.Tensor, *, max_ee_step: float = 0.12, damping: float = 0.05
) -> torch.Tensor:
    """Action (N, 7) in [-1, 1]: a Cartesian step toward the goal, mapped to joints by DLS IK.

    The desired end-effector displacement is the error to the goal capped at ``max_ee_step``
    metres; the joint step dq solves it by damped least squares on the model's Jacobian, and the
    whole dq is scaled down (direction kept) if any joint would exceed the action bound. Joints
    the step would push past a URDF limit are dropped from the Jacobian and the rest re-solve the
    step (without this, goals above the shoulder stall with the shoulder lift at its limit).
    """
    q, ee, goal = obs[:, env.Q], obs[:, env.EE], obs[:, env.GOAL]
    q = q.double()
    _, jac = env.chain.jacobian(q)
    err = (goal - ee).double()
    norm = err.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    dx = err * (max_ee_step / norm).clamp(max=1.0)
    lo, hi = env.chain.lower.double(), env.chain.upper.double()
    free = torch.ones_like(q, dtype=torch.bool)
    for _ in range(3):
        dq = dls_step(jac * free[:, None, :], dx, damping) / JOINT_STEP
        dq = dq / dq.abs().amax(dim=-1, keepdim=True).clamp(min=1.0)
        target = q + dq * JOINT_STEP
        blocked = ((target > hi) & (dq > 0)) | ((target < lo) & (dq < 0))
        if not (blocked & free).any():
            break
        free = free & ~blocked
    return dq.to(obs.dtype)


def trifinger_ik(env: TriFingerReachEnv, q: torch.Tensor, *, iters: int = 10, damping: float = 0.01) -> torch.Tensor:
    """Joint angles (N, 9) that put every fingertip on its goal: DLS iterations on the model."""
    q = q.double().clone()
    goals = env.goal.double().view(3, 3)
    for _ in range(iters):
        for f, chain in enumerate(env.chains):
            cols = slice(3 * f, 3 * f + 3)
            tip, jac = chain.jacobian(q[:, cols])
            q[:, cols] = chain.clamp(q[:, cols] + dls_step(jac, goals[f] - tip, damping))
    return q


def trifinger_expert(env: TriFingerReachEnv, obs: torch.Tensor) -> torch.Tensor:
    """Action (N, 9) in [-1, 1]: move the position targets toward the IK solution (at most one
    ``TARGET_STEP`` per joint per step, spread evenly over the steps left in the episode)."""
    q = obs[:, :9]
    goal_q = trifinger_ik(env, q)
    steps_left = max(1, env.horizon - env.t)
    a = (goal_q - q.double()) / (TARGET_STEP * steps_left)
    return a.clamp(-1.0, 1.0).to(obs.dtype)


def expert_for(env) -> Callable[[torch.Tensor], torch.Tensor]:
    """The scripted expert policy obs -> action for an env instance."""
    if isinstance(env, FetchReachEnv):
        return lambda obs: fetch_expert(env, obs)
    if isinstance(env, TriFingerReachEnv):
        return lambda obs: trifinger_expert(env, obs)
    raise TypeError(f"no scripted expert for {type(env).__name__}")


@torch.no_grad()
def run_expert(env, *, seed: int = 0) -> torch.Tensor:
    """Roll the scripted expert for one episode in every env copy; the final distance (N,)."""
    policy = expert_for(env)
    obs = env.reset_torch(seed)
    while True:
        res = env.step_torch(policy(obs))
        obs = res.obs
        if res.done:
            return res.info["distance"]

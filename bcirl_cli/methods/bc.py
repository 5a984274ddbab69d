"""Behaviour cloning: regress the policy mean onto demo actions; no reward, no env steps.

It minimises the very BC loss BC-IRL uses as its outer objective (``methods.bcirl.bc_loss``), but
directly on the policy parameters, which makes it the reference for how well a policy of this
architecture can match the demos at all, and for how little that says about unseen starts.
"""

from __future__ import annotations

import torch

from bcirl_cli.config import BCConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.methods.bcirl import bc_loss
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.loop import Progress, run_loop
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds


def learn_bc(
    *,
    env: BatchedEnv,
    eval_env: BatchedEnv,
    demos: Demos,
    cfg: BCConfig,
    seeds: Seeds,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
) -> MethodResult:
    """Adam on the actor's flat parameters; ``env`` only fixes the shapes (see ``rl.resume`` for ``checkpoint``).

    Only the mean enters the loss, so the log-std keeps its initial value (Adam leaves a
    parameter whose gradient is always zero where it is).
    """
    demos.check_env(env)
    agent = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=cfg.ppo, seed=seeds.policy_init)
    params = agent.actor_params  # a leaf: torch's Adam updates it in place, it stays a leaf
    opt = torch.optim.Adam([params], lr=cfg.lr)
    gen = seeds.generator()

    def iteration(it: int) -> dict[str, float]:
        idx = torch.randperm(len(demos), generator=gen)[: cfg.batch]  # all of them if fewer
        loss = bc_loss(agent, params, demos.obs[idx], demos.actions[idx], clip_aware=cfg.clip_aware)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return {"bc_loss": float(loss.detach())}

    loop = run_loop(
        iterations=cfg.iterations,
        step=iteration,
        parts=dict(agent=agent, opt=opt, generator=gen, eval_env=eval_env),
        seeds=seeds,
        eval_every=cfg.eval_every,
        evaluate=lambda seed: evaluate(eval_env, agent, seed=seed),
        curve_stats=("bc_loss",),
        progress=progress,
        checkpoint=checkpoint,
    )

    final = loop.final
    params.grad = None
    agent.actor_params = params.detach().requires_grad_(True)  # no optimiser state hangs off it
    with torch.no_grad():
        final_bc = float(bc_loss(agent, agent.actor_params, demos.obs, demos.actions, clip_aware=cfg.clip_aware))
    metrics: dict[str, float | None] = {
        "train_distance": final.mean,
        "train_distance_se": final.stderr,
        "train_success": final.success_rate,
        "bc_loss": final_bc,
    }
    return MethodResult(reward=None, agent=agent, curve=loop.curve, metrics=metrics, env_steps=0)

"""PPO's training loop on a fixed reward, for one seed or several side by side (``rl.stack``).

``ppo.py`` holds the pieces (rollout, GAE, the update, evaluation); this is the loop around them
that transfers, experts and the IRL baselines' policy training run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from bcirl_cli.config import PPOConfig, outer_iterations
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import Evaluation, evaluate
from bcirl_cli.rl.loop import Progress, run_loop
from bcirl_cli.rl.ppo import Batch, RewardFn, learning_rate, ppo_update, rollout
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.stack import EnvStack, generators, per_seed, stack_envs


@dataclass
class TrainResult:
    agent: Agent
    curve: list[dict[str, float]]
    final: Evaluation
    steps: int


def train_ppo(
    *,
    env: BatchedEnv,
    eval_env: BatchedEnv,
    reward_fn: RewardFn | None,
    cfg: PPOConfig,
    total_steps: int,
    seeds: Seeds,
    eval_every: int = 100,
    agent: Agent | None = None,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
) -> TrainResult:
    """Plain PPO on a fixed reward (``None`` = the env's hand-engineered dense reward).

    ``agent`` warm-starts from an existing policy (fine-tuning); otherwise a fresh one is built.
    ``progress`` and ``checkpoint`` are the outer loop's (``rl.loop``, ``rl.resume``).
    """
    (result,) = train_ppo_seeds(
        envs=[env],
        eval_envs=[eval_env],
        reward_fns=[reward_fn],
        cfg=cfg,
        total_steps=total_steps,
        seeds=[seeds],
        eval_every=eval_every,
        agents=None if agent is None else [agent],
        progress=progress,
        checkpoint=checkpoint,
    )
    return result


def train_ppo_seeds(
    *,
    envs: Sequence[BatchedEnv],
    eval_envs: Sequence[BatchedEnv],
    reward_fns: Sequence[RewardFn | None],
    cfg: PPOConfig,
    total_steps: int,
    seeds: Sequence[Seeds],
    eval_every: int = 100,
    agents: Sequence[Agent] | None = None,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
) -> list[TrainResult]:
    """``train_ppo`` for several seeds side by side (``rl.stack``), each with its own env, reward
    and starting agent; each seed's bytes are those of its own run. One seed is ``train_ppo``."""
    n = len(seeds)
    if not (len(envs) == len(eval_envs) == len(reward_fns) == n >= 1) or (agents is not None and len(agents) != n):
        raise ValueError("one env, eval env, reward (and starting agent, if any) per seed")
    if (None in reward_fns) and any(f is not None for f in reward_fns):
        raise ValueError("a stack trains all seeds on learned rewards or all on the env's own")
    for one in envs:
        if cfg.num_steps != one.horizon or cfg.num_envs != one.num_envs:
            raise ValueError(
                f"config wants {cfg.num_envs} envs x {cfg.num_steps} steps; env has "
                f"{one.num_envs} x horizon {one.horizon}"
            )
    gen = generators([s.updates for s in seeds])
    env, eval_env = stack_envs(envs), stack_envs(eval_envs)
    if isinstance(env, EnvStack):
        env.reset_torch([s.train_env for s in seeds])
    else:
        env.reset_torch(seeds[0].train_env)
    if agents is None:
        agents = [
            Agent.create(obs_dim=envs[0].obs_dim, act_dim=envs[0].act_dim, cfg=cfg, seed=s.policy_init) for s in seeds
        ]
    agent = Agent.stack(list(agents))
    fns = list(reward_fns)
    learned = [f for f in fns if f is not None]  # all of them, or none (checked above)
    reward_fn = (
        fns[0]
        if n == 1 or fns[0] is None
        else (lambda next_obs: torch.stack([f(next_obs[:, i]) for i, f in enumerate(learned)], dim=1))
    )  # (T, S, N)
    total_updates = outer_iterations(total_steps, cfg.batch_size)

    def update(it: int) -> dict[str, float | list[float]]:
        ro = rollout(env, agent, generator=gen)
        with torch.no_grad():
            rewards = ro.task_rewards if reward_fn is None else reward_fn(ro.next_obs)
        batch = Batch.from_rollout(ro, rewards, cfg)
        lr = learning_rate(cfg.lr, decay=cfg.lr_decay, update=it, total_updates=total_updates)
        stats = ppo_update(agent, batch, cfg, lr=lr, generator=gen)
        stats["train_distance"] = per_seed(ro.final_distance.mean(-1))
        return stats

    loop = run_loop(
        iterations=total_updates,
        step=update,
        parts=dict(agent=agent, generator=gen, env=env, eval_env=eval_env),
        seeds=seeds[0] if n == 1 else seeds,
        eval_every=eval_every,
        evaluate=lambda seed: evaluate(eval_env, agent, seed=seed),
        steps_per_iteration=cfg.batch_size,
        progress=progress,
        checkpoint=checkpoint,
    )
    members = [agent] if n == 1 else [agent.member(i) for i in range(n)]
    return [
        TrainResult(agent=a, curve=c, final=f, steps=loop.steps) for a, c, f in zip(members, loop.curves, loop.finals)
    ]

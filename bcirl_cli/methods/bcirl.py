"""BC-IRL-PPO (Szot et al. 2023, Algorithm 2).

Each outer iteration: K times (roll out the current policy, label the rollout with r_psi(s'),
compute GAE advantages from those rewards, run the PPO update differentiably), then take the BC
loss of the updated policy's mean on a demo batch and step psi by its gradient, which flows back
through every minibatch step of every inner update. The policy is warm-started across
iterations: the graph is cut, the parameters are kept.
"""

from __future__ import annotations

import torch

from bcirl_cli.config import BCIRLConfig, PPOConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.rl.nets import Params, RewardNet, RewardSpec
from bcirl_cli.rl.optim import AdamState
from bcirl_cli.rl.ppo import Agent, Batch, Rollout, evaluate, learning_rate, ppo_update, rollout
from bcirl_cli.rl.loop import Progress, iterations_for, run_loop
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds


def bc_loss(
    agent: Agent, params: Params, obs: torch.Tensor, actions: torch.Tensor, *, clip_aware: bool = True
) -> torch.Tensor:
    """E ||mean pi_theta(s) - a||^2 over demo transitions (sum over action dims).

    Demo actions are what the env executed, clipped to [-1, 1]. A demo component at the bound
    (a = +-1) only says the expert commanded *at least* that much, and the env executes every
    larger command the same way. With ``clip_aware`` the loss is the squared distance from the
    mean to the set of commands that execute as the demo action: zero past the bound, ordinary
    squared error inside it. Without it (the authors' form), a policy that PPO pushes past the
    bound, which reward shaping cannot prevent since the env cannot tell, keeps a large BC loss
    whose gradient then steers the reward away from the goal.
    """
    mean, _ = agent.actor(params, obs)
    return action_loss(mean, actions, clip_aware=clip_aware)


def action_loss(predicted: torch.Tensor, actions: torch.Tensor, *, clip_aware: bool = True) -> torch.Tensor:
    """E ||predicted - a||^2 over executed demo actions; clip-aware as explained in ``bc_loss``."""
    err = predicted - actions
    if clip_aware:
        at_high, at_low = actions >= 1.0, actions <= -1.0
        err = torch.where(at_high, err.clamp(max=0.0), torch.where(at_low, err.clamp(min=0.0), err))
    return (err**2).sum(-1).mean()


def differentiable_inner_update(
    agent: Agent,
    reward: RewardNet,
    ro: Rollout,
    cfg: PPOConfig,
    *,
    lr: float,
    generator: torch.Generator,
    update_critic: bool = True,
) -> dict[str, float]:
    """One PPO update on ``ro`` labelled by ``reward``; the agent's new actor parameters keep
    the graph back to ``reward``'s parameters (and to the actor parameters it started from)."""
    rewards = reward(ro.next_obs)  # (T, N), differentiable in psi
    batch = Batch.from_rollout(ro, rewards, cfg)
    return ppo_update(agent, batch, cfg, lr=lr, generator=generator, differentiable=True, update_critic=update_critic)


def learn_bcirl(
    *,
    env: BatchedEnv,
    eval_env: BatchedEnv,
    demos: Demos,
    cfg: BCIRLConfig,
    seeds: Seeds,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
) -> MethodResult:
    """``checkpoint`` snapshots the loop (see ``rl.resume``) and may hold one to continue from."""
    demos.check_env(env)
    ppo = cfg.ppo
    agent = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=ppo, seed=seeds.policy_init)
    seeds.seed_reward_init()
    spec = RewardSpec(obs_dim=env.obs_dim, hidden=cfg.reward_hidden, inputs=cfg.reward_inputs)
    reward = RewardNet(spec, out_gain=cfg.reward_init_gain, in_gain=cfg.reward_feature_gain)
    reward_opt = torch.optim.Adam(reward.parameters(), lr=cfg.reward_lr)
    psi = list(reward.parameters())
    gen = seeds.generator()
    env.reset_torch(seeds.train_env)

    steps_per_iter = ppo.batch_size * cfg.inner_updates
    iterations = iterations_for(cfg.total_steps, steps_per_iter)
    total_updates = iterations * cfg.inner_updates

    def iteration(it: int) -> dict[str, float]:
        if cfg.inner_adam == "fresh":
            agent.actor_opt = AdamState.zeros_like(agent.actor_params)
        train_distance = 0.0
        for k in range(cfg.inner_updates):
            ro = rollout(env, agent, generator=gen)
            lr = learning_rate(ppo.lr, decay=ppo.lr_decay, update=it * cfg.inner_updates + k, total_updates=total_updates)
            stats = differentiable_inner_update(agent, reward, ro, ppo, lr=lr, generator=gen)
            train_distance = float(ro.final_distance.mean())

        idx = torch.randperm(len(demos), generator=gen)[: cfg.reward_batch]
        loss = bc_loss(agent, agent.actor_params, demos.obs[idx], demos.actions[idx], clip_aware=cfg.clip_aware_bc)
        grads = torch.autograd.grad(loss, psi)
        for p, g in zip(psi, grads):
            p.grad = g
        if cfg.reward_lr_decay:
            for group in reward_opt.param_groups:
                group["lr"] = learning_rate(cfg.reward_lr, decay=True, update=it, total_updates=iterations)
        reward_opt.step()
        agent.detach_()
        return {**stats, "bc_loss": float(loss.detach()), "train_distance": train_distance}

    parts = dict(agent=agent, reward=reward, reward_opt=reward_opt, generator=gen, env=env, eval_env=eval_env)
    loop = run_loop(iterations=iterations, step=iteration, parts=parts, seeds=seeds, eval_every=cfg.eval_every,
                    evaluate=lambda seed: evaluate(eval_env, agent, seed=seed), steps_per_iteration=steps_per_iter,
                    curve_stats=("bc_loss",), progress=progress, checkpoint=checkpoint)

    final = loop.final
    with torch.no_grad():
        final_bc = float(bc_loss(agent, agent.actor_params, demos.obs, demos.actions, clip_aware=cfg.clip_aware_bc))
    metrics = {"train_distance": final.mean, "train_distance_se": final.stderr,
               "train_success": final.success_rate, "bc_loss": final_bc}
    return MethodResult(reward=reward, agent=agent, curve=loop.curve, metrics=metrics, env_steps=loop.steps)

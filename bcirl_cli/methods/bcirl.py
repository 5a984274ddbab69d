"""BC-IRL-PPO (Szot et al. 2023, Algorithm 2).

Each outer iteration: K times (roll out the current policy, label the rollout with r_psi(s'),
compute GAE advantages from those rewards, run the PPO update differentiably), then take the BC
loss of the updated policy's mean on a demo batch and step psi by its gradient, which flows back
through every minibatch step of every inner update. The policy is warm-started across
iterations: the graph is cut, the parameters are kept.
"""

from __future__ import annotations

import contextlib
from typing import Sequence

import torch

from bcirl_cli.config import BCIRLConfig, PPOConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.loop import Progress, run_loop
from bcirl_cli.rl.nets import Params, RewardNet, RewardSpec, shared_arithmetic
from bcirl_cli.rl.optim import AdamState
from bcirl_cli.rl.population import Restarts, counted_per_member, fresh_agent, members, restart
from bcirl_cli.rl.ppo import Batch, Rollout, learning_rate, ppo_update, rollout
from bcirl_cli.rl.probe import BoundProbe, Probe, StackProbe
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.stack import (
    EnvStack,
    Generator,
    RewardStack,
    generators,
    per_seed,
    randperm,
    stack_envs,
    stack_rewards,
)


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
    return (err**2).sum(-1).mean(-1)  # per seed for a stack


def differentiable_inner_update(
    agent: Agent,
    reward: RewardNet | RewardStack,
    ro: Rollout,
    cfg: PPOConfig,
    *,
    lr: float | torch.Tensor,
    generator: Generator,
    update_critic: bool = True,
) -> dict[str, float | list[float]]:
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
    probe: Probe | None = None,
) -> MethodResult:
    """``checkpoint`` snapshots the loop (see ``rl.resume``) and may hold one to continue from;
    ``probe`` measures the reward as it is learnt (``rl.probe``)."""
    (result,) = learn_bcirl_seeds(
        envs=[env],
        eval_envs=[eval_env],
        demos=demos,
        cfg=cfg,
        seeds=[seeds],
        progress=progress,
        checkpoint=checkpoint,
        probe=probe,
    )
    return result


def learn_bcirl_seeds(
    *,
    envs: Sequence[BatchedEnv],
    eval_envs: Sequence[BatchedEnv],
    demos: Demos,
    cfg: BCIRLConfig,
    seeds: Sequence[Seeds],
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    probe: Probe | None = None,
) -> list[MethodResult]:
    """BC-IRL for several seeds side by side (``rl.stack``): one env, eval env and result per
    seed, each seed's bytes those of its own run. One seed is exactly ``learn_bcirl``.

    With ``cfg.population`` > 1 the one seed's learner is a population (``rl.population``): its
    members are stacked like seeds, but share the one reward, whose gradient is the sum of their
    BC losses'. Populations of several seeds run one after another."""
    if not (len(envs) == len(eval_envs) == len(seeds) >= 1):
        raise ValueError(
            f"one env and eval env per seed: {len(envs)} envs, {len(eval_envs)} eval envs, {len(seeds)} seeds"
        )
    if cfg.population > 1 and len(seeds) > 1:
        return [
            learn_bcirl(env=e, eval_env=v, demos=demos, cfg=cfg, seeds=s, progress=progress)
            for e, v, s in zip(envs, eval_envs, seeds)
        ]
    demos.check_env(envs[0])
    ppo = cfg.ppo
    size = cfg.population
    # the learners side by side: the seeds of a stack, or the members of one seed's population
    learners = list(seeds) if size == 1 else members(seeds[0], size)
    learner_envs = list(envs) if size == 1 else [envs[0]] + [envs[0].sibling(seed=m.train_env) for m in learners[1:]]
    agents, rewards = [], []
    for i, s in enumerate(learners):  # each learner's initial weights from its own streams, as in a single run
        agents.append(Agent.create(obs_dim=envs[0].obs_dim, act_dim=envs[0].act_dim, cfg=ppo, seed=s.policy_init))
        if size == 1 or i == 0:  # a population has one reward
            s.seed_reward_init()
            spec = RewardSpec(obs_dim=envs[0].obs_dim, hidden=cfg.reward_hidden, inputs=cfg.reward_inputs)
            rewards.append(RewardNet(spec, out_gain=cfg.reward_init_gain, in_gain=cfg.reward_feature_gain))
    agent, reward = Agent.stack(agents), stack_rewards(rewards)
    restarts = Restarts(size, cfg.population_lifetime)
    if size > 1 and cfg.population_lifetime is not None:
        counted_per_member(agent)
    reward_opt = torch.optim.Adam(reward.parameters(), lr=cfg.reward_lr)
    psi = list(reward.parameters())
    gen = generators([s.updates for s in learners])
    env, eval_env = stack_envs(learner_envs), stack_envs(eval_envs)
    if isinstance(env, EnvStack):
        env.reset_torch([s.train_env for s in learners])
    else:
        env.reset_torch(learners[0].train_env)
    lead = (lambda x: x) if size == 1 else (lambda x: x[0])  # the registered learner's row of a population's stat

    iterations = cfg.outer_iterations
    total_updates = iterations * cfg.inner_updates

    def iteration(it: int) -> dict[str, float | list[float]]:
        for k, generation in restarts.due(it):
            restart(
                agent,
                k,
                fresh_agent(
                    obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=ppo, seeds=learners[k], generation=generation
                ),
            )
        if cfg.inner_adam == "fresh":
            agent.actor_opt = AdamState.zeros_like(agent.actor_params)
        for k in range(cfg.inner_updates):
            ro = rollout(env, agent, generator=gen)
            lr = restarts.learning_rates(
                ppo.lr,
                decay=ppo.lr_decay,
                it=it,
                update=k,
                updates_per_iteration=cfg.inner_updates,
                total_updates=total_updates,
            )
            stats = differentiable_inner_update(agent, reward, ro, ppo, lr=lr, generator=gen)
        train_distance = per_seed(lead(ro.final_distance.mean(-1)))

        idx = randperm(len(demos), gen)[..., : cfg.reward_batch]
        loss = bc_loss(agent, agent.actor_params, demos.obs[idx], demos.actions[idx], clip_aware=cfg.clip_aware_bc)
        grads = torch.autograd.grad(loss.sum(), psi)  # a stack's losses are per seed: each psi gets its own
        for p, g in zip(psi, grads):
            p.grad = g
        if cfg.reward_lr_decay:  # to 0 at reward_lr_decay_fraction of the run; frozen after it
            decay_its = max(1, round(iterations * cfg.reward_lr_decay_fraction))
            for group in reward_opt.param_groups:
                group["lr"] = learning_rate(
                    cfg.reward_lr, decay=True, update=min(it, decay_its), total_updates=decay_its
                )
        reward_opt.step()
        agent.detach_()
        out = {**stats, "bc_loss": per_seed(lead(loss)), "train_distance": train_distance}
        if size > 1:
            out = {k: (v[0] if isinstance(v, list) else v) for k, v in out.items()}
            out["population_bc_loss"] = float(loss.detach().mean())
        return out

    registered = (lambda: agent) if size == 1 else (lambda: agent.member(0))
    parts = dict(agent=agent, reward=reward, reward_opt=reward_opt, generator=gen, env=env, eval_env=eval_env)
    # a population's members have no single runs whose bytes to keep: its layers batch every shape
    with shared_arithmetic() if size > 1 else contextlib.nullcontext():
        loop = run_loop(
            iterations=iterations,
            step=iteration,
            parts=parts,
            seeds=seeds[0] if len(seeds) == 1 else seeds,
            eval_every=cfg.eval_every,
            evaluate=lambda seed: evaluate(eval_env, registered(), seed=seed),
            steps_per_iteration=cfg.env_steps_per_iteration,
            curve_stats=("bc_loss",) + (("population_bc_loss",) if size > 1 else ()),
            progress=progress,
            checkpoint=checkpoint,
            probe=_bound(probe, envs, rewards, seeds),
        )

    members_ = [registered()] if len(seeds) == 1 else [agent.member(i) for i in range(len(seeds))]
    results = []
    for one, net, curve, final in zip(members_, rewards, loop.curves, loop.finals):
        with torch.no_grad():
            final_bc = float(bc_loss(one, one.actor_params, demos.obs, demos.actions, clip_aware=cfg.clip_aware_bc))
        metrics = {
            "train_distance": final.mean,
            "train_distance_se": final.stderr,
            "train_success": final.success_rate,
            "bc_loss": final_bc,
        }
        results.append(MethodResult(reward=net, agent=one, curve=curve, metrics=metrics, env_steps=loop.steps))
    return results


def _bound(
    probe: Probe | None, envs: Sequence[BatchedEnv], rewards: list[RewardNet], seeds: Sequence[Seeds]
) -> BoundProbe | StackProbe | None:
    """The run's reward probe on its reward (a population's one), or each stacked seed's on its own."""
    if probe is None:
        return None
    if len(seeds) == 1:
        return probe.on(envs[0], rewards[0])
    return probe.on_stack(envs, rewards, [s.seed for s in seeds])

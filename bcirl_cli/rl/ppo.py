"""PPO, written once: rollout, GAE, the clipped-surrogate update over explicit parameter dicts.

Every method that trains a policy calls ``ppo_update``. BC-IRL calls the very same function with
``differentiable=True``: the functional Adam then keeps the graph, so the updated actor
parameters remain a function of the reward parameters that produced the advantages.

The critic is never part of that graph: its targets are detached (as in the paper's method), so
it is updated with plain Adam steps in the same minibatch loop.

The agent (policy and critic, log-likelihoods) is ``rl/agent.py``; evaluation is ``rl/evaluation.py``.
"""

from __future__ import annotations

import contextvars
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from typing import Callable

import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.rl.agent import LOG_SQRT_2PI, Agent, gaussian_logprob
from bcirl_cli.rl.nets import Functional, Params
from bcirl_cli.rl.optim import adam_step, clip_grad_norm
from bcirl_cli.rl.stack import Envs, Generator, per_seed, randn, randperm, seed_major, take

RewardFn = Callable[[torch.Tensor], torch.Tensor]  # next_obs (..., obs_dim) -> reward (...)


@dataclass
class Rollout:
    """One whole episode of every env: tensors are (T, N, ...), or (T, S, N, ...) for a stack of
    S seeds (``rl.stack``)."""

    obs: torch.Tensor
    actions: torch.Tensor
    logprobs: torch.Tensor
    values: torch.Tensor
    next_obs: torch.Tensor
    dones: torch.Tensor
    task_rewards: torch.Tensor
    final_distance: torch.Tensor  # (N,) or (S, N)

    @property
    def stacked(self) -> bool:
        return self.final_distance.dim() == 2


def rollout(env: Envs, agent: Agent, *, generator: Generator) -> Rollout:
    """Run the stochastic policy for one fixed-horizon episode of every env."""
    obs = env.reset_torch()
    buf: dict[str, list[torch.Tensor]] = {k: [] for k in ("obs", "act", "next", "rew")}
    with torch.no_grad():
        for _ in range(env.horizon):
            mean, log_std = agent.actor(agent.actor_params, obs)
            action = mean + log_std.exp() * randn(mean.shape, generator)
            step = env.step_torch(action)
            buf["obs"].append(obs)
            buf["act"].append(action)
            buf["next"].append(step.obs)
            buf["rew"].append(step.reward)
            obs = step.obs
        assert step.done, "rollout must cover whole episodes (num_steps == env.horizon)"
        # log-probs and values of the whole episode in one batched call each
        all_obs, actions = torch.stack(buf["obs"]), torch.stack(buf["act"])
        stacked = all_obs.dim() == 4  # (T, S, N, obs_dim)
        flat_obs = seed_major(all_obs, stacked=stacked)
        mean, log_std = agent.actor(agent.actor_params, flat_obs)
        logprobs = gaussian_logprob(mean, log_std, seed_major(actions, stacked=stacked))
        values = agent.critic(agent.critic_params, flat_obs)
        if stacked:  # back to (T, S, N)
            logprobs, values = (x.reshape(x.shape[0], -1, all_obs.shape[2]).movedim(0, 1) for x in (logprobs, values))
        else:
            logprobs, values = logprobs.reshape(all_obs.shape[:2]), values.reshape(all_obs.shape[:2])
    dones = torch.zeros(all_obs.shape[:-1])
    dones[-1] = 1.0
    return Rollout(
        obs=all_obs,
        actions=actions,
        logprobs=logprobs,
        values=values,
        next_obs=torch.stack(buf["next"]),
        dones=dones,
        task_rewards=torch.stack(buf["rew"]),
        final_distance=step.info["distance"],
    )


def gae(
    rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor, *, gamma: float, lam: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimates (T, N) and value targets. Differentiable in ``rewards``.

    The horizon end is terminal (no bootstrap): the tasks are finite-horizon and the state
    carries no clock.
    """
    T = rewards.shape[0]
    advantages: list[torch.Tensor] = [rewards[0]] * T
    last = torch.zeros_like(rewards[0])
    for t in reversed(range(T)):
        not_done = 1.0 - dones[t]
        next_value = values[t + 1] if t + 1 < T else torch.zeros_like(values[t])
        delta = rewards[t] + gamma * next_value * not_done - values[t]
        last = delta + gamma * lam * not_done * last
        advantages[t] = last
    adv = torch.stack(advantages)
    return adv, adv + values


@dataclass
class Batch:
    """Flat PPO batch (B, ...), or (S, B, ...) for a stack. ``advantages`` may carry a graph back
    to the reward."""

    obs: torch.Tensor
    actions: torch.Tensor
    logprobs: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor

    @staticmethod
    def from_rollout(ro: Rollout, rewards: torch.Tensor, cfg: PPOConfig) -> "Batch":
        adv, ret = gae(rewards, ro.values, ro.dones, gamma=cfg.gamma, lam=cfg.gae_lambda)
        flat = partial(seed_major, stacked=ro.stacked)
        adv, ret = flat(adv), flat(ret).detach()  # value targets never carry psi
        if cfg.norm_adv:  # per seed
            adv = (adv - adv.mean(-1, keepdim=True)) / (adv.std(-1, keepdim=True) + 1e-8)
        return Batch(flat(ro.obs), flat(ro.actions), flat(ro.logprobs), adv, ret)


def actor_loss(
    actor: Functional,
    params: Params,
    obs: torch.Tensor,
    actions: torch.Tensor,
    old_logprobs: torch.Tensor,
    advantages: torch.Tensor,
    cfg: PPOConfig,
) -> tuple[torch.Tensor, dict]:
    mean, log_std = actor(params, obs)
    logratio = gaussian_logprob(mean, log_std, actions) - old_logprobs
    ratio = logratio.exp()
    surrogate = torch.min(ratio * advantages, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * advantages)
    entropy = (log_std + 0.5 + LOG_SQRT_2PI).sum(-1).mean(-1)
    loss = -surrogate.mean(-1) - cfg.ent_coef * entropy  # a stack's losses are per seed, (S,)
    with torch.no_grad():
        clipfrac = ((ratio - 1).abs() > cfg.clip).float().mean(-1)
        approx_kl = ((ratio - 1) - logratio).mean(-1)
    return loss, {"clipfrac": clipfrac, "approx_kl": approx_kl, "entropy": entropy.detach()}


def critic_loss(
    critic: Functional, params: Params, obs: torch.Tensor, returns: torch.Tensor, cfg: PPOConfig
) -> torch.Tensor:
    value = critic(params, obs)
    return cfg.vf_coef * 0.5 * ((value - returns) ** 2).mean(-1)


def ppo_update(
    agent: Agent,
    batch: Batch,
    cfg: PPOConfig,
    *,
    lr: float | torch.Tensor,
    generator: Generator,
    differentiable: bool = False,
    update_critic: bool = True,
) -> dict[str, float | list[float]]:
    """``epochs`` x ``minibatches`` clipped-surrogate steps; updates ``agent`` in place. ``lr`` is
    one rate, or one per member of a stacked agent (a population's members learn on their own
    schedules).

    With ``differentiable=True`` the actor's new parameters keep the graph through every
    minibatch step (including the Adam moments), so d(new params)/d(advantages) is exact. A
    stacked agent and batch update every seed at once (its stats are lists, one per seed).
    """
    B = batch.obs.shape[-2]
    mb_size = B // cfg.minibatches
    # all permutations first, in the order the epochs use them: the critic's steps (independent
    # of the actor's within an update) then run on the second core while the actor's run here;
    # below _CRITIC_THREAD_MIN_BATCH the hand-off and GIL contention cost more than they save
    perms = [randperm(B, generator) for _ in range(cfg.epochs)]
    run_critic = partial(_critic_steps, agent, batch, cfg, perms, mb_size, lr, torch.get_num_threads())
    # the pool thread runs in this thread's context (``nets.shared_arithmetic`` holds there too)
    critic_job = (
        _CRITIC_POOL.submit(contextvars.copy_context().run, run_critic)
        if update_critic and critic_on_thread(B)
        else None
    )
    stats: dict[str, torch.Tensor] = {}
    for perm in perms:
        # one gather per field per epoch; minibatches are then views (returns are the critic's)
        shuffled = [take(x, perm) for x in (batch.obs, batch.actions, batch.logprobs, batch.advantages)]
        for start in range(0, B, mb_size):
            mb = [x.narrow(perm.dim() - 1, start, mb_size) for x in shuffled]
            with torch.enable_grad():  # also works when called under no_grad (finite differences)
                obs, actions, old_logprobs, advantages = mb
                loss, stats = actor_loss(agent.actor, agent.actor_params, obs, actions, old_logprobs, advantages, cfg)
                (grad,) = torch.autograd.grad(loss.sum(), agent.actor_params, create_graph=differentiable)
            agent.actor_params, agent.actor_opt = adam_step(
                agent.actor_params,
                clip_grad_norm(grad, cfg.max_grad_norm),
                agent.actor_opt,
                lr=lr,
                eps=cfg.adam_eps,
                differentiable=differentiable,
            )
    if update_critic:
        stats["value_loss"] = critic_job.result() if critic_job is not None else run_critic()
    out = {k: per_seed(v) for k, v in stats.items()}
    out["policy_loss"] = per_seed(loss)
    return out


_CRITIC_POOL = ThreadPoolExecutor(max_workers=1, thread_name_prefix="ppo-critic")
# Smallest batch whose critic steps go to the pool thread under "auto" (TriFinger's 40 runs inline:
# faster on one core, docs/benchmarks.md); point mass (1280) and Fetch (4100) use the thread.
_CRITIC_THREAD_MIN_BATCH = 1024
#: where the critic's steps run: "auto" (a thread for batches of at least _CRITIC_THREAD_MIN_BATCH),
#: "on" (always a thread) or "off" (always in line). Results are bitwise the same either way, so
#: it is a setting of the machine, not of a run's config: the process sets it once
#: (``set_critic_thread``; the CLI from BCIRL_CRITIC_THREAD, ``runs.checks.set_determinism``).
CRITIC_THREAD_MODES = ("auto", "on", "off")
_critic_thread = "auto"


def set_critic_thread(mode: str) -> None:
    global _critic_thread
    if mode not in CRITIC_THREAD_MODES:
        raise ValueError(f"critic thread mode {mode!r}; choose one of {', '.join(CRITIC_THREAD_MODES)}")
    _critic_thread = mode


def critic_on_thread(batch_size: int) -> bool:
    return _critic_thread == "on" or (_critic_thread == "auto" and batch_size >= _CRITIC_THREAD_MIN_BATCH)


def _critic_steps(
    agent: Agent,
    batch: Batch,
    cfg: PPOConfig,
    perms: list[torch.Tensor],
    mb_size: int,
    lr: float | torch.Tensor,
    threads: int,
) -> torch.Tensor:
    """The critic's minibatch steps of one update (plain Adam; its targets carry no graph).

    ``threads``: the caller's intra-op thread count. A pool thread otherwise keeps OpenMP's
    default (every core), and on tiny matrices those threads spin against the caller's: 4x
    slower TriFinger updates without OMP_NUM_THREADS=1.
    """
    torch.set_num_threads(threads)
    vloss = torch.zeros(())
    for perm in perms:
        obs, ret = take(batch.obs, perm), take(batch.returns, perm)
        axis = perm.dim() - 1  # the batch axis: 1 for a stack of seeds
        for start in range(0, perm.shape[-1], mb_size):
            with torch.enable_grad():
                vloss = critic_loss(
                    agent.critic,
                    agent.critic_params,
                    obs.narrow(axis, start, mb_size),
                    ret.narrow(axis, start, mb_size),
                    cfg,
                )
                (cgrad,) = torch.autograd.grad(vloss.sum(), agent.critic_params)
            agent.critic_params, agent.critic_opt = adam_step(
                agent.critic_params, clip_grad_norm(cgrad, cfg.max_grad_norm), agent.critic_opt, lr=lr, eps=cfg.adam_eps
            )
    return vloss.detach()


def learning_rate(base: float, *, decay: bool, update: int, total_updates: int) -> float:
    """Linear decay to 0 over the run (CleanRL's anneal_lr)."""
    return base * (1.0 - update / total_updates) if decay else base

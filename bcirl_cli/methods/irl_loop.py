"""The loop the MaxEnt-family baselines share (AIRL, GAIL, GCL, f-IRL).

Each iteration: roll out the current policy; take the method's reward step(s) on that rollout
against a demo batch; label the rollout with the method's policy reward under the updated
reward; run one plain PPO update (the same ``ppo_update`` BC-IRL differentiates through). The
methods differ only in the two calls into their ``Objective``.
"""

from __future__ import annotations

from typing import Callable, Protocol, TypeVar

import torch
import torch.nn.functional as F

from bcirl_cli.config import IRLConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.loop import Progress, run_loop
from bcirl_cli.rl.nets import RewardNet
from bcirl_cli.rl.ppo import Batch, Rollout, learning_rate, ppo_update, rollout
from bcirl_cli.rl.probe import Probe
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds


class Objective(Protocol):
    """A method's reward learning, seen by the loop."""

    #: the reward registered and transferred (AIRL: g; GAIL: the discriminator's logit)
    reward: RewardNet

    def update(self, ro: Rollout, agent: Agent, demos: Demos, *, generator: torch.Generator) -> dict[str, float]:
        """Reward step(s) on this rollout against demos; returns scalars for the log."""
        ...

    def policy_reward(self, ro: Rollout, agent: Agent) -> torch.Tensor:
        """(T, N) rewards PPO maximises on ``ro`` (no graph)."""
        ...


class StateRewardObjective:
    """Base for objectives whose policy maximises the registered reward r(s') itself."""

    reward: RewardNet
    opt: torch.optim.Optimizer

    def step(self, loss: torch.Tensor) -> float:
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return float(loss.detach())

    def policy_reward(self, ro: Rollout, agent: Agent) -> torch.Tensor:
        return self.reward(ro.next_obs)


def sample_transitions(ro: Rollout, n: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
    """``n`` random transitions of a rollout, flattened: obs, actions, next_obs, logprobs."""
    T, N = ro.obs.shape[:2]
    idx = torch.randint(T * N, (n,), generator=generator)
    flat = lambda x: x.reshape(T * N, *x.shape[2:])[idx]  # noqa: E731
    return {
        "obs": flat(ro.obs),
        "actions": flat(ro.actions),
        "next_obs": flat(ro.next_obs),
        "logprobs": flat(ro.logprobs),
    }


def sample_demos(demos: Demos, n: int, generator: torch.Generator) -> Demos:
    idx = torch.randint(len(demos), (n,), generator=generator)
    return Demos(obs=demos.obs[idx], actions=demos.actions[idx], next_obs=demos.next_obs[idx])


def bce_step(opt: torch.optim.Optimizer, expert_logit: torch.Tensor, policy_logit: torch.Tensor) -> dict[str, float]:
    """One discriminator step, expert = 1 and policy = 0; the loss and the batch's balanced accuracy."""
    loss = F.softplus(-expert_logit).mean() + F.softplus(policy_logit).mean()
    opt.zero_grad()
    loss.backward()
    opt.step()
    with torch.no_grad():
        acc = 0.5 * ((expert_logit > 0).float().mean() + (policy_logit < 0).float().mean())
    return {"loss": float(loss.detach()), "disc_acc": float(acc)}


#: a method's own config (AIRLConfig, ...), which its objective's factory takes
Cfg = TypeVar("Cfg", bound=IRLConfig)


def irl_learner(make_objective: Callable[[BatchedEnv, Demos, Cfg], Objective]) -> Callable[..., MethodResult]:
    """A method's learn function from its objective's factory (which checks env and demos)."""

    def learn(
        *,
        env: BatchedEnv,
        eval_env: BatchedEnv,
        demos: Demos,
        cfg: Cfg,
        seeds: Seeds,
        progress: Progress | None = None,
        checkpoint: Checkpoint | None = None,
        probe: Probe | None = None,
    ) -> MethodResult:
        seeds.seed_reward_init()  # the nets the objective builds
        objective = make_objective(env, demos, cfg)
        return learn_with_objective(
            env=env,
            eval_env=eval_env,
            demos=demos,
            cfg=cfg,
            objective=objective,
            seeds=seeds,
            progress=progress,
            checkpoint=checkpoint,
            probe=probe,
        )

    return learn


def learn_with_objective(
    *,
    env: BatchedEnv,
    eval_env: BatchedEnv,
    demos: Demos,
    cfg: IRLConfig,
    objective: Objective,
    seeds: Seeds,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    probe: Probe | None = None,
) -> MethodResult:
    demos.check_env(env)
    ppo = cfg.ppo
    agent = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=ppo, seed=seeds.policy_init)
    gen = seeds.generator()
    env.reset_torch(seeds.train_env)
    iterations = cfg.outer_iterations

    def iteration(it: int) -> dict[str, float | list[float]]:
        ro = rollout(env, agent, generator=gen)
        stats: dict[str, float | list[float]] = {}
        for _ in range(cfg.reward_updates):
            stats = {**objective.update(ro, agent, demos, generator=gen)}  # the last update's
        with torch.no_grad():
            rewards = objective.policy_reward(ro, agent)
        batch = Batch.from_rollout(ro, rewards, ppo)
        lr = learning_rate(ppo.lr, decay=ppo.lr_decay, update=it, total_updates=iterations)
        stats.update(ppo_update(agent, batch, ppo, lr=lr, generator=gen))
        stats["train_distance"] = float(ro.final_distance.mean())
        return stats

    parts = dict(agent=agent, objective=objective, generator=gen, env=env, eval_env=eval_env)
    loop = run_loop(
        iterations=iterations,
        step=iteration,
        parts=parts,
        seeds=seeds,
        eval_every=cfg.eval_every,
        evaluate=lambda seed: evaluate(eval_env, agent, seed=seed),
        steps_per_iteration=cfg.env_steps_per_iteration,
        curve_stats=("loss",),
        progress=progress,
        checkpoint=checkpoint,
        probe=None if probe is None else probe.on(env, objective.reward),
    )
    final = loop.final
    metrics = {
        "train_distance": final.mean,
        "train_distance_se": final.stderr,
        "train_success": final.success_rate,
        "loss": loop.stats.get("loss"),
    }
    return MethodResult(reward=objective.reward, agent=agent, curve=loop.curve, metrics=metrics, env_steps=loop.steps)

"""Transfer: use a learned (or hand-engineered) reward, or the policy trained with it, on a distribution.

Three modes (paper Sec. 5, Fetch tables and the appendix's adapt table):

* ``reward``: a NEW policy trained from scratch by PPO on ``dist`` with the frozen reward;
* ``policy``: the policy trained during reward learning, run zero-shot on ``dist``;
* ``policy+reward``: that policy fine-tuned by PPO on ``dist`` with the frozen reward.

``gt-dense`` / ``gt-sparse`` in place of a reward id use the env's hand-engineered rewards
(``env.task_reward``); they have no policy, so only ``reward`` mode applies.

Each run is registered as a transfer artefact ``t<N>`` whose parent is the reward (none for gt
rewards). Its config holds everything that determines the result (the PPO ``TrainConfig``, mode,
distribution, evaluation episodes, backends), so ``reproduce`` can find it again by config hash.
Training modes store the final policy as ``policy.pt`` (``Agent.state_dict()``); the architecture
it needs is ``info["agent_ppo"]`` (see ``policy_store.load_policy``). This module runs a plan;
``runs/transfer_plan.py`` checks a request into one.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any, Sequence

import torch

from bcirl_cli.config import PPOConfig
from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.policy_store import POLICY_FILE, load_policy
from bcirl_cli.registry.shipped import with_shipped
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.loop import Progress
from bcirl_cli.rl.ppo import RewardFn
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.train import train_ppo, train_ppo_seeds
from bcirl_cli.runs.checks import disk_need
from bcirl_cli.runs.transfer_plan import GT_REWARDS, TransferPlan, method_ppo


@dataclass
class TransferOutcome:
    meta: ArtefactMeta
    metrics: dict[str, float | None]
    curve: list[dict[str, Any]]
    agent: Agent


def _reward_and_policy(
    plan: TransferPlan, registry: Registry, final_env: Any
) -> tuple[RewardFn | None, Agent | None, PPOConfig | None]:
    """What the run trains with and starts from: (reward, starting policy, the policy's settings)."""
    cfg, parent = plan.cfg, plan.parent
    if parent is None:  # a gt reward: the metric is env-independent
        kind = plan.reward_id.removeprefix("gt-")
        if final_env.own_reward:  # a gym env's own step reward (gt-sparse refused in planning)
            return None, None, cfg.ppo if cfg is not None else None
        return (lambda o: final_env.task_reward(o, kind)), None, cfg.ppo if cfg is not None else None
    if parent.kind == "policy":  # zero-shot only (checked by the plan)
        return None, load_policy(registry, plan.reward_id), PPOConfig.model_validate(parent.config["ppo"])
    net = registry.load_reward(plan.reward_id).requires_grad_(False)
    if net.spec.obs_dim != env_class(plan.env_id).obs_dim:
        raise BcirlError(
            f"reward {plan.reward_id} takes {net.spec.obs_dim}-D states; {plan.env_id} has "
            f"{env_class(plan.env_id).obs_dim}-D observations"
        )

    def reward_fn(o: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return net(o)

    if plan.mode == "reward":
        return reward_fn, None, cfg.ppo if cfg is not None else None
    return reward_fn, load_policy(registry, plan.reward_id), PPOConfig.model_validate(parent.config["ppo"])


@dataclass
class _Start:
    """What one seed of a transfer trains with and starts from."""

    seeds: Seeds
    final_env: Any
    reward_fn: RewardFn | None
    agent: Agent | None  # the starting policy (None: a fresh one)
    agent_ppo: PPOConfig | None


def _start(plan: TransferPlan, registry: Registry, seed: int) -> _Start:
    seeds = Seeds(seed)
    final_env = make_env(
        plan.env_id, num_envs=plan.episodes, dist=plan.dist, seed=seeds.final_env, backend=plan.eval_backend
    )
    return _Start(seeds, final_env, *_reward_and_policy(plan, registry, final_env))


def _train_envs(plan: TransferPlan, seeds: Seeds) -> tuple[Any, Any]:
    assert plan.cfg is not None
    train_env = make_env(
        plan.env_id, num_envs=plan.cfg.ppo.num_envs, dist=plan.dist, seed=seeds.train_env, backend=plan.backend
    )
    curve_env = make_env(
        plan.env_id, num_envs=plan.cfg.eval_episodes, dist=plan.dist, seed=seeds.curve_env, backend=plan.eval_backend
    )
    return train_env, curve_env


def transfer(
    plan: TransferPlan,
    *,
    registry: Registry,
    seed: int = 0,
    progress: Progress | None = None,
    resume: bool = False,
    checkpoint_every: int | None = None,
) -> TransferOutcome:
    """Run one transfer (see the module docstring), evaluate it and register it as ``t<N>``.

    PPO is checkpointed every ``checkpoint_every`` updates (default: at every curve point) into a
    folder of this run (``checkpoints.py``); with ``resume`` a killed run of the same transfer
    continues from its last checkpoint (the same bytes as an uninterrupted run).
    """
    from bcirl_cli.registry.artefacts import config_hash
    from bcirl_cli.registry.checkpoints import RunCheckpoints, run_key

    env_id, cfg, config, registry = plan.env_id, plan.cfg, plan.config, with_shipped(registry, plan.reward_id)
    env = env_class(env_id)
    need = disk_need(plan.cfg, obs_dim=env.obs_dim, act_dim=env.act_dim) if plan.cfg is not None else 0
    registry.preflight(also_writable=[registry.root / "checkpoints"], need_bytes=need)
    run = _start(plan, registry, seed)
    seeds, agent = run.seeds, run.agent

    curve: list[dict[str, Any]] = []
    env_steps = 0
    start = time.perf_counter()
    trained = store = None
    if cfg is not None:
        trained = trained_twin(plan, registry, seed)
    if trained is not None:
        agent = load_policy(registry, trained.id)
        env_steps = int(trained.info.get("env_steps", 0))
        if progress is not None:
            progress(0, 1, env_steps, {})
    elif cfg is not None:
        train_env, curve_env = _train_envs(plan, seeds)
        if plan.mode == "policy+reward":
            assert agent is not None
            ev0 = evaluate(curve_env, agent, seed=seeds.curve_eval)
            curve.append({"step": 0, "distance": ev0.mean, "success": ev0.success_rate})
        key = run_key(
            env=env_id,
            backend=plan.backend,
            method=f"transfer-{plan.method}",
            seed=seed,
            config_hash=config_hash(config),
            demos_sha256=plan.reward_id,
        )
        if resume and (done := RunCheckpoints.settle(registry.root / "checkpoints", key, registry.registered_as)):
            # a killed run had registered this transfer already: adopted, never trained twice
            meta = done[-1]
            return TransferOutcome(
                meta=meta, metrics=meta.metrics, curve=meta.curve, agent=load_policy(registry, meta.id)
            )
        store, state = RunCheckpoints.open(registry.root / "checkpoints", key, resume=resume)
        try:
            result = train_ppo(
                env=train_env,
                eval_env=curve_env,
                reward_fn=run.reward_fn,
                cfg=cfg.ppo,
                total_steps=cfg.total_steps,
                seeds=seeds,
                eval_every=cfg.eval_every,
                agent=agent,
                progress=progress,
                checkpoint=store.checkpoint(checkpoint_every or cfg.eval_every, state),
            )
        except BaseException:
            store.release()  # the snapshots stay for a resume
            raise
        agent, env_steps = result.agent, result.steps
        curve += result.curve
    elif progress is not None:
        progress(0, 1, 0, {})
    outcome = _register(
        plan,
        registry,
        seed=seed,
        run=run,
        agent=agent,
        curve=curve,
        env_steps=env_steps,
        wall_seconds=time.perf_counter() - start,
        trained=trained,
        claim=None if store is None else store.claim,
    )
    if store is not None:  # registered: the run's snapshots are no longer needed
        store.finish()
    return outcome


def transfer_seeds(
    runs: Sequence[tuple[TransferPlan, int]], *, registry: Registry, progress: Progress | None = None
) -> list[TransferOutcome]:
    """Several (plan, seed) transfers in one process, each registered as its own ``t<N>``.

    When every run trains a policy with one config on one env and distribution, they train side by
    side as one batched computation (``rl.stack``; each seed's bytes those of its own run, recorded
    as ``stacked_with``); otherwise one after another. A stack takes no checkpoints.
    """
    registry = with_shipped(registry, *(p.reward_id for p, _ in runs))
    if not stackable(runs, registry):
        return [transfer(p, registry=registry, seed=s, progress=progress) for p, s in runs]
    registry.preflight()
    starts = [_start(p, registry, s) for p, s in runs]
    first = runs[0][0]
    assert first.cfg is not None
    curves: list[list[dict[str, Any]]] = [[] for _ in runs]
    pairs = [_train_envs(p, r.seeds) for (p, _), r in zip(runs, starts)]
    agents: list[Agent] | None = None
    if first.mode == "policy+reward":  # each fine-tunes its reward's policy
        agents = [_loaded(r.agent) for r in starts]
        for curve, r, agent, (_, curve_env) in zip(curves, starts, agents, pairs):
            ev0 = evaluate(curve_env, agent, seed=r.seeds.curve_eval)
            curve.append({"step": 0, "distance": ev0.mean, "success": ev0.success_rate})
    start = time.perf_counter()
    results = train_ppo_seeds(
        envs=[e for e, _ in pairs],
        eval_envs=[c for _, c in pairs],
        reward_fns=[r.reward_fn for r in starts],
        cfg=first.cfg.ppo,
        total_steps=first.cfg.total_steps,
        seeds=[r.seeds for r in starts],
        eval_every=first.cfg.eval_every,
        agents=agents,
        progress=progress,
    )
    wall = time.perf_counter() - start
    stacked_with = [s for _, s in runs]
    return [
        _register(
            p,
            registry,
            seed=s,
            run=r,
            agent=res.agent,
            curve=c + res.curve,
            env_steps=res.steps,
            wall_seconds=wall,
            stacked_with=stacked_with,
        )
        for (p, s), r, res, c in zip(runs, starts, results, curves)
    ]


def stackable(runs: Sequence[tuple[TransferPlan, int]], registry: Registry) -> bool:
    """Whether these transfers can train as one stack: each trains, all with one config on one env,
    distribution and backend, distinct seeds, and none reuses a registered twin's policy."""
    first = runs[0][0]
    if len(runs) < 2 or first.cfg is None or first.mode not in ("reward", "policy+reward"):
        return False
    same = all(
        (p.env_id, p.dist, p.mode, p.backend, p.eval_backend, p.episodes, p.cfg, p.gt is None)
        == (
            first.env_id,
            first.dist,
            first.mode,
            first.backend,
            first.eval_backend,
            first.episodes,
            first.cfg,
            first.gt is None,
        )
        for p, _ in runs
    )
    if not same or len({s for _, s in runs}) != len(runs):
        return False
    if first.mode == "policy+reward":  # the starting policies must share one architecture
        ppos = {
            json.dumps(_dump(method_ppo(p.parent.method, p.parent.config)), sort_keys=True)
            for p, _ in runs
            if p.parent is not None
        }
        if len(ppos) != 1:
            return False
    return all(trained_twin(p, registry, s) is None for p, s in runs)


def _loaded(agent: Agent | None) -> Agent:
    if agent is None:
        raise ValueError("policy+reward starts from the reward's policy, and none was loaded")
    return agent


def _dump(ppo: PPOConfig | None) -> dict[str, Any] | None:
    return None if ppo is None else ppo.model_dump(mode="json")


def trained_twin(plan: TransferPlan, registry: Registry, seed: int) -> ArtefactMeta | None:
    """Training is deterministic and never reads the evaluation backend, so a run that only
    evaluates elsewhere (train on torch, evaluate on pybullet) reuses the policy of the run already
    registered with the same config evaluated on the training backend."""
    if plan.cfg is None or plan.mode != "reward" or plan.eval_backend == plan.backend:
        return None
    twin = find_transfer(
        registry,
        reward_id=plan.reward_id,
        env_id=plan.env_id,
        config={**plan.config, "eval_backend": plan.backend},
        seed=seed,
    )
    return twin if twin is not None and POLICY_FILE in twin.files else None


def _register(
    plan: TransferPlan,
    registry: Registry,
    *,
    seed: int,
    run: _Start,
    agent: Agent | None,
    curve: list[dict[str, Any]],
    env_steps: int,
    wall_seconds: float,
    trained: ArtefactMeta | None = None,
    stacked_with: list[int] | None = None,
    claim: Any = None,
) -> TransferOutcome:
    """Evaluate the final policy on the transfer's own episodes and register the run as ``t<N>``."""
    assert agent is not None and run.agent_ppo is not None
    final = evaluate(run.final_env, agent, seed=run.seeds.transfer_eval)
    metrics = {
        "distance": final.mean,
        "distance_se": final.stderr,
        "success_rate": final.success_rate,
        "episodes": float(plan.episodes),
        "env_steps": float(env_steps),
    }
    info: dict[str, Any] = {
        "mode": plan.mode,
        "dist": plan.dist,
        "reward": plan.reward_id,
        "agent_ppo": run.agent_ppo.model_dump(mode="json"),
        "metric_name": env_class(plan.env_id).metric_name,
        "env_steps": env_steps,
        "wall_seconds": round(wall_seconds, 1),
    }
    if plan.gt is not None:
        info["gt_reward"] = plan.gt
    if trained is not None:
        info["policy_from"] = trained.id  # trained there; only the final evaluation ran here
    if stacked_with is not None:  # trained side by side with these seeds; wall_seconds is the stack's
        info["stacked_with"] = stacked_with
    files = {POLICY_FILE: agent.to_bytes()} if plan.cfg is not None else {}
    meta = registry.register(
        "transfer",
        env=plan.env_id,
        method=plan.method,
        config=plan.config,
        seed=seed,
        metrics=metrics,
        curve=curve,
        parent=None if plan.parent is None else plan.parent.id,
        info=info,
        files=files,
        claim=claim,
    )
    return TransferOutcome(meta=meta, metrics=meta.metrics, curve=curve, agent=agent)


def find_transfer(
    registry: Registry, *, reward_id: str, env_id: str, config: dict[str, Any], seed: int
) -> ArtefactMeta | None:
    """The latest registered transfer of ``reward_id`` (or gt name) with this config and seed, if any."""
    parent = None if reward_id in GT_REWARDS else reward_id
    hits = [m for m in registry.find("transfer", env=env_id, config=config, seed=seed) if m.parent == parent]
    return hits[-1] if hits else None

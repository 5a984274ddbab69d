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
it needs is ``info["agent_ppo"]`` (see :func:`load_policy`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import torch

from bcirl_cli.artefacts import ArtefactMeta
from bcirl_cli.config import PPOConfig, TrainConfig, preset
from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry import Registry
from bcirl_cli.rl.ppo import Agent, evaluate, train_ppo

MODES = ("reward", "policy", "policy+reward")
GT_REWARDS = ("gt-dense", "gt-sparse")
POLICY_FILE = "policy.pt"
#: offset of the seed of the final evaluation (train_ppo uses +10_000 and +20_000 for its own)
FINAL_EVAL_SEED = 30_000

#: progress(update, total_updates, env_steps, stats) after every PPO update
TransferProgress = Callable[[int, int, int, dict[str, float]], None]


@dataclass
class TransferOutcome:
    meta: ArtefactMeta
    metrics: dict[str, float | None]
    curve: list[dict[str, Any]]
    agent: Agent


def transfer_config(
    env_id: str, *, mode: str, dist: str, reward: str = "learned", steps: int | None = None,
    episodes: int = 100, backend: str = "torch", eval_backend: str | None = None, ppo: PPOConfig | None = None,
) -> dict[str, Any]:
    """The config a transfer run is registered with (its hash identifies equal runs).

    ``reward`` is ``"learned"`` or a gt reward name; ``train`` is None in zero-shot ``policy`` mode.
    ``ppo`` replaces the env's transfer preset's policy settings: a learned reward is transferred
    with the PPO settings of the method that learned it (see :func:`method_ppo`).
    """
    train: dict[str, Any] | None = None
    if mode != "policy":
        cfg = preset(env_id, "transfer")
        assert isinstance(cfg, TrainConfig)
        update: dict[str, Any] = {"reward": reward}
        if steps is not None:
            update["total_steps"] = steps
        if ppo is not None:
            update["ppo"] = ppo
        train = cfg.model_copy(update=update).model_dump(mode="json")
    return {"mode": mode, "dist": dist, "reward": reward, "train": train, "episodes": episodes,
            "backend": backend, "eval_backend": eval_backend or backend}


def method_ppo(method_config: dict[str, Any]) -> PPOConfig | None:
    """The policy settings a reward is transferred with: those of the method that learned it.

    The paper uses each method's policy hyperparameters "both in the training and reward transfer
    settings" (appendix tables), and a reward is shaped for the policy it was learned with: from
    scratch on the train starts, the three seeds' BC-IRL point-mass rewards train a tanh-mean
    policy to 0.006-0.012 and an unsquashed one to 0.13-0.15 (5M steps each). Methods that train
    no PPO policy (maxent, bcirl-mpc) and the gt rewards use the env's transfer preset (None).
    """
    raw = method_config.get("ppo")
    return None if raw is None else PPOConfig.model_validate(raw)


def _agent_from_state(state: dict[str, dict[str, torch.Tensor]], obs_dim: int, act_dim: int,
                      ppo: PPOConfig, seed: int, where: str) -> Agent:
    agent = Agent.create(obs_dim=obs_dim, act_dim=act_dim, cfg=ppo, seed=seed)
    try:
        agent.load_state(state)
    except (KeyError, RuntimeError, TypeError) as e:
        raise BcirlError(f"{where}: {POLICY_FILE} does not fit the policy architecture: {e}") from None
    return agent


def load_policy(registry: Registry, artefact_id: str) -> Agent:
    """The policy stored with a reward artefact (trained during reward learning) or a transfer run.

    A zero-shot (``policy`` mode) transfer stores no policy of its own: its parent's is returned.
    """
    meta = registry.get(artefact_id)
    if meta.kind == "transfer" and POLICY_FILE not in meta.files and meta.parent and meta.info.get("mode") == "policy":
        return load_policy(registry, meta.parent)
    if POLICY_FILE not in meta.files:
        raise BcirlError(f"artefact {artefact_id} has no policy ({POLICY_FILE}); "
                         f"it was registered without the policy trained with it")
    ppo_raw = meta.config.get("ppo") if meta.kind in ("reward", "policy") else meta.info.get("agent_ppo")
    if ppo_raw is None:
        raise BcirlError(f"artefact {artefact_id}: no PPO config to rebuild its policy from")
    ppo = PPOConfig.model_validate(ppo_raw)
    cls = env_class(meta.env)
    path = registry.path(artefact_id, POLICY_FILE)
    try:
        state = torch.load(path, weights_only=True)
    except Exception as e:  # noqa: BLE001 - any unreadable pickle
        raise BcirlError(f"artefact {artefact_id}: {POLICY_FILE} cannot be loaded: {e}") from None
    return _agent_from_state(state, cls.obs_dim, cls.act_dim, ppo, meta.seed or 0, f"artefact {artefact_id}")


@dataclass
class TransferPlan:
    """A checked transfer request: what ``transfer`` will run (no training has happened yet)."""

    env_id: str
    method: str
    parent: ArtefactMeta | None  # the reward artefact (None for a gt reward)
    gt: str | None
    config: dict[str, Any]
    cfg: TrainConfig | None  # None in zero-shot policy mode

    @property
    def total_updates(self) -> int:
        return 1 if self.cfg is None else max(1, self.cfg.total_steps // self.cfg.ppo.batch_size)


def prepare_transfer(
    *, registry: Registry, reward_id: str, dist: str, mode: str = "reward", steps: int | None = None,
    episodes: int = 100, backend: str = "torch", eval_backend: str | None = None, env: str | None = None,
) -> TransferPlan:
    """Check a transfer request (ids, mode, distribution, backends, budget); BcirlError when bad."""
    if mode not in MODES:
        raise BcirlError(f"--mode: unknown mode {mode!r}; choose one of {', '.join(MODES)}")
    if episodes < 1:
        raise BcirlError(f"--episodes must be at least 1, got {episodes}")
    if steps is not None and steps < 1:
        raise BcirlError(f"--steps must be a positive number of env steps, got {steps}")
    gt = reward_id if reward_id in GT_REWARDS else None
    parent: ArtefactMeta | None = None
    if gt is not None:
        if env is None:
            raise BcirlError(f"--reward {gt} is the env's own reward: give --env too")
        if mode != "reward":
            raise BcirlError(f"--mode {mode} needs a learned policy; --reward {gt} has none (use --mode reward)")
        env_id = env
        env_class(env_id)
        method = gt
    else:
        parent = registry.get(reward_id)  # BcirlError for a malformed or unknown id
        if parent.kind == "policy":
            if mode != "policy":
                raise BcirlError(f"artefact {reward_id} is a {parent.method} policy with no reward: "
                                 f"only --mode policy (zero-shot) applies, not {mode!r}")
        elif parent.kind != "reward":
            raise BcirlError(f"artefact {reward_id} is a {parent.kind}, not a reward or a policy")
        if env is not None and env != parent.env:
            raise BcirlError(f"reward {reward_id} was learned on {parent.env!r}, not --env {env!r}")
        if mode != "reward" and POLICY_FILE not in parent.files:
            raise BcirlError(f"--mode {mode} needs the policy trained during reward learning, "
                             f"but {parent.method} reward {reward_id} has no {POLICY_FILE}")
        env_id, method = parent.env, parent.method

    ppo = method_ppo(parent.config) if parent is not None and parent.kind == "reward" else None
    config = transfer_config(env_id, mode=mode, dist=dist, reward=gt or "learned", steps=steps, episodes=episodes,
                             backend=backend, eval_backend=eval_backend, ppo=ppo)
    cfg = TrainConfig.model_validate(config["train"]) if config["train"] is not None else None
    if cfg is not None and cfg.total_steps < cfg.ppo.batch_size:
        raise BcirlError(f"--steps {cfg.total_steps} is less than one PPO update ({cfg.ppo.batch_size} env steps)")
    cls = env_class(env_id)
    if gt == "gt-sparse" and getattr(cls, "own_reward", False):
        raise BcirlError(f"--reward gt-sparse: env {env_id!r} has no sparse reward; use gt-dense (its own reward)")
    if hasattr(cls, "check_dist"):  # a gym env: a distribution is a kwargs label (envs/gym_env.py)
        cls.check_dist(dist)
    elif dist not in cls.distributions:
        raise BcirlError(f"--dist: unknown distribution {dist!r} for env {env_id!r}; "
                         f"choose one of {', '.join(cls.distributions)}")
    for opt, b in (("--backend", backend), ("--eval-backend", config["eval_backend"])):
        if b not in cls.backends:
            raise BcirlError(f"{opt}: env {env_id!r} has no backend {b!r}; choose one of {', '.join(cls.backends)}")
    if cfg is not None and cfg.ppo.num_steps != cls.horizon:
        raise BcirlError(f"transfer preset for {env_id} rolls out {cfg.ppo.num_steps} steps, "
                         f"the env's horizon is {cls.horizon}")
    return TransferPlan(env_id=env_id, method=method, parent=parent, gt=gt, config=config, cfg=cfg)


def transfer(
    *,
    registry: Registry,
    reward_id: str,
    dist: str,
    mode: str = "reward",
    steps: int | None = None,
    seed: int = 0,
    episodes: int = 100,
    backend: str = "torch",
    eval_backend: str | None = None,
    env: str | None = None,
    progress: TransferProgress | None = None,
    resume: bool = False,
    checkpoint_every: int | None = None,
) -> TransferOutcome:
    """Run one transfer (see the module docstring), evaluate it and register it as ``t<N>``.

    ``env`` is needed (and only used) with a gt reward; for a learned reward it may be given to
    check the reward was learned on that env. ``steps`` overrides the preset's ``total_steps``.
    PPO is checkpointed every ``checkpoint_every`` updates (default: at every curve point) into a
    folder of this run (``checkpoints.py``); with ``resume`` a killed run of the same transfer
    continues from its last checkpoint (the same bytes as an uninterrupted run).
    """
    from bcirl_cli.artefacts import config_hash
    from bcirl_cli.checkpoints import RunCheckpoints, run_key

    plan = prepare_transfer(registry=registry, reward_id=reward_id, dist=dist, mode=mode, steps=steps,
                            episodes=episodes, backend=backend, eval_backend=eval_backend, env=env)
    env_id, method, parent, gt, config, cfg = plan.env_id, plan.method, plan.parent, plan.gt, plan.config, plan.cfg
    registry.preflight(also_writable=[registry.root / "checkpoints"])
    ev_backend = config["eval_backend"]
    final_env = make_env(env_id, num_envs=episodes, dist=dist, seed=seed + 2, backend=ev_backend)
    if cfg is not None:
        train_env = make_env(env_id, num_envs=cfg.ppo.num_envs, dist=dist, seed=seed, backend=backend)
        curve_env = make_env(env_id, num_envs=cfg.eval_episodes, dist=dist, seed=seed + 1, backend=ev_backend)

    if gt is not None:
        kind = gt.removeprefix("gt-")
        reward_fn = lambda o: final_env.task_reward(o, kind)  # noqa: E731 - the metric is env-independent
        if getattr(final_env, "own_reward", False):  # a gym env's step reward (gt-sparse refused above)
            reward_fn = None
        agent_ppo = cfg.ppo if cfg is not None else None
        agent = None
    elif parent is not None and parent.kind == "policy":  # zero-shot only (checked above)
        reward_fn = None
        agent = load_policy(registry, reward_id)
        agent_ppo = PPOConfig.model_validate(parent.config["ppo"])
    else:
        assert parent is not None
        net = registry.load_reward(reward_id).requires_grad_(False)
        if net.spec.obs_dim != env_class(env_id).obs_dim:
            raise BcirlError(f"reward {reward_id} takes {net.spec.obs_dim}-D states; {env_id} has "
                             f"{env_class(env_id).obs_dim}-D observations")

        def reward_fn(o: torch.Tensor) -> torch.Tensor:
            with torch.no_grad():
                return net(o)

        if mode == "reward":
            agent, agent_ppo = None, cfg.ppo if cfg is not None else None
        else:
            agent = load_policy(registry, reward_id)
            agent_ppo = PPOConfig.model_validate(parent.config["ppo"])

    curve: list[dict[str, Any]] = []
    env_steps = 0
    start = time.perf_counter()
    # Training is deterministic and never reads the evaluation backend, so a run that only
    # evaluates elsewhere (train on torch, evaluate on pybullet) reuses the policy of the run
    # already registered with the same config evaluated on the training backend.
    trained = store = None
    if cfg is not None and mode == "reward" and ev_backend != backend:
        twin = find_transfer(registry, reward_id=reward_id, env_id=env_id,
                             config={**config, "eval_backend": backend}, seed=seed)
        if twin is not None and POLICY_FILE in twin.files:
            trained = twin
    if trained is not None:
        agent = load_policy(registry, trained.id)
        env_steps = int(trained.info.get("env_steps", 0))
        if progress is not None:
            progress(0, 1, env_steps, {})
    elif cfg is not None:
        if mode == "policy+reward":
            assert agent is not None
            ev0 = evaluate(curve_env, agent, seed=seed + 10_000)
            curve.append({"step": 0, "distance": ev0.mean, "success": ev0.success_rate})
        total_updates = max(1, cfg.total_steps // cfg.ppo.batch_size)
        on_update = None
        if progress is not None:
            on_update = lambda u, s, st: progress(u, total_updates, s, st)  # noqa: E731
        key = run_key(env=env_id, backend=backend, method=f"transfer-{method}", seed=seed,
                      config_hash=config_hash(config), demos_sha256=reward_id)
        store, state = RunCheckpoints.open(registry.root / "checkpoints", key, resume=resume)
        try:
            result = train_ppo(env=train_env, eval_env=curve_env, reward_fn=reward_fn, cfg=cfg.ppo,
                               total_steps=cfg.total_steps, seed=seed, eval_every=cfg.eval_every, agent=agent,
                               on_update=on_update, checkpoint=store.checkpoint(checkpoint_every or cfg.eval_every, state))
        except BaseException:
            store.release()  # the snapshots stay for a resume
            raise
        agent, env_steps = result.agent, result.steps
        curve += result.curve
    elif progress is not None:
        progress(0, 1, 0, {})
    assert agent is not None and agent_ppo is not None

    final = evaluate(final_env, agent, seed=seed + FINAL_EVAL_SEED)
    metrics = {"distance": final.mean, "distance_se": final.stderr, "success_rate": final.success_rate,
               "episodes": float(episodes), "env_steps": float(env_steps)}
    info = {"mode": mode, "dist": dist, "reward": reward_id, "agent_ppo": agent_ppo.model_dump(mode="json"),
            "metric_name": env_class(env_id).metric_name, "env_steps": env_steps,
            "wall_seconds": round(time.perf_counter() - start, 1)}
    if gt is not None:
        info["gt_reward"] = gt
    if trained is not None:
        info["policy_from"] = trained.id  # trained there; only the final evaluation ran here
    files = {POLICY_FILE: agent.to_bytes()} if cfg is not None else {}
    meta = registry.register("transfer", env=env_id, method=method, config=config, seed=seed, metrics=metrics,
                             curve=curve, parent=None if parent is None else parent.id, info=info, files=files)
    if store is not None:  # registered: the run's snapshots are no longer needed
        store.finish()
    return TransferOutcome(meta=meta, metrics=meta.metrics, curve=curve, agent=agent)


def find_transfer(registry: Registry, *, reward_id: str, env_id: str, config: dict[str, Any], seed: int) -> ArtefactMeta | None:
    """The latest registered transfer of ``reward_id`` (or gt name) with this config and seed, if any."""
    parent = None if reward_id in GT_REWARDS else reward_id
    hits = [m for m in registry.find("transfer", env=env_id, config=config, seed=seed) if m.parent == parent]
    return hits[-1] if hits else None

"""The library API behind the CLI: every command is one function here, and tests call them directly.

This layer does the IO (demo files, the registry, expert caches); methods and RL stay pure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import torch

from bcirl_cli.artefacts import ArtefactMeta
from bcirl_cli.config import TrainConfig, preset
from bcirl_cli.demos import DemoSet, Episode, read_demos, write_demos
from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.base import Demos, MethodResult, Progress
from bcirl_cli.registry import Registry
from bcirl_cli.rl.ppo import Agent, train_ppo

OnUpdate = Callable[[int, int, dict[str, float]], None]


def set_determinism(threads: int = 1) -> None:
    """One intra-op thread: the small matrices here gain nothing from more, and results repeat."""
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True, warn_only=True)


# -- experts and demos ----------------------------------------------------------------------------
def train_expert(
    env_id: str, *, seed: int, cfg: TrainConfig | None = None, cache_dir: Path | None = None,
    on_update: OnUpdate | None = None, backend: str = "torch",
) -> tuple[Agent, dict[str, Any]]:
    """PPO on the env's hand-engineered dense reward; cached by (env, backend, seed, config) when asked."""
    cfg = cfg or preset(env_id, "expert")  # type: ignore[assignment]
    assert isinstance(cfg, TrainConfig)
    from bcirl_cli.artefacts import config_hash

    tag = env_id if backend == "torch" else f"{env_id}-{backend}"  # torch keys unchanged
    key = f"{tag}-s{seed}-{config_hash(cfg)[:12]}.pt"
    cached = cache_dir / key if cache_dir is not None else None
    agent = Agent.create(obs_dim=env_class(env_id).obs_dim, act_dim=env_class(env_id).act_dim, cfg=cfg.ppo, seed=seed)
    if cached is not None and cached.is_file():
        agent.load_state(torch.load(cached, weights_only=True))
        return agent, {"cached": str(cached), "config": cfg.model_dump(mode="json"), "backend": backend}
    env = make_env(env_id, num_envs=cfg.ppo.num_envs, dist="train", seed=seed, backend=backend)
    eval_env = make_env(env_id, num_envs=cfg.eval_episodes, dist="train", seed=seed + 1, backend=backend)
    result = train_ppo(env=env, eval_env=eval_env, reward_fn=None, cfg=cfg.ppo, total_steps=cfg.total_steps,
                       seed=seed, eval_every=cfg.eval_every, agent=agent, on_update=on_update)
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_suffix(".tmp")
        tmp.write_bytes(result.agent.to_bytes())
        tmp.replace(cached)
    return result.agent, {"config": cfg.model_dump(mode="json"), "expert_train_distance": result.final.mean,
                          "backend": backend}


def record_episodes(
    env_id: str, agent: Agent, *, num: int, seed: int, dist: str = "train", backend: str = "torch"
) -> tuple[list[Episode], torch.Tensor]:
    """Deterministic expert episodes and their final task metric; stored actions are the
    commands clipped to [-1, 1]."""
    env = make_env(env_id, num_envs=num, dist=dist, seed=seed, backend=backend)
    env.stratified = True  # one episode per start mode in turn (pointmass: per start angle)
    obs = env.reset_torch(seed)
    cols: dict[str, list[torch.Tensor]] = {k: [] for k in ("obs", "act", "mean", "next", "rew")}
    with torch.no_grad():
        for _ in range(env.horizon):
            mean, _ = agent.actor(agent.actor_params, obs)
            action = mean.clamp(-1.0, 1.0)
            step = env.step_torch(action)
            for k, v in zip(cols, (obs, action, mean, step.obs, step.reward)):
                cols[k].append(v)
            obs = step.obs
    stacked = {k: torch.stack(v, dim=1) for k, v in cols.items()}  # (num, T, ...)
    # an env whose episodes can end early (gym envs: termination) says where each did
    variable = getattr(env, "variable_length", False)
    lengths = env.ended_at.tolist() if variable else [env.horizon] * num
    episodes = []
    for i, n in enumerate(lengths):
        terminals = torch.zeros(n, dtype=torch.bool)
        terminals[-1] = bool(env.terminated[i]) if variable else True  # gym: ended by the env, not its time limit
        episodes.append(Episode(observations=stacked["obs"][i, :n], actions=stacked["act"][i, :n],
                                next_observations=stacked["next"][i, :n], rewards=stacked["rew"][i, :n],
                                terminals=terminals, policy_means=stacked["mean"][i, :n]))
    return episodes, step.info["distance"]


def collect_demos(
    env_id: str, *, num: int, seed: int, out: Path, cache_dir: Path | None = None, on_update: OnUpdate | None = None,
    backend: str = "torch", cfg: TrainConfig | None = None,
) -> DemoSet:
    """Train (or reuse) the expert, record ``num`` deterministic train-distribution episodes, write HDF5."""
    if num < 1:
        raise BcirlError(f"--num must be at least 1, got {num}")
    env_class(env_id)  # unknown env -> clear error before any training
    from bcirl_cli.artefacts import check_writable

    check_seed(seed)
    for folder, what in ((Path(out).parent, "--out"), *(((cache_dir, "expert cache"),) if cache_dir else ())):
        check_writable(folder, what)
    agent, expert_info = train_expert(env_id, seed=seed, cfg=cfg, cache_dir=cache_dir, on_update=on_update,
                                      backend=backend)
    episodes, final = record_episodes(env_id, agent, num=num, seed=seed + 7, backend=backend)
    cls = env_class(env_id)
    # the metric named by the env: mean final distance, or the success rate (Fetch)
    metric = (final < cls.success_threshold).float().mean() if cls.metric_name == "success rate" else final.mean()
    expert_info = {**expert_info, "demo_final_distance": float(final.mean())}
    demo_set = DemoSet.build(episodes, env_id=env_id, dist="train", seed=seed, expert_metric=float(metric),
                             expert_metric_name=cls.metric_name, expert=expert_info)
    write_demos(out, demo_set)
    return read_demos(out, env=env_id)


def default_demos(env_id: str) -> Path:
    import re

    return Path("demos") / f"{re.sub(r'[^A-Za-z0-9._-]+', '-', env_id).strip('-')}.h5"


def load_demos(path: Path, env_id: str) -> tuple[DemoSet, Demos]:
    ds = read_demos(path, env=env_id)
    t = ds.transitions()
    return ds, Demos(obs=t["obs"], actions=t["actions"], next_obs=t["next_obs"])


# -- reward learning --------------------------------------------------------------------------------
@dataclass
class LearnOutcome:
    meta: ArtefactMeta
    metrics: dict[str, float | None]
    result: MethodResult  # the in-memory reward / policy that was registered
    resumed_from: int | None = None  # the iteration a killed run's checkpoint continued from


def method_config(env_id: str, method: str, *, steps: int | None = None, cfg: Any = None,
                  inner_updates: int | None = None, overrides: Sequence[str] = ()) -> Any:
    """The config a run uses: ``cfg`` or the preset, with the KEY=VALUE ``overrides`` (``--set``),
    then BC-IRL's K (``inner_updates``) and ``steps`` as its env-step budget, all checked."""
    from bcirl_cli.config import BCIRLConfig, env_steps_per_iteration, with_overrides
    from bcirl_cli.methods import method_spec
    from bcirl_cli.rl.reward_inputs import check_reward_input

    spec = method_spec(method)
    if method == "maxent":  # say why it cannot run rather than "no preset"
        from bcirl_cli.methods.maxent import grid_box

        grid_box(env_id, env_class(env_id).obs_dim)
    cfg = cfg or preset(env_id, method)
    if not isinstance(cfg, spec.config):
        raise BcirlError(f"method {method!r} needs a {spec.config.__name__}, got {type(cfg).__name__}")
    cfg = with_overrides(cfg, overrides)
    if inner_updates is not None:
        if not isinstance(cfg, BCIRLConfig):
            raise BcirlError(f"--inner-updates applies to --method bcirl only, not {method!r}")
        if inner_updates < 1:
            raise BcirlError(f"--inner-updates must be at least 1, got {inner_updates}")
        cfg = cfg.model_copy(update={"inner_updates": inner_updates})
    inputs = getattr(cfg, "reward_inputs", "obs")
    try:
        check_reward_input(inputs, env_id=env_id, obs_dim=env_class(env_id).obs_dim)
    except ValueError as e:
        raise BcirlError(f"reward_inputs: {e}") from None
    per_iteration = env_steps_per_iteration(cfg)
    if steps is not None:
        if per_iteration == 0:
            raise BcirlError(f"--steps: method {method!r} takes no env steps while learning (its budget is "
                             f"{cfg.iterations} gradient iterations)")
        if steps < per_iteration:
            raise BcirlError(f"--steps {steps} is less than one iteration ({per_iteration} env steps)")
        cfg = cfg.model_copy(update={"total_steps": steps})
    return cfg


def learn_reward(
    *,
    env_id: str,
    method: str,
    registry: Registry,
    demos_path: Path | None = None,
    steps: int | None = None,
    seed: int = 0,
    cfg: Any = None,
    backend: str = "torch",
    progress: Progress | None = None,
    resume: bool = False,
    checkpoint_every: int | None = None,
) -> LearnOutcome:
    """Learn with ``method`` and register what it produces: a reward ``r<N>`` (with the policy
    trained alongside it as ``policy.pt``, if any) or, for pure imitation, a policy ``p<N>``.

    Snapshots go to a folder of this run alone every ``checkpoint_every`` iterations (default: the
    config's ``checkpoint_every``, else its ``eval_every``); with ``resume`` the run continues from
    the last snapshot a killed run with the same key left, and ends with the same bytes."""
    from bcirl_cli.artefacts import config_hash
    from bcirl_cli.checkpoints import RunCheckpoints, run_key
    from bcirl_cli.methods import method_spec

    spec = method_spec(method)
    env_class(env_id)
    check_seed(seed)
    demos_path = demos_path or default_demos(env_id)
    demo_set, demos = load_demos(demos_path, env_id)
    cfg = method_config(env_id, method, steps=steps, cfg=cfg)
    ckpt_base = registry.root / "checkpoints"
    registry.preflight(also_writable=[ckpt_base])  # before any training: a bad index costs nothing
    ppo = getattr(cfg, "ppo", None)
    env = make_env(env_id, num_envs=ppo.num_envs if ppo is not None else 1, dist="train", seed=seed, backend=backend)
    eval_env = make_env(env_id, num_envs=getattr(cfg, "eval_episodes", 100), dist="train", seed=seed + 1,
                        backend=backend)
    key = run_key(env=env_id, backend=backend, method=method, seed=seed, config_hash=config_hash(cfg),
                  demos_sha256=demo_set.sha256)
    store, state = RunCheckpoints.open(ckpt_base, key, resume=resume)
    every = checkpoint_every or getattr(cfg, "checkpoint_every", None) or cfg.eval_every
    checkpoint = store.checkpoint(every, state)

    start = time.perf_counter()
    try:
        result = spec.learn()(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seed=seed, progress=progress,
                              checkpoint=checkpoint)
    except BaseException:
        store.release()  # the snapshots stay for --resume
        raise
    files = {} if result.agent is None else {"policy.pt": result.agent.to_bytes()}
    # wall time is lineage, not config: it depends on the machine and what else was running
    info: dict[str, Any] = {"env_steps": result.env_steps, "backend": backend, "method_label": spec.label,
                            "wall_seconds": round(time.perf_counter() - start, 1)}
    if method == "gail":
        info["pseudo_reward"] = True  # the discriminator logit: GAIL is judged by its policy
    common = dict(env=env_id, method=method, config=cfg, seed=seed, metrics=result.metrics, curve=result.curve,
                  demos=str(demos_path), demos_sha256=demo_set.sha256, files=files, info=info)
    if spec.produces == "policy":
        assert result.agent is not None and result.reward is None
        meta = registry.register("policy", **common)
    else:
        assert result.reward is not None
        meta = registry.register("reward", reward=result.reward, **common)
    store.finish()
    return LearnOutcome(meta=meta, metrics=result.metrics, result=result, resumed_from=checkpoint.resumed_from)


def pending_checkpoint(registry: Registry, *, env_id: str, method: str, seed: int, cfg: Any, backend: str,
                       demos_path: Path) -> int | None:
    """The iteration a killed run of exactly this run left a checkpoint at (for a --resume hint)."""
    from bcirl_cli.artefacts import config_hash
    from bcirl_cli.checkpoints import RunCheckpoints, run_key

    from bcirl_cli.demos import sha256_file

    key = run_key(env=env_id, backend=backend, method=method, seed=seed, config_hash=config_hash(cfg),
                  demos_sha256=sha256_file(demos_path))
    return RunCheckpoints.pending(registry.root / "checkpoints", key)


#: seeds are stored as SQLite INTEGERs and seed torch generators: 0 <= seed < 2^63
SEED_LIMIT = 2**63


def check_seed(seed: int, what: str = "--seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT:
        raise BcirlError(f"{what} must be an integer with 0 <= seed < 2^63, got {seed!r}")
    return seed

"""Demos from an expert: PPO on the env's hand-engineered reward (cached by env, backend, seed and
config), its deterministic train-distribution episodes recorded to HDF5. This layer does the IO;
methods and RL stay pure."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import torch

from bcirl_cli.config import TrainConfig
from bcirl_cli.demos.hdf5 import read_demos, write_demos
from bcirl_cli.demos.layout import MAX_EPISODES, DemoSet, Episode
from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.loop import Progress
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.train import train_ppo
from bcirl_cli.runs.checks import check_backend, check_seed


def train_expert(
    env_id: str,
    *,
    seed: int,
    cfg: TrainConfig | None = None,
    cache_dir: Path | None = None,
    progress: Progress | None = None,
    backend: str = "torch",
) -> tuple[Agent, dict[str, Any]]:
    """PPO on the env's hand-engineered dense reward; cached by (env, backend, seed, config) when asked."""
    expert = cfg or preset(env_id, "expert")
    assert isinstance(expert, TrainConfig)
    cfg = expert
    from bcirl_cli.registry.artefacts import config_hash

    tag = env_id if backend == "torch" else f"{env_id}-{backend}"  # torch keys unchanged
    key = f"{tag}-s{seed}-{config_hash(cfg)[:12]}.pt"
    cached = cache_dir / key if cache_dir is not None else None
    seeds = Seeds(seed)
    agent = Agent.create(
        obs_dim=env_class(env_id).obs_dim, act_dim=env_class(env_id).act_dim, cfg=cfg.ppo, seed=seeds.policy_init
    )
    if cached is not None and cached.is_file():
        agent.load_state(torch.load(cached, weights_only=True))
        return agent, {"cached": str(cached), "config": cfg.model_dump(mode="json"), "backend": backend}
    env = make_env(env_id, num_envs=cfg.ppo.num_envs, dist="train", seed=seeds.train_env, backend=backend)
    eval_env = make_env(env_id, num_envs=cfg.eval_episodes, dist="train", seed=seeds.curve_env, backend=backend)
    result = train_ppo(
        env=env,
        eval_env=eval_env,
        reward_fn=None,
        cfg=cfg.ppo,
        total_steps=cfg.total_steps,
        seeds=seeds,
        eval_every=cfg.eval_every,
        agent=agent,
        progress=progress,
    )
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_suffix(".tmp")
        tmp.write_bytes(result.agent.to_bytes())
        tmp.replace(cached)
    return result.agent, {
        "config": cfg.model_dump(mode="json"),
        "expert_train_distance": result.final.mean,
        "backend": backend,
    }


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
    variable = env.variable_length
    lengths = env.ended_at.tolist() if variable else [env.horizon] * num
    episodes = []
    for i, n in enumerate(lengths):
        terminals = torch.zeros(n, dtype=torch.bool)
        terminals[-1] = bool(env.terminated[i]) if variable else True  # gym: ended by the env, not its time limit
        episodes.append(
            Episode(
                observations=stacked["obs"][i, :n],
                actions=stacked["act"][i, :n],
                next_observations=stacked["next"][i, :n],
                rewards=stacked["rew"][i, :n],
                terminals=terminals,
                policy_means=stacked["mean"][i, :n],
            )
        )
    return episodes, step.info["distance"]


@dataclass(frozen=True)
class CollectPlan:
    """A checked demo-collection request (no expert trained yet)."""

    env_id: str
    num: int
    seed: int
    out: Path
    cache_dir: Path | None
    backend: str
    expert: TrainConfig

    @property
    def iterations(self) -> int:
        return self.expert.outer_iterations


def prepare_collect(
    env_id: str,
    *,
    num: int,
    seed: int,
    out: Path | None = None,
    cache_dir: Path | None = None,
    backend: str = "torch",
    overrides: Sequence[str] = (),
) -> CollectPlan:
    from bcirl_cli.registry.artefacts import check_writable

    if not 1 <= num <= MAX_EPISODES:  # a file beyond the bound would not read back
        raise BcirlError(f"must be between 1 and {MAX_EPISODES:,} episodes, got {num}", field="num")
    check_seed(seed)
    check_backend(env_id, backend)  # and the env: clear errors before any training
    out = Path(out) if out is not None else demos_out(env_id)
    for folder, what in ((out.parent, "out"), *(((cache_dir, "expert cache"),) if cache_dir else ())):
        check_writable(folder, what)
    from bcirl_cli.config import with_overrides

    expert = with_overrides(preset(env_id, "expert"), overrides)
    assert isinstance(expert, TrainConfig)
    return CollectPlan(env_id=env_id, num=num, seed=seed, out=out, cache_dir=cache_dir, backend=backend, expert=expert)


def collect_demos(plan: CollectPlan, *, progress: Progress | None = None) -> DemoSet:
    """Train (or reuse) the expert, record ``num`` deterministic train-distribution episodes, write HDF5."""
    env_id, seed, backend, out = plan.env_id, plan.seed, plan.backend, plan.out
    agent, expert_info = train_expert(
        env_id, seed=seed, cfg=plan.expert, cache_dir=plan.cache_dir, progress=progress, backend=backend
    )
    episodes, final = record_episodes(env_id, agent, num=plan.num, seed=Seeds(seed).demo_record, backend=backend)
    cls = env_class(env_id)
    # the metric named by the env: mean final distance, or the success rate (Fetch)
    metric = (final < cls.success_threshold).float().mean() if cls.metric_name == "success rate" else final.mean()
    expert_info = {**expert_info, "demo_final_distance": float(final.mean())}
    demo_set = DemoSet.build(
        episodes,
        env_id=env_id,
        dist="train",
        seed=seed,
        expert_metric=float(metric),
        expert_metric_name=cls.metric_name,
        expert=expert_info,
    )
    write_demos(out, demo_set)
    return read_demos(out, env=env_id)


def demos_out(env_id: str) -> Path:
    """Where ``collect-demos`` writes by default (and ``reproduce`` records missing demos): the
    working folder's ``demos/ENV.h5``."""
    import re

    return Path("demos") / f"{re.sub(r'[^A-Za-z0-9._-]+', '-', env_id).strip('-')}.h5"  # gym:ID[k=v] -> gym-ID-k-v


def shipped_demos(env_id: str) -> Path | None:
    """The package's own demos of the env (package data, found from any folder), if it ships some."""
    from bcirl_cli.util import shipped_data

    path = shipped_data("demos") / demos_out(env_id).name
    return path if path.is_file() else None


def default_demos(env_id: str) -> Path:
    """The demos a run reads when none are named: your own ``demos/ENV.h5`` in the working folder
    where it exists, else the shipped file, else that working-folder path (its absence is the error)."""
    own, shipped = demos_out(env_id), shipped_demos(env_id)
    return shipped if shipped is not None and not own.is_file() else own


def demos_choice(env_id: str, path: Path) -> str:
    """One line for the log: which demos ``default_demos`` chose, and why."""
    shipped = shipped_demos(env_id)
    if shipped is not None and path.is_file() and path.resolve() == shipped.resolve():
        return f"demos: the shipped {shipped.name} ({shipped})"
    if shipped is not None:
        return f"demos: {path} from the working folder, used before the shipped {shipped.name}"
    return f"demos: {path} from the working folder"

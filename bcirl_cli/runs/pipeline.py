"""The library API behind the CLI: every command is one function here, and tests call them directly.

This layer does the IO (demo files, the registry, expert caches); methods and RL stay pure.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import torch

from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.config import TrainConfig
from bcirl_cli.presets import preset
from bcirl_cli.demos.hdf5 import DemoSet, Episode, read_demos, write_demos
from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.loop import Progress
from bcirl_cli.rl.ppo import Agent
from bcirl_cli.rl.train import train_ppo
from bcirl_cli.rl.seeds import Seeds

if TYPE_CHECKING:
    from bcirl_cli.methods import MethodSpec

def set_determinism(threads: int = 1) -> None:
    """One intra-op thread: the small matrices here gain nothing from more, and results repeat."""
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True, warn_only=True)
    from bcirl_cli.rl.ppo import CRITIC_THREAD_MODES

    mode = os.environ.get("BCIRL_CRITIC_THREAD", "auto")  # read by every PPO update: checked before any
    if mode not in CRITIC_THREAD_MODES:
        raise BcirlError(f"environment variable BCIRL_CRITIC_THREAD is {mode!r}; choose one of "
                         f"{', '.join(CRITIC_THREAD_MODES)}")


# -- experts and demos ----------------------------------------------------------------------------
def train_expert(
    env_id: str, *, seed: int, cfg: TrainConfig | None = None, cache_dir: Path | None = None,
    progress: Progress | None = None, backend: str = "torch",
) -> tuple[Agent, dict[str, Any]]:
    """PPO on the env's hand-engineered dense reward; cached by (env, backend, seed, config) when asked."""
    cfg = cfg or preset(env_id, "expert")  # type: ignore[assignment]
    assert isinstance(cfg, TrainConfig)
    from bcirl_cli.registry.artefacts import config_hash

    tag = env_id if backend == "torch" else f"{env_id}-{backend}"  # torch keys unchanged
    key = f"{tag}-s{seed}-{config_hash(cfg)[:12]}.pt"
    cached = cache_dir / key if cache_dir is not None else None
    seeds = Seeds(seed)
    agent = Agent.create(obs_dim=env_class(env_id).obs_dim, act_dim=env_class(env_id).act_dim, cfg=cfg.ppo,
                         seed=seeds.policy_init)
    if cached is not None and cached.is_file():
        agent.load_state(torch.load(cached, weights_only=True))
        return agent, {"cached": str(cached), "config": cfg.model_dump(mode="json"), "backend": backend}
    env = make_env(env_id, num_envs=cfg.ppo.num_envs, dist="train", seed=seeds.train_env, backend=backend)
    eval_env = make_env(env_id, num_envs=cfg.eval_episodes, dist="train", seed=seeds.curve_env, backend=backend)
    result = train_ppo(env=env, eval_env=eval_env, reward_fn=None, cfg=cfg.ppo, total_steps=cfg.total_steps,
                       seeds=seeds, eval_every=cfg.eval_every, agent=agent, progress=progress)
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
        from bcirl_cli.rl.loop import iterations_for

        return iterations_for(self.expert.total_steps, self.expert.ppo.batch_size)


def prepare_collect(env_id: str, *, num: int, seed: int, out: Path | None = None, cache_dir: Path | None = None,
                    backend: str = "torch", overrides: Sequence[str] = ()) -> CollectPlan:
    from bcirl_cli.registry.artefacts import check_writable

    if num < 1:
        raise BcirlError(f"must be at least 1, got {num}", field="num")
    check_seed(seed)
    check_backend(env_id, backend)  # and the env: clear errors before any training
    out = Path(out) if out is not None else default_demos(env_id)
    for folder, what in ((out.parent, "out"), *(((cache_dir, "expert cache"),) if cache_dir else ())):
        check_writable(folder, what)
    from bcirl_cli.config import with_overrides

    expert = with_overrides(preset(env_id, "expert"), overrides)
    assert isinstance(expert, TrainConfig)
    return CollectPlan(env_id=env_id, num=num, seed=seed, out=out, cache_dir=cache_dir, backend=backend, expert=expert)


def collect_demos(plan: CollectPlan, *, progress: Progress | None = None) -> DemoSet:
    """Train (or reuse) the expert, record ``num`` deterministic train-distribution episodes, write HDF5."""
    env_id, seed, backend, out = plan.env_id, plan.seed, plan.backend, plan.out
    agent, expert_info = train_expert(env_id, seed=seed, cfg=plan.expert, cache_dir=plan.cache_dir, progress=progress,
                                      backend=backend)
    episodes, final = record_episodes(env_id, agent, num=plan.num, seed=Seeds(seed).demo_record, backend=backend)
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

    return Path("demos") / f"{re.sub(r'[^A-Za-z0-9._-]+', '-', env_id).strip('-')}.h5"  # gym:ID[k=v] -> gym-ID-k-v


def load_demos(path: Path, env_id: str, *, num_demos: int | None = None) -> tuple[DemoSet, Demos]:
    """The demo file and its transitions; with ``num_demos``, those of its first N episodes only
    (the file, its sha256 and N are the run's lineage, so the subset is named by them)."""
    ds = read_demos(path, env=env_id)
    t = select_episodes(ds, num_demos, path=path).transitions()
    return ds, Demos(obs=t["obs"], actions=t["actions"], next_obs=t["next_obs"])


def select_episodes(ds: DemoSet, num_demos: int | None, *, path: Path) -> DemoSet:
    """The first ``num_demos`` episodes of ``ds`` (all of them for None); a clear error past the end."""
    if num_demos is None:
        return ds
    have = len(ds.episodes)
    if num_demos > have:
        raise BcirlError(f"{num_demos} is more than the {have} episode(s) in {path}", field="num_demos")
    if num_demos == have:
        return ds
    return DemoSet(episodes=ds.episodes[:num_demos], attrs=ds.attrs.model_copy(update={"num_episodes": num_demos}),
                   path=ds.path, sha256=ds.sha256)


# -- reward learning --------------------------------------------------------------------------------
@dataclass
class LearnOutcome:
    meta: ArtefactMeta
    metrics: dict[str, float | None]
    result: MethodResult  # the in-memory reward / policy that was registered
    resumed_from: int | None = None  # the iteration a killed run's checkpoint continued from


@dataclass(frozen=True)
class LearnPlan:
    """A checked learning run: everything ``learn_reward`` needs, validated once (no work done yet)."""

    env_id: str
    method: MethodSpec
    cfg: Any  # the method's config, as it will be recorded
    seed: int
    backend: str
    demos_path: Path
    demo_set: DemoSet
    demos: Demos

    @property
    def iterations(self) -> int:
        return self.method.iterations(self.cfg)

    @property
    def key(self) -> str:
        """Names this run's checkpoint folder: equal runs share it, others never do."""
        from bcirl_cli.registry.artefacts import config_hash
        from bcirl_cli.registry.checkpoints import run_key

        return run_key(env=self.env_id, backend=self.backend, method=self.method.name, seed=self.seed,
                       config_hash=config_hash(self.cfg, observing=True), demos_sha256=self.demo_set.sha256)


def prepare_learn(
    *, env_id: str, method: str, demos_path: Path | None = None, steps: int | None = None, seed: int = 0,
    cfg: Any = None, inner_updates: int | None = None, overrides: Sequence[str] = (), backend: str = "torch",
    check_demos: bool = True,
) -> LearnPlan:
    """Check a learning request and build its config: ``cfg`` or the preset, with the KEY=VALUE
    ``overrides``, then K (``inner_updates``) and ``steps`` as the env-step budget; the demos are
    read and checked against the env. BcirlError naming the field when anything is wrong."""
    from bcirl_cli.config import with_overrides
    from bcirl_cli.methods import method_spec
    from bcirl_cli.rl.reward_inputs import check_reward_input

    spec = method_spec(method)
    cls = env_class(env_id)
    check_seed(seed)
    check_backend(env_id, backend)
    spec.check_env(env_id, cls.obs_dim)
    cfg = cfg or preset(env_id, method)
    if not isinstance(cfg, spec.config):
        raise BcirlError(f"method {method!r} needs a {spec.config.__name__}, got {type(cfg).__name__}", field="cfg")
    cfg = with_overrides(cfg, overrides)
    fields = spec.config.model_fields
    if inner_updates is not None:
        if "inner_updates" not in fields:
            raise BcirlError(f"applies to methods with differentiable inner updates (bcirl), not {method!r}",
                             field="inner_updates")
        if inner_updates < 1:
            raise BcirlError(f"must be at least 1, got {inner_updates}", field="inner_updates")
        cfg = cfg.model_copy(update={"inner_updates": inner_updates})
    if "reward_inputs" in fields:
        try:
            check_reward_input(cfg.reward_inputs, env_id=env_id, obs_dim=cls.obs_dim)
        except ValueError as e:
            raise BcirlError(str(e), field="reward_inputs") from None
    if steps is not None:
        per_iteration = spec.steps_per_iteration(cfg)
        if per_iteration == 0:
            raise BcirlError(f"method {method!r} takes no env steps while learning (its budget is "
                             f"{cfg.iterations} gradient iterations)", field="steps")
        if steps < per_iteration:
            raise BcirlError(f"{steps} is less than one iteration ({per_iteration} env steps)", field="steps")
        cfg = cfg.model_copy(update={"total_steps": steps})
    demos_path = Path(demos_path) if demos_path is not None else default_demos(env_id)
    if not check_demos:  # the caller makes the demos next (from a Minari dataset) and plans again
        return None  # type: ignore[return-value]
    demo_set, demos = load_demos(demos_path, env_id, num_demos=getattr(cfg, "num_demos", None))
    return LearnPlan(env_id=env_id, method=spec, cfg=cfg, seed=seed, backend=backend, demos_path=demos_path,
                     demo_set=demo_set, demos=demos)


def learn_reward(
    plan: LearnPlan,
    *,
    registry: Registry,
    progress: Progress | None = None,
    resume: bool = False,
    checkpoint_every: int | None = None,
) -> LearnOutcome:
    """Run ``plan`` and register what it produces: a reward ``r<N>`` (with the policy trained
    alongside it as ``policy.pt``, if any) or, for pure imitation, a policy ``p<N>``.

    Snapshots go to a folder of this run alone every ``checkpoint_every`` iterations (default: the
    config's ``checkpoint_every``, else its ``eval_every``); with ``resume`` the run continues from
    the last snapshot a killed run of the same plan left, and ends with the same bytes."""
    from bcirl_cli.registry.checkpoints import RunCheckpoints

    spec, cfg, seeds = plan.method, plan.cfg, Seeds(plan.seed)
    ckpt_base = registry.root / "checkpoints"
    registry.preflight(also_writable=[ckpt_base])  # before any training: a bad index costs nothing
    env, eval_env = _learning_envs(plan, seeds)
    store, state = RunCheckpoints.open(ckpt_base, plan.key, resume=resume)
    every = checkpoint_every or getattr(cfg, "checkpoint_every", None) or cfg.eval_every
    checkpoint = store.checkpoint(every, state)

    start = time.perf_counter()
    probe = reward_probe(plan)
    try:
        result = spec.learn(env=env, eval_env=eval_env, demos=plan.demos, cfg=cfg, seeds=seeds, progress=progress,
                            checkpoint=checkpoint, **({} if probe is None else {"probe": probe}))
    except BaseException:
        store.release()  # the snapshots stay for --resume
        raise
    meta = _register(plan, result, registry=registry, wall_seconds=time.perf_counter() - start)
    store.finish()
    return LearnOutcome(meta=meta, metrics=result.metrics, result=result, resumed_from=checkpoint.resumed_from)


def learn_rewards(
    plans: Sequence[LearnPlan], *, registry: Registry, progress: Progress | None = None
) -> list[LearnOutcome]:
    """Several seeds of one run in one process, each registered as its own artefact.

    A method whose entry has ``learn_seeds`` trains them side by side as one batched computation
    (``rl.stack``: each seed's bytes are those of its own run, which its info records as
    ``stacked_with``); any other runs them one after another. Such a stack takes no checkpoints.
    """
    from bcirl_cli.registry.artefacts import config_hash

    first = plans[0]
    run = lambda p: (p.env_id, p.method.name, config_hash(p.cfg, observing=True), p.backend, p.demo_set.sha256)  # noqa: E731
    if any(run(p) != run(first) for p in plans) or len({p.seed for p in plans}) != len(plans):
        raise ValueError("learn_rewards takes plans that differ in their seeds only, each seed once")
    spec = first.method
    if not spec.stacks(first.cfg) or len(plans) == 1:
        return [learn_reward(p, registry=registry, progress=progress) for p in plans]
    registry.preflight()
    seeds = [Seeds(p.seed) for p in plans]
    pairs = [_learning_envs(p, s) for p, s in zip(plans, seeds)]
    start = time.perf_counter()
    results = spec.learn_seeds(envs=[e for e, _ in pairs], eval_envs=[v for _, v in pairs], demos=first.demos,
                               cfg=first.cfg, seeds=seeds, progress=progress)
    wall = time.perf_counter() - start
    stacked_with = [p.seed for p in plans]
    return [LearnOutcome(meta=_register(p, r, registry=registry, wall_seconds=wall, stacked_with=stacked_with),
                         metrics=r.metrics, result=r) for p, r in zip(plans, results)]


def reward_probe(plan: LearnPlan) -> Any:
    """The run's reward probe (``rl.probe``), or None when its config has none: ``bcirl transfer
    --dist train`` of the reward as it is, with the plan's seed and the PPO settings a transfer of
    the reward takes (the method's own, or the env's transfer preset)."""
    cfg = plan.cfg
    if getattr(cfg, "probe_every", None) is None:
        return None
    from bcirl_cli.rl.probe import Probe
    from bcirl_cli.runs.transfer import method_ppo, train_config

    ppo = method_ppo(plan.method.name, cfg.model_dump(mode="json")) or train_config(plan.env_id).ppo
    return Probe(every=cfg.probe_every, steps=cfg.probe_steps, episodes=cfg.probe_episodes, ppo=ppo, seed=plan.seed)


def _learning_envs(plan: LearnPlan, seeds: Seeds) -> tuple[Any, Any]:
    cfg, fields = plan.cfg, plan.method.config.model_fields
    num_envs = cfg.ppo.num_envs if "ppo" in fields else 1
    eval_episodes = cfg.eval_episodes if "eval_episodes" in fields else 100  # unused then
    env = make_env(plan.env_id, num_envs=num_envs, dist="train", seed=seeds.train_env, backend=plan.backend)
    eval_env = make_env(plan.env_id, num_envs=eval_episodes, dist="train", seed=seeds.curve_env,
                        backend=plan.backend)
    return env, eval_env


def _register(plan: LearnPlan, result: MethodResult, *, registry: Registry, wall_seconds: float,
              stacked_with: list[int] | None = None) -> ArtefactMeta:
    """Register what a run of ``plan`` produced: a reward (with its policy, if any) or a policy."""
    spec, cfg = plan.method, plan.cfg
    files = {} if result.agent is None else {"policy.pt": result.agent.to_bytes()}
    # wall time is lineage, not config: it depends on the machine and what else was running
    info: dict[str, Any] = {"env_steps": result.env_steps, "backend": plan.backend, "method_label": spec.label,
                            "wall_seconds": round(wall_seconds, 1), "demo_transitions": len(plan.demos), **spec.info}
    if stacked_with is not None:  # trained side by side with these seeds; wall_seconds is the stack's
        info["stacked_with"] = stacked_with
    common = dict(env=plan.env_id, method=spec.name, config=cfg, seed=plan.seed, metrics=result.metrics,
                  curve=result.curve, demos=str(plan.demos_path), demos_sha256=plan.demo_set.sha256, files=files,
                  info=info)
    from bcirl_cli.runs.variants import identify

    if (named := identify(plan.env_id, spec.name, cfg)) is not None:
        info["variant"] = named  # lineage: the named variant this config is (variants.py)
    if spec.produces == "policy":
        assert result.agent is not None and result.reward is None
        return registry.register("policy", **common)
    assert result.reward is not None
    return registry.register("reward", reward=result.reward, **common)


def pending_checkpoint(registry: Registry, plan: LearnPlan) -> int | None:
    """The iteration a killed run of exactly this plan left a checkpoint at (for a --resume hint)."""
    from bcirl_cli.registry.checkpoints import RunCheckpoints

    return RunCheckpoints.pending(registry.root / "checkpoints", plan.key)


#: seeds are stored as SQLite INTEGERs and seed torch generators: 0 <= seed < 2^63
SEED_LIMIT = 2**63


def check_seed(seed: int, field: str = "seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT:
        raise BcirlError(f"must be an integer with 0 <= seed < 2^63, got {seed!r}", field=field)
    return seed


def parse_seeds(text: str, field: str = "seeds") -> list[int]:
    """``"0,1,2"`` -> [0, 1, 2]: distinct seeds, each as ``check_seed`` wants it."""
    try:
        seeds = [int(part) for part in text.split(",")]
    except ValueError:
        raise BcirlError(f"wants comma-separated integer seeds such as 0,1,2, got {text!r}", field=field) from None
    if len(set(seeds)) != len(seeds):
        raise BcirlError(f"lists a seed twice: {text!r}", field=field)
    return [check_seed(s, field) for s in seeds]


def check_backend(env_id: str, backend: str, field: str = "backend") -> None:
    cls = env_class(env_id)
    if backend not in cls.backends:
        raise BcirlError(f"env {env_id!r} has no backend {backend!r}; choose one of {', '.join(cls.backends)}",
                         field=field)

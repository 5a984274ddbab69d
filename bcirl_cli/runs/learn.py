"""Reward learning as a plan and its run: ``prepare_learn`` checks a request and builds its config
once (``LearnPlan``), ``learn_reward`` runs the method on it (``methods/``) with checkpoints and the
reward probe, and registers what it makes. This layer does the IO (demos, the registry);
methods and RL stay pure."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from bcirl_cli.demos.hdf5 import read_demos
from bcirl_cli.demos.layout import DemoSet
from bcirl_cli.envs import env_class, make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.loop import Progress
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.checks import check_backend, check_seed, disk_need
from bcirl_cli.runs.collect import default_demos

if TYPE_CHECKING:
    from bcirl_cli.methods import MethodSpec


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
    return DemoSet(
        episodes=ds.episodes[:num_demos],
        attrs=ds.attrs.model_copy(update={"num_episodes": num_demos}),
        path=ds.path,
        sha256=ds.sha256,
    )


@dataclass
class LearnOutcome:
    meta: ArtefactMeta
    metrics: dict[str, float | None]
    result: MethodResult  # the in-memory reward / policy that was registered
    resumed_from: int | None = None  # the iteration a killed run's checkpoint continued from
    adopted: bool = False  # a killed run had registered this result already: nothing was trained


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

        return run_key(
            env=self.env_id,
            backend=self.backend,
            method=self.method.name,
            seed=self.seed,
            config_hash=config_hash(self.cfg, observing=True),
            demos_sha256=self.demo_set.sha256,
        )


def prepare_learn(
    *,
    env_id: str,
    method: str,
    demos_path: Path | None = None,
    steps: int | None = None,
    seed: int = 0,
    cfg: Any = None,
    inner_updates: int | None = None,
    overrides: Sequence[str] = (),
    backend: str = "torch",
    check_demos: bool = True,
) -> LearnPlan:
    """Check a learning request and build its config: ``cfg`` or the preset, with the KEY=VALUE
    ``overrides``, then K (``inner_updates``) and ``steps`` as the env-step budget; the demos are
    read and checked against the env. BcirlError naming the field when anything is wrong."""
    from bcirl_cli.config import checked, with_overrides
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
    if inner_updates is not None:
        if not spec.inner_updates:
            raise BcirlError(
                f"applies to methods with differentiable inner updates (bcirl), not {method!r}", field="inner_updates"
            )
        if inner_updates < 1:
            raise BcirlError(f"must be at least 1, got {inner_updates}", field="inner_updates")
        cfg = cfg.model_copy(update={"inner_updates": inner_updates})
    if "reward_inputs" in spec.config.model_fields:
        try:
            check_reward_input(cfg.reward_inputs, env_id=env_id, obs_dim=cls.obs_dim)
        except ValueError as e:
            raise BcirlError(str(e), field="reward_inputs") from None
    if steps is not None:
        per_iteration = spec.steps_per_iteration(cfg)
        if per_iteration == 0:
            raise BcirlError(
                f"method {method!r} takes no env steps while learning (its budget is "
                f"{cfg.iterations} gradient iterations)",
                field="steps",
            )
        if steps < per_iteration:
            raise BcirlError(f"{steps} is less than one iteration ({per_iteration} env steps)", field="steps")
        cfg = cfg.model_copy(update={"total_steps": steps})
    cfg = checked(cfg, "steps" if steps is not None else "inner_updates")  # model_copy skips the bounds
    demos_path = Path(demos_path) if demos_path is not None else default_demos(env_id)
    if not check_demos:  # the caller makes the demos next (from a Minari dataset) and plans again
        return None  # type: ignore[return-value]  # a check-only call: its caller plans again
    demo_set, demos = load_demos(demos_path, env_id, num_demos=cfg.num_demos)
    return LearnPlan(
        env_id=env_id,
        method=spec,
        cfg=cfg,
        seed=seed,
        backend=backend,
        demos_path=demos_path,
        demo_set=demo_set,
        demos=demos,
    )


def _disk_need(plan: LearnPlan) -> int:
    attrs = plan.demo_set.attrs  # the env's sizes, as the demos (checked against it) hold them
    return disk_need(plan.cfg, obs_dim=attrs.obs_dim, act_dim=attrs.act_dim)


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
    config's ``checkpoint_every``, else its ``eval_every``) and at least every ``checkpoint_seconds``
    of the config; with ``resume`` the run continues from the last snapshot a killed run of the
    same plan left, and ends with the same bytes; when that run had registered its result before
    it was killed, the result is adopted, not trained again."""
    from bcirl_cli.registry.checkpoints import RunCheckpoints

    spec, cfg, seeds = plan.method, plan.cfg, Seeds(plan.seed)
    ckpt_base = registry.root / "checkpoints"
    registry.preflight(also_writable=[ckpt_base], need_bytes=_disk_need(plan))  # a bad index costs nothing
    if resume and (done := settle_run(registry, plan)) is not None:
        return adopted(done)
    env, eval_env = _learning_envs(plan, seeds)
    store, state = RunCheckpoints.open(ckpt_base, plan.key, resume=resume)
    every = checkpoint_every or cfg.checkpoint_interval
    checkpoint = store.checkpoint(every, state, seconds=cfg.checkpoint_seconds)

    start = time.perf_counter()
    probe = reward_probe(plan)
    try:
        result = spec.learn(
            env=env,
            eval_env=eval_env,
            demos=plan.demos,
            cfg=cfg,
            seeds=seeds,
            progress=progress,
            checkpoint=checkpoint,
            **({} if probe is None else {"probe": probe}),
        )
    except BaseException:
        store.release()  # the snapshots stay for --resume
        raise
    parts = store.wall_parts(time.perf_counter() - start)  # a resumed run: the killed parts' too
    meta = _register(plan, result, registry=registry, wall_seconds=sum(parts), wall_parts=parts, claim=store.claim)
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
    registry.preflight(need_bytes=len(plans) * _disk_need(first))
    seeds = [Seeds(p.seed) for p in plans]
    pairs = [_learning_envs(p, s) for p, s in zip(plans, seeds)]
    start = time.perf_counter()
    probe = reward_probe(first)  # each seed's probe takes its own seed (rl.probe.Probe.on_stack)
    assert spec.learn_seeds is not None  # spec.stacks(...) said so
    results = spec.learn_seeds(
        envs=[e for e, _ in pairs],
        eval_envs=[v for _, v in pairs],
        demos=first.demos,
        cfg=first.cfg,
        seeds=seeds,
        progress=progress,
        **({} if probe is None else {"probe": probe}),
    )
    wall = time.perf_counter() - start
    stacked_with = [p.seed for p in plans]
    return [
        LearnOutcome(
            meta=_register(p, r, registry=registry, wall_seconds=wall, stacked_with=stacked_with),
            metrics=r.metrics,
            result=r,
        )
        for p, r in zip(plans, results)
    ]


def reward_probe(plan: LearnPlan) -> Any:
    """The run's reward probe (``rl.probe``), or None when its config has none: ``bcirl transfer
    --dist train`` of the reward as it is, with the plan's seed and the PPO settings a transfer of
    the reward takes (the method's own, or the env's transfer preset)."""
    cfg = plan.cfg
    if plan.method.produces != "reward" or cfg.probe_every is None:  # a policy (BC) has no reward to probe
        return None
    from bcirl_cli.rl.probe import Probe
    from bcirl_cli.runs.transfer_plan import method_ppo, train_config

    ppo = method_ppo(plan.method.name, cfg.model_dump(mode="json")) or train_config(plan.env_id).ppo
    return Probe(every=cfg.probe_every, steps=cfg.probe_steps, episodes=cfg.probe_episodes, ppo=ppo, seed=plan.seed)


def _learning_envs(plan: LearnPlan, seeds: Seeds) -> tuple[Any, Any]:
    cfg = plan.cfg
    env = make_env(plan.env_id, num_envs=cfg.rollout_envs, dist="train", seed=seeds.train_env, backend=plan.backend)
    eval_env = make_env(
        plan.env_id, num_envs=cfg.curve_episodes, dist="train", seed=seeds.curve_env, backend=plan.backend
    )
    return env, eval_env


def _register(
    plan: LearnPlan,
    result: MethodResult,
    *,
    registry: Registry,
    wall_seconds: float,
    wall_parts: list[float] | None = None,
    stacked_with: list[int] | None = None,
    claim: Any = None,
) -> ArtefactMeta:
    """Register what a run of ``plan`` produced: a reward (with its policy, if any) or a policy."""
    spec, cfg = plan.method, plan.cfg
    files = {} if result.agent is None else {"policy.pt": result.agent.to_bytes()}
    # wall time is lineage, not config: it depends on the machine and what else was running
    info: dict[str, Any] = {
        "env_steps": result.env_steps,
        "backend": plan.backend,
        "method_label": spec.label,
        "wall_seconds": round(wall_seconds, 1),
        "demo_transitions": len(plan.demos),
        **spec.info,
    }
    if wall_parts is not None and len(wall_parts) > 1:  # resumed: each part's seconds, to its snapshot
        info["wall_parts"] = [round(p, 1) for p in wall_parts]
    if stacked_with is not None:  # trained side by side with these seeds; wall_seconds is the stack's
        info["stacked_with"] = stacked_with
    common = dict(
        env=plan.env_id,
        method=spec.name,
        config=cfg,
        seed=plan.seed,
        metrics=result.metrics,
        curve=result.curve,
        demos=str(plan.demos_path),
        demos_sha256=plan.demo_set.sha256,
        files=files,
        info=info,
        claim=claim,
    )
    from bcirl_cli.runs.variants import identify

    if (named := identify(plan.env_id, spec.name, cfg)) is not None:
        info["variant"] = named  # lineage: the named variant this config is (variants.py)
    if spec.produces == "policy":
        assert result.agent is not None and result.reward is None
        return registry.register("policy", **common)
    assert result.reward is not None
    return registry.register("reward", reward=result.reward, **common)


def settle_run(registry: Registry, plan: LearnPlan) -> ArtefactMeta | None:
    """The artefact a killed run of exactly this plan registered before it died (its leftover
    checkpoint folder is removed), if any: such a run is adopted, never trained twice."""
    from bcirl_cli.registry.checkpoints import RunCheckpoints

    found = RunCheckpoints.settle(registry.root / "checkpoints", plan.key, registry.registered_as)
    return found[-1] if found else None


def adopted(meta: ArtefactMeta) -> LearnOutcome:
    """The outcome of a run a killed run of the same plan had registered as ``meta``."""
    env_steps = int(meta.info.get("env_steps", 0))
    kept = MethodResult(reward=None, agent=None, curve=meta.curve, metrics=meta.metrics, env_steps=env_steps)
    return LearnOutcome(meta=meta, metrics=meta.metrics, result=kept, adopted=True)


def pending_checkpoint(registry: Registry, plan: LearnPlan, *, strict: bool = False) -> int | None:
    """The iteration a killed run of exactly this plan left a checkpoint at (for a --resume hint;
    ``strict``, before a resume: a damaged checkpoint is a BcirlError naming it)."""
    found = checkpoint_on_disk(registry, plan, strict=strict)
    return None if found is None else found[0]


def checkpoint_on_disk(registry: Registry, plan: LearnPlan, *, strict: bool = False) -> tuple[int, Path] | None:
    """(iteration, file) of the checkpoint a resume of this plan would continue: what an
    interrupted run tells its user is on disk."""
    from bcirl_cli.registry.checkpoints import RunCheckpoints

    return RunCheckpoints.furthest(registry.root / "checkpoints", plan.key, strict=strict)

"""Configs as pydantic models; the paper's hyperparameters (appendix tables) as named presets.

Where the paper and the authors' release disagree we follow the paper and say so in a comment.
"""

from __future__ import annotations

import json
import math
from typing import Any, Literal, Sequence

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from bcirl_cli.errors import BcirlError


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _known_reward_input(name: str) -> str:
    from bcirl_cli.rl.reward_inputs import reward_input

    reward_input(name)  # ValueError naming the choices
    return name


class PPOConfig(_Config):
    """One PPO update = ``epochs`` passes over a batch of ``num_envs * num_steps`` transitions."""

    num_envs: int = Field(256, ge=1)
    num_steps: int = Field(5, ge=1, description="steps per env per rollout (a whole episode here)")
    lr: float = Field(1e-4, gt=0)
    lr_decay: bool = True  # linear to 0 over the run
    epochs: int = Field(4, ge=1)
    minibatches: int = Field(4, ge=1)
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    ent_coef: float = 1e-4
    vf_coef: float = 0.5
    max_grad_norm: float | None = 0.5
    norm_adv: bool = True
    hidden: tuple[int, ...] = (128, 128)
    init_log_std: float = 0.0
    squash_mean: bool = False  # tanh on the Gaussian's mean (the release: unsquashed)
    # Gain of the critic's output layer at init (CleanRL: 1.0). A learned reward starts near
    # zero, and a critic whose random values dwarf it makes the first advantages pure noise.
    critic_init_gain: float = Field(1.0, gt=0)
    adam_eps: float = 1e-5

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.num_steps

    @model_validator(mode="after")
    def _divisible(self) -> "PPOConfig":
        if self.batch_size % self.minibatches:
            raise ValueError(f"batch {self.batch_size} is not divisible into {self.minibatches} minibatches")
        return self


class TrainConfig(_Config):
    """Plain PPO on a fixed reward (experts, transfer)."""

    ppo: PPOConfig = PPOConfig()
    total_steps: int = Field(5_000_000, ge=1)
    reward: Literal["gt-dense", "gt-sparse", "learned"] = "gt-dense"
    eval_every: int = Field(100, ge=1, description="updates between evaluations on the curve")
    eval_episodes: int = Field(100, ge=1)


class BCIRLConfig(_Config):
    """BC-IRL-PPO (Algorithm 2): the reward is stepped through K differentiable PPO updates."""

    ppo: PPOConfig = PPOConfig()
    total_steps: int = Field(5_000_000, ge=1, description="env steps of the inner policy, all updates")
    inner_updates: int = Field(1, ge=1, description="K: differentiable PPO updates per reward step")
    reward_lr: float = Field(1e-4, gt=0)
    reward_lr_decay: bool = True
    reward_batch: int = Field(20, ge=1, description="demo transitions per BC loss")
    reward_hidden: tuple[int, ...] = (128,)  # paper: 1 hidden layer of 128 tanh units
    # The fixed map from observation to the reward net's input (rl/reward_inputs.py); obs = as is.
    reward_inputs: str = "obs"
    # Scales of the reward's random initial output and first layers (1 = PyTorch's default init).
    reward_init_gain: float = Field(1.0, gt=0)
    reward_feature_gain: float = Field(1.0, gt=0)
    # Adam moments of the inner policy optimiser: "carry" keeps them (detached) across reward
    # steps like ordinary PPO; "fresh" restarts them every update as the authors' release does.
    inner_adam: Literal["carry", "fresh"] = "carry"
    # BC loss measured on executed actions: a demo action at the [-1, 1] bound is matched by any
    # command past it (see methods/bcirl.bc_loss). False = the authors' plain squared error.
    clip_aware_bc: bool = True
    eval_every: int = Field(100, ge=1, description="outer iterations between evaluations")
    eval_episodes: int = Field(100, ge=1)
    checkpoint_every: int = Field(500, ge=1, description="outer iterations between checkpoints")

    _inputs = field_validator("reward_inputs")(_known_reward_input)


class IRLConfig(_Config):
    """The MaxEnt-family loop (AIRL, GAIL, GCL, f-IRL): each iteration rolls out the policy, takes
    ``reward_updates`` reward steps on that rollout against demos, relabels it with the updated
    reward and runs one plain PPO update (methods/irl_loop.py)."""

    ppo: PPOConfig = PPOConfig()
    total_steps: int = Field(5_000_000, ge=1, description="env steps of the policy, all updates")
    reward_lr: float = Field(1e-3, gt=0)
    reward_batch: int = Field(20, ge=1, description="demo transitions (and as many policy ones) per reward step")
    reward_updates: int = Field(1, ge=1, description="reward steps per PPO update")
    reward_hidden: tuple[int, ...] = (128,)
    # The fixed map from observation to the reward's (and discriminator's) input; obs = as is.
    reward_inputs: str = "obs"
    # Scale of the reward nets' random initial output layer (1 = PyTorch's default init): a
    # full-size random reward is a landscape PPO climbs before the discriminator has learnt anything.
    reward_init_gain: float = Field(1.0, gt=0)
    # Scale of their first layer (1 = PyTorch's default): larger bends the tanh units over a smaller
    # region, so the reward can peak at the goal instead of tilting the whole space.
    reward_feature_gain: float = Field(1.0, gt=0)
    eval_every: int = Field(100, ge=1, description="iterations between evaluations")
    eval_episodes: int = Field(100, ge=1)
    checkpoint_every: int = Field(500, ge=1)

    _inputs = field_validator("reward_inputs")(_known_reward_input)


class AIRLConfig(IRLConfig):
    """AIRL (Fu et al. 2018): discriminator logit f - log pi with f = g(s') + gamma h(s') - h(s)."""

    shaping_hidden: tuple[int, ...] = (128,)
    # log pi in the logit: of the executed (clipped) action, or the raw Gaussian sample's density.
    # With 'raw', -log pi in the policy's reward grows with the std for free (the env clips), so
    # PPO drives the std up without bound (methods/airl.py).
    # 'none': the logit is f alone (no log pi): with a 7-D action clipped to the box, log pi of a
    # demo action at the bound under a narrow policy is ~ -5 per dimension, which saturates every
    # expert logit and leaves f learning only "low wherever the policy goes" (docs/reach.md).
    logprob: Literal["executed", "raw", "none"] = "executed"


class GAILConfig(IRLConfig):
    """GAIL (Ho & Ermon 2016) with a state-only discriminator D(s'); its logit is the pseudo-reward."""


class GCLConfig(IRLConfig):
    """Guided cost learning (Finn et al. 2016): trajectory MaxEnt with an importance-sampled
    partition function over the policy's own trajectories and the demos."""

    # 'mixture': every sample is weighted by 1/2 pi(tau) + 1/2 q_demo(tau), q_demo a Gaussian
    # policy fitted to the demos once (Finn et al.'s mixture proposal). 'policy': by pi alone;
    # then the demos' weights take over Z_hat once the policy narrows (README, point-mass table).
    proposal: Literal["mixture", "policy"] = "mixture"
    demo_density_min_std: float = Field(0.1, gt=0, description="floor on q_demo's action std")
    demo_density_steps: int = Field(2000, ge=1, description="Adam steps fitting q_demo to the demos")


class FIRLConfig(IRLConfig):
    """f-IRL (Ni et al. 2020), Jensen-Shannon version: the reward follows the analytic gradient of
    the f-divergence between expert and agent state marginals; the density ratio comes from a
    state classifier trained alongside."""

    reward_clamp: float = Field(10.0, gt=0, description="reward clamped to [-c, c] (paper: 10)")
    alpha: float = Field(1.0, gt=0, description="MaxEnt temperature of rho_theta ~ exp(R / alpha)")
    # The classifier must track the moving policy: with 1 step of lr 3e-4 per PPO update it lags,
    # calls the states the policy is leaving "expert", and the covariance step then raises the
    # reward there (the policy ends at the walls: 1.2-1.5 at 640k steps, 3 settings tried). With
    # these, 0.14 / 0.19 at 640k steps (2 runs); the paper gives no classifier settings.
    disc_lr: float = Field(1e-3, gt=0)
    disc_updates: int = Field(10, ge=1)
    disc_hidden: tuple[int, ...] = (128,)


class MaxEntConfig(_Config):
    """Exact MaxEnt IRL over the state marginal: p(s) = exp r(s) / Z with Z summed on a grid; no
    policy, no env steps."""

    iterations: int = Field(5_000, ge=1, description="reward gradient steps")
    reward_lr: float = Field(1e-3, gt=0)
    reward_batch: int = Field(20, ge=1, description="demo states per step")
    reward_hidden: tuple[int, ...] = (128,)
    grid: int = Field(310, ge=2, description="cells per axis of the partition-function grid")
    eval_every: int = Field(500, ge=1)


class BCConfig(_Config):
    """Behaviour cloning of the policy mean onto demo actions (the policy architecture is ppo's)."""

    ppo: PPOConfig = PPOConfig()
    iterations: int = Field(5_000, ge=1, description="Adam steps")
    lr: float = Field(1e-4, gt=0)
    batch: int = Field(128, ge=1, description="demo transitions per step")
    clip_aware: bool = True  # see methods/bcirl.bc_loss
    eval_every: int = Field(500, ge=1)
    eval_episodes: int = Field(100, ge=1)


class BCIRLMPCConfig(_Config):
    """BC-IRL whose inner loop is gradient-based MPC through the known point-mass dynamics
    (paper appendix; after Das et al. 2020): plan actions by ``plan_steps`` gradient steps on the
    reward, then step the reward by the BC loss of the planned first actions."""

    iterations: int = Field(2_000, ge=1, description="reward steps")
    reward_lr: float = Field(1e-3, gt=0)
    reward_batch: int = Field(20, ge=1, description="demo states planned from per reward step")
    reward_hidden: tuple[int, ...] = (128,)
    plan_steps: int = Field(10, ge=1, description="gradient steps of the planner (all differentiated)")
    plan_lr: float = Field(0.5, gt=0)
    eval_every: int = Field(100, ge=1)
    eval_episodes: int = Field(100, ge=1)


MethodConfig = BCIRLConfig | AIRLConfig | GAILConfig | GCLConfig | FIRLConfig | MaxEntConfig | BCConfig | BCIRLMPCConfig


def env_steps_per_iteration(cfg: _Config) -> int:
    """Env steps one outer iteration of a method takes (0 for methods that never touch the env)."""
    if isinstance(cfg, BCIRLConfig):
        return cfg.ppo.batch_size * cfg.inner_updates
    if isinstance(cfg, IRLConfig):
        return cfg.ppo.batch_size
    return 0


PRESETS: dict[str, dict[str, _Config]] = {}


def _pm_ppo(**kw: object) -> PPOConfig:
    return PPOConfig(**kw)  # type: ignore[arg-type]


# Point mass (paper Table "2D navigation without obstacle"): policy batch 1280 = 256 envs x 5
# steps, 4 minibatches x 4 epochs (the release uses 2 epochs for BC-IRL), entropy 1e-4.
PRESETS["pointmass"] = {
    # tanh on the policy mean (the release leaves it unsquashed): PPO pushes an unsquashed mean
    # far past the action clip, where the reward can no longer steer it (see README, BC-IRL notes).
    # The reward starts at ~0 (output layer x 0.01): a full-size random reward is a tilt that PPO
    # climbs to a wall within the first ~50 updates, before a reward lr of 1e-4 can reshape it, and
    # a policy pinned at the bound gives BC-IRL no gradient (seeds 1 and 2 never left the wall).
    # First layer x 4: units that bend within ~0.4 of state, so the reward can peak at the goal.
    "bcirl": BCIRLConfig(ppo=_pm_ppo(lr=1e-4, lr_decay=True, squash_mean=True), reward_lr=1e-4, reward_batch=20,
                         reward_init_gain=0.01, reward_feature_gain=4.0),
    "expert": TrainConfig(ppo=_pm_ppo(lr=3e-4, lr_decay=True), total_steps=1_000_000),
    "transfer": TrainConfig(ppo=_pm_ppo(lr=1e-4, lr_decay=True), total_steps=5_000_000, reward="learned"),
}
# Point mass with obstacle: T = 50, policy batch 6400 = 128 envs x 50, policy lr 3e-4, reward
# batch 256, 15M steps of reward learning (the paper; the release uses 2e7).
_pmo = dict(num_envs=128, num_steps=50, lr=3e-4, lr_decay=True)
# BC-IRL takes the point-mass init settings and tanh mean: with the full-size reward init and an
# unsquashed mean its policy was pushed into the obstacle by 1.9M steps and stayed there (0.788,
# BC loss 13.6 at 15M, seed 0). Reward lr 3e-4 (the paper gives none for this task): with the
# point-mass 1e-4, 15M steps got past the obstacle on one seed of three (seed 0's tanh mean
# saturated pointing at the obstacle, README, obstacle table); with 3e-4 all three got past and
# ended at 0.114 / 0.361 / 0.239 (seeds 0-2; with 1e-4 0.788 / 0.778 / 0.042).
PRESETS["pointmass-obstacle"] = {
    "bcirl": BCIRLConfig(ppo=_pm_ppo(**_pmo, squash_mean=True), total_steps=15_000_000, reward_lr=3e-4,
                         reward_batch=256, reward_init_gain=0.01, reward_feature_gain=4.0),
    "expert": TrainConfig(ppo=_pm_ppo(**_pmo), total_steps=5_000_000),
    "transfer": TrainConfig(ppo=_pm_ppo(**_pmo), total_steps=5_000_000, reward="learned"),
}


def preset(env: str, method: str) -> _Config:
    """The paper's config for (env, method); a clear error when there is none."""
    if env.startswith("gym:"):  # a user's gymnasium env: the generic presets
        from bcirl_cli.gym_presets import gym_preset

        return gym_preset(env, method)
    try:
        return PRESETS[env][method]
    except KeyError:
        have = ", ".join(sorted(PRESETS.get(env, {}))) or "none"
        raise BcirlError(f"no preset for --env {env!r} with method {method!r} (have: {have})") from None


def with_overrides(cfg: _Config, items: Sequence[str], *, option: str = "--set") -> _Config:
    """``cfg`` with KEY=VALUE overrides, validated by its model, so a typo or a bad value fails in
    one line before anything runs. Dotted keys reach nested settings (``ppo.lr=3e-4``); a value is
    read as JSON when it parses (numbers, true/false, lists) and as a plain string otherwise."""
    data = cfg.model_dump(mode="json")
    for item in items:
        key, sep, raw = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            raise BcirlError(f"{option} {item!r}: expected KEY=VALUE, e.g. ppo.lr=3e-4")
        node, model = data, type(cfg)
        for depth, part in enumerate(parts):
            fields = model.model_fields
            if part not in fields:
                raise BcirlError(f"{option} {item!r}: {model.__name__} has no setting {part!r} "
                                 f"(it has: {', '.join(fields)})")
            if depth < len(parts) - 1:
                sub = fields[part].annotation
                if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
                    raise BcirlError(f"{option} {item!r}: {'.'.join(parts[:depth + 1])} is a value, not a group")
                node, model = node[part], sub
        try:
            node[parts[-1]] = json.loads(raw)
        except json.JSONDecodeError:
            node[parts[-1]] = raw
        value = node[parts[-1]]
        if isinstance(value, float) and not math.isfinite(value):
            raise BcirlError(f"{option} {item!r}: {key.strip()} must be a finite number")
    try:
        return type(cfg).model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or type(cfg).__name__
        got = "" if isinstance(err.get("input"), dict) else f" (got {err.get('input')!r})"
        raise BcirlError(f"{option}: {where}: {err['msg']}{got}") from None


def config_changes(base: dict[str, Any], other: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """The dotted settings where the JSON config ``other`` differs from ``base``, with other's
    values (a setting ``other`` lacks, e.g. from an older version, shows as None)."""
    out: dict[str, Any] = {}
    for key in sorted(set(base) | set(other)):
        a, b = base.get(key), other.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out.update(config_changes(a, b, f"{prefix}{key}."))
        elif a != b:
            out[f"{prefix}{key}"] = b
    return out


# ---- Fetch and TriFinger reach presets (paper appendix tables; envs/fetch.py, envs/trifinger.py) ----
# Both use 1 hidden layer of 128 tanh units for policy and reward (paper appendix).
# Fetch: policy batch 4096 in the paper; rollouts here are whole 20-step episodes, so the batch is
# 205 envs x 20 steps = 4100 (the nearest multiple of 20 that splits into 4 minibatches).
# 4 minibatches x 4 epochs, entropy 0, policy lr 3e-4 without decay, reward lr 3e-4, reward batch
# 128, 1M env steps for reward learning and for each test setting.
_fetch_ppo = PPOConfig(
    num_envs=205, num_steps=20, lr=3e-4, lr_decay=False, epochs=4, minibatches=4, ent_coef=0.0, hidden=(128,)
)
# Expert (the paper gives no numbers for it): PPO on the hand-engineered dense reward -distance
# with the policy settings above, except lr 1e-3 and an initial log-std of -1 (std 0.37 of the
# [-1, 1] action box). With the policy's own lr 3e-4 and std 1, 1M steps reach 55-100% train
# success depending on the seed; with these two changes every seed tried (0-5) is at 100% by 200k
# steps and ends at a mean final distance of ~0.01 m (success threshold 0.1 m).
_fetch_expert_ppo = _fetch_ppo.model_copy(update={"lr": 1e-3, "init_log_std": -1.0})
# BC-IRL keeps the paper's lr, batch and budget; the settings the paper does not give (seed 0 at
# 1M steps, docs/reach.md; with the paper's settings alone and the reward on the observation: 0%):
# - reward_inputs "fetch-relative": the reward sees [joints, goal - ee], not the absolute positions
#   (it fits the training cube with them in ways that do not carry to new goals);
# - reward_init_gain 0.01 / reward_feature_gain 4 (as on point mass): the reward starts flat, so
#   PPO does not first climb a random landscape, and its units bend within ~1/4 of the input's
#   scale, so it can peak at the goal; without the x4, runs peaked 0.1-0.3 m off it and collapsed;
# - reward_lr_decay False: the paper does not say it decays; 1M steps are only 243 reward steps;
# - ppo.init_log_std -1 (std 0.37 of the action box, as for the expert): with std 1 PPO on the
#   dense reward itself needs ~836k steps to pass 90%.
_fetch_bcirl_ppo = _fetch_ppo.model_copy(update={"init_log_std": -1.0})
PRESETS["fetch"] = {
    "bcirl": BCIRLConfig(ppo=_fetch_bcirl_ppo, total_steps=1_000_000, reward_lr=3e-4, reward_batch=128,
                         reward_lr_decay=False, reward_inputs="fetch-relative", reward_init_gain=0.01,
                         reward_feature_gain=4.0),
    "expert": TrainConfig(ppo=_fetch_expert_ppo, total_steps=1_000_000),
    "transfer": TrainConfig(ppo=_fetch_ppo, total_steps=1_000_000, reward="learned"),
}
# TriFinger: policy batch 40 = 8 envs x 5 steps, 4 minibatches x 2 epochs, entropy 0.005, policy
# lr 1e-4 without decay, reward lr 1e-3, reward batch 6; 500k steps of reward learning and 100k
# for each test-time policy.
_trifinger_ppo = PPOConfig(
    num_envs=8, num_steps=5, lr=1e-4, lr_decay=False, epochs=2, minibatches=4, ent_coef=0.005, hidden=(128,)
)
# Expert: PPO on the dense reward -distance with the settings above except lr 1e-3 decaying
# linearly to 0, initial log-std -1, 200k steps. The policy's own settings (lr 1e-4, std 1) take
# 500k steps and end at 0.005 m (seed 0) with a noisy curve; lr 3e-4 + decay stalls at 0.011 m
# on seed 1. These settings end at 0.0009-0.0012 m (mean fingertip distance) on seeds 0-2.
_trifinger_expert_ppo = _trifinger_ppo.model_copy(update={"lr": 1e-3, "lr_decay": True, "init_log_std": -1.0})
# The reward nets see the joint angles as (q - S0_DEMO) / 0.1 rad: with PyTorch's fan-in init
# on raw angles (~1-2 rad, the task within ~0.4 rad of S0_DEMO) every tanh unit is nearly linear
# over the reachable set, the reward starts as a tilted plane and PPO follows it to the joint
# limits (BC-IRL seed 0 at 100k steps: 0.164 m without it, 0.064 m with it; docs/trifinger.md).
TRIFINGER_REWARD_INPUT = {"reward_inputs": "trifinger-centred"}
# BC-IRL: the inner policy takes the expert's settings (lr 1e-3 decaying to 0, initial log-std
# -1; the paper: lr 1e-4, no decay given): with 1e-4 PPO is at 0.051 m after 50k steps even on
# the true reward, and BC-IRL seed 0 at 40k steps ends at 0.091 m with 3e-4, 0.026 m with 1e-3.
# tanh mean and a reward that starts near zero (output layer x 0.01), as on point mass: the
# policy then does not run to the joint limits before the reward has a shape (docs/trifinger.md).
# Not at the 0.005 m yet: 0.015-0.038 m at 500k steps on seeds 0-2 (docs/trifinger.md).
_trifinger_bcirl_ppo = _trifinger_expert_ppo.model_copy(update={"squash_mean": True})
# Transfer (test-time policies, 100k steps): the expert's settings. The policy's own (lr 1e-4,
# std 1) are at 0.051 m after 50k steps on the true reward; these end at 0.0029 / 0.0022 /
# 0.0015 m (seeds 0-2, `transfer --reward gt-dense --env trifinger --dist train`).
PRESETS["trifinger"] = {
    "bcirl": BCIRLConfig(ppo=_trifinger_bcirl_ppo, total_steps=500_000, reward_lr=1e-3, reward_batch=6,
                         reward_init_gain=0.01, **TRIFINGER_REWARD_INPUT),
    "expert": TrainConfig(ppo=_trifinger_expert_ppo, total_steps=200_000),
    "transfer": TrainConfig(ppo=_trifinger_expert_ppo, total_steps=100_000, reward="learned"),
}
# ---- end of Fetch and TriFinger reach presets ----


# ---- Baselines (paper appendix hyperparameter tables; SPEC "Hyperparameters") ----
# Point mass: the policy settings of every baseline are the paper's per-method policy lr/decay
# over the shared 256 x 5 batch, 4 x 4 epochs/minibatches, entropy 1e-4; 5M env steps like BC-IRL.
# MaxEnt's policy settings do not apply here: exact MaxEnt learns no policy (its Train cell is NA).
def _pm_baselines(ppo_kw: dict, total_steps: int, reward_batch: int, lr_override: float | None = None) -> dict:
    def ppo(lr: float, decay: bool) -> PPOConfig:
        return _pm_ppo(**{**ppo_kw, "lr": lr_override or lr, "lr_decay": decay})

    common = dict(total_steps=total_steps, reward_batch=reward_batch)
    return {
        "airl": AIRLConfig(ppo=ppo(1e-4, True), reward_lr=1e-3, **common),
        "gcl": GCLConfig(ppo=ppo(3e-4, True), reward_lr=3e-4, **common),
        "maxent": MaxEntConfig(reward_lr=1e-3, reward_batch=reward_batch),
        "firl": FIRLConfig(ppo=ppo(3e-4, False), reward_lr=3e-4, reward_clamp=10.0, **common),
        "gail": GAILConfig(ppo=ppo(1e-4, True), reward_lr=1e-3, **common),
        "bc": BCConfig(ppo=ppo(1e-4, False), batch=reward_batch, lr=1e-3),
        "bcirl-mpc": BCIRLMPCConfig(reward_batch=reward_batch),
    }


PRESETS["pointmass"].update(_pm_baselines({}, 5_000_000, 20))
# obstacle: policy lr 3e-4 for every method, reward batch 256, policy batch 6400, 15M steps
PRESETS["pointmass-obstacle"].update(_pm_baselines(_pmo, 15_000_000, 256, lr_override=3e-4))
# MPC through T = 50 steps costs ~1.1 s an iteration at batch 256; it stalls at the wall from the
# start (rejected steps give no action gradient; the paper: it fails here), so 250 iterations.
PRESETS["pointmass-obstacle"]["bcirl-mpc"] = BCIRLMPCConfig(reward_batch=256, iterations=250)
# Fetch: AIRL and GAIL reward lr 1e-4, reward batch 128, policy lr 1e-4 with decay; BC policy lr
# 1e-4 without decay; 1M env steps.
# Both keep the paper's lrs, batch and budget; as for BC-IRL, the policy starts at log-std -1 and
# the discriminator sees [joints, goal - ee] from a flat start with x4 first-layer units.
# AIRL's logit is f alone (logprob "none"): with log pi in it, demo actions at the action bound
# have log pi ~ -5 per dimension under the narrow policy, every expert logit saturates, f only
# learns "low where the policy goes", and the arm flees: at most 9% train success on the curve
# of every setting tried with it on this observation (docs/reach.md); without it, 100% at 1M
# steps (seed 0).
_fetch_adv_ppo = _fetch_ppo.model_copy(update={"lr": 1e-4, "lr_decay": True, "init_log_std": -1.0})
_fetch_disc = dict(reward_inputs="fetch-relative", reward_init_gain=0.01, reward_feature_gain=4.0)
PRESETS["fetch"].update({
    "airl": AIRLConfig(ppo=_fetch_adv_ppo, total_steps=1_000_000, reward_lr=1e-4, reward_batch=128, logprob="none",
                       **_fetch_disc),
    "gail": GAILConfig(ppo=_fetch_adv_ppo, total_steps=1_000_000, reward_lr=1e-4, reward_batch=128, **_fetch_disc),
    "bc": BCConfig(ppo=_fetch_ppo.model_copy(update={"lr": 1e-4, "lr_decay": False}), lr=1e-4, batch=128),
})
# TriFinger: AIRL reward lr 1e-3, reward batch 6, policy lr 1e-3; 500k env steps. The reward
# nets see the raw joint angles: at 500k steps (seed 0) the centred input ends at 0.096-0.098 m
# (with either policy settings), the raw one at 0.022 m (docs/trifinger.md).
PRESETS["trifinger"].update({
    "airl": AIRLConfig(ppo=_trifinger_ppo.model_copy(update={"lr": 1e-3}), total_steps=500_000, reward_lr=1e-3,
                       reward_batch=6),
    "bc": BCConfig(ppo=_trifinger_ppo, lr=1e-3, batch=5),
})
# ---- end of baselines ----

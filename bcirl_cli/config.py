"""The config schemas: frozen, strict pydantic models, one per method, and ``--set`` overrides.

The values the paper gives live in ``presets/``; a field here is every choice a run can make.
"""

from __future__ import annotations

import json
import math
from typing import Any, ClassVar, Literal, Sequence

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_serializer, model_validator

from bcirl_cli.bounds import ceiling, plain_value
from bcirl_cli.errors import BcirlError


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _plain_values(cls, v: Any, info: Any) -> Any:
        return plain_value(v, info.field_name, cls.model_fields[info.field_name].annotation)

    #: settings added after runs were registered: left out of the dump (so of the config's hash)
    #: while at these defaults, so those runs keep their hashes and are still found and reused
    _LATER: ClassVar[dict[str, Any]] = {}

    @model_serializer(mode="wrap")
    def _omit_later_defaults(self, handler: Any) -> dict[str, Any]:
        data = handler(self)
        for key, default in self._LATER.items():
            if key in data and data[key] == default:
                del data[key]
        return data


#: settings that change neither what a run learns nor its curve (when its state is saved): left out
#: of every hash, so a checkpoint of one resumes under another
UNSEEN_KEYS = ("checkpoint_seconds",)
#: settings that only observe a run (what is measured, never what is learnt): a run's identity
#: (``registry.artefacts.config_hash``) leaves them out, and so does a variant's (``runs.variants``)
OBSERVING_KEYS = ("probe_every", "probe_steps", "probe_episodes", *UNSEEN_KEYS)
_PROBE_DEFAULTS: dict[str, Any] = {"probe_every": None, "probe_steps": 100_000, "probe_episodes": 100}


class _Learner(_Config):
    """What the pipeline asks of every learning method's config: the demos it learns from, how many
    env copies it rolls out and evaluates on, and how often it is checkpointed."""

    _LATER: ClassVar[dict[str, Any]] = {"num_demos": None, "checkpoint_seconds": 60.0}

    # Learn from the first N episodes of the demo file only (None: all of them); the appendix
    # study of the number of demos (`report --table reach-demos`). Checked against the file.
    num_demos: int | None = Field(None, ge=1, strict=True)
    # A checkpoint also at the first iteration end this long after the last one (None: by
    # iterations only), so a kill loses about this much work at most; it never changes the bytes.
    checkpoint_seconds: float | None = Field(60.0, ge=0, description="seconds between checkpoints (at most)")

    @property
    def rollout_envs(self) -> int:
        """Env copies of one rollout (1: the method rolls out no policy)."""
        ppo = getattr(self, "ppo", None)
        return 1 if ppo is None else ppo.num_envs

    @property
    def curve_episodes(self) -> int:
        """Episodes of each curve evaluation (1: the method evaluates no policy)."""
        return getattr(self, "eval_episodes", 1)

    @property
    def checkpoint_interval(self) -> int:
        """Outer iterations between checkpoints: ``checkpoint_every`` where a config has it, else at
        every curve point."""
        return getattr(self, "checkpoint_every", None) or self.eval_every  # type: ignore[attr-defined]  # every config that checkpoints has it


class _Probed(_Learner):
    """The reward probe every reward learner takes (``rl/probe.py``): every ``probe_every`` outer
    iterations a new policy is trained from a fresh init on a frozen copy of the current reward
    (train distribution, ``probe_steps`` env steps, the policy settings a transfer of the reward
    uses, the run's seed) and its final metric goes on the curve beside the learner's own. It
    observes: the reward and policy learnt are the same bytes with or without it."""

    _LATER: ClassVar[dict[str, Any]] = {**_Learner._LATER, **_PROBE_DEFAULTS}

    probe_every: int | None = Field(None, ge=1, description="outer iterations between reward probes (None: off)")
    probe_steps: int = Field(100_000, ge=1, description="env steps of each probe's new policy")
    probe_episodes: int = Field(100, ge=1, description="evaluation episodes of each probe")


#: the reward input maps' names (``rl/reward_inputs.py`` defines them; a test keeps the two equal),
#: here so that validating a config does not import torch (``report`` stays instant)
REWARD_INPUT_NAMES = ("obs", "fetch-relative", "fetch-offset", "trifinger-centred")


def _known_reward_input(name: str) -> str:
    if name not in REWARD_INPUT_NAMES:
        raise ValueError(f"unknown reward input {name!r}; choose one of {', '.join(REWARD_INPUT_NAMES)}")
    return name


class PPOConfig(_Config):
    """One PPO update = ``epochs`` passes over a batch of ``num_envs * num_steps`` transitions."""

    num_envs: int = Field(256, ge=1)
    num_steps: int = Field(5, ge=1, description="steps per env per rollout (a whole episode here)")
    lr: float = Field(1e-4, gt=0)
    lr_decay: bool = True  # linear to 0 over the run
    epochs: int = Field(4, ge=1)
    minibatches: int = Field(4, ge=1)
    gamma: float = Field(0.99, gt=0, le=1)
    gae_lambda: float = Field(0.95, ge=0, le=1)
    clip: float = Field(0.2, gt=0)
    ent_coef: float = Field(1e-4, ge=0)
    vf_coef: float = Field(0.5, ge=0)
    max_grad_norm: float | None = Field(0.5, gt=0)
    norm_adv: bool = True
    hidden: tuple[int, ...] = (128, 128)
    init_log_std: float = Field(0.0, ge=-20, le=5)
    squash_mean: bool = False  # tanh on the Gaussian's mean (the release: unsquashed)
    # Gain of the critic's output layer at init (CleanRL: 1.0). A learned reward starts near
    # zero, and a critic whose random values dwarf it makes the first advantages pure noise.
    critic_init_gain: float = Field(1.0, gt=0)
    adam_eps: float = Field(1e-5, gt=0)

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.num_steps

    @model_validator(mode="after")
    def _divisible(self) -> "PPOConfig":
        if self.batch_size > ceiling("batch"):
            raise ValueError(f"batch num_envs * num_steps = {self.batch_size:,} is past {ceiling('batch'):,}")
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

    @property
    def budget_per_iteration(self) -> int:
        return self.ppo.batch_size

    @property
    def outer_iterations(self) -> int:
        return outer_iterations(self.total_steps, self.budget_per_iteration)


def outer_iterations(total_steps: int, per_iteration: int) -> int:
    """Outer iterations an env-step budget buys (at least one): the one place a budget becomes a count."""
    return max(1, total_steps // per_iteration)


class _LearnConfig(_Probed):
    """Settings every reward learner from demos that trains a policy by PPO shares."""


class BCIRLConfig(_LearnConfig):
    """BC-IRL-PPO (Algorithm 2): the reward is stepped through K differentiable PPO updates."""

    ppo: PPOConfig = PPOConfig()
    total_steps: int = Field(5_000_000, ge=1, description="env steps of the inner policy, all updates")
    inner_updates: int = Field(1, ge=1, description="K: differentiable PPO updates per reward step")
    reward_lr: float = Field(1e-4, gt=0)
    reward_lr_decay: bool = True
    # With the decay: the fraction of the run over which the reward lr falls to 0 (1 = the whole
    # run). Below 1 the reward is then frozen and the policy keeps training on it to the end.
    reward_lr_decay_fraction: float = Field(1.0, gt=0, le=1)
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
    # A population of inner learners that share the one reward (methods/bcirl.py): the BC loss is
    # taken after each one's differentiable update and the reward steps on their summed gradient,
    # so it must teach learners of every age, not steer one warm-started policy. 1: the paper's.
    population: int = Field(1, ge=1, description="K: inner policies sharing the reward")
    # Outer iterations a member lives before it restarts from a fresh init: members 1..K-1 on a
    # staggered schedule, so the population spans young and old learners; member 0, the policy
    # registered with the reward, never restarts. None: no member restarts.
    population_lifetime: int | None = Field(None, ge=1, description="outer iterations between a member's restarts")

    _LATER: ClassVar[dict[str, Any]] = {
        **_LearnConfig._LATER,
        "reward_lr_decay_fraction": 1.0,
        "population": 1,
        "population_lifetime": None,
    }
    _inputs = field_validator("reward_inputs")(_known_reward_input)

    @property
    def budget_per_iteration(self) -> int:
        """Env steps of the budget one outer iteration uses: K inner updates of one learner (a
        population's budget is per learner: it takes ``population`` times as many env steps)."""
        return self.ppo.batch_size * self.inner_updates

    @property
    def env_steps_per_iteration(self) -> int:
        return self.budget_per_iteration * self.population

    @property
    def outer_iterations(self) -> int:
        return outer_iterations(self.total_steps, self.budget_per_iteration)


class IRLConfig(_LearnConfig):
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

    @property
    def budget_per_iteration(self) -> int:
        return self.ppo.batch_size  # one PPO update an iteration

    @property
    def env_steps_per_iteration(self) -> int:
        return self.budget_per_iteration

    @property
    def outer_iterations(self) -> int:
        return outer_iterations(self.total_steps, self.budget_per_iteration)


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
    # then the demos' weights take over Z_hat once the policy narrows (docs/pointmass.md).
    proposal: Literal["mixture", "policy"] = "mixture"
    demo_density_min_std: float = Field(0.1, gt=0, description="floor on q_demo's action std")
    demo_density_steps: int = Field(2000, ge=1, description="Adam steps fitting q_demo to the demos")


class FIRLConfig(IRLConfig):
    """f-IRL (Ni et al. 2020), Jensen-Shannon version: the reward follows the analytic gradient of
    the f-divergence between expert and agent state marginals; the density ratio comes from a
    state classifier trained alongside."""

    reward_clamp: float = Field(10.0, gt=0, description="reward clamped to [-c, c] (paper: 10)")
    alpha: float = Field(1.0, gt=0, description="MaxEnt temperature of rho_theta ~ exp(R / alpha)")
    # The classifier must track the moving policy, or it calls the states the policy is leaving
    # "expert" and the reward rises there; the paper gives no classifier settings (docs/methods.md).
    disc_lr: float = Field(1e-3, gt=0)
    disc_updates: int = Field(10, ge=1)
    disc_hidden: tuple[int, ...] = (128,)


class MaxEntConfig(_Probed):
    """Exact MaxEnt IRL over the state marginal: p(s) = exp r(s) / Z with Z summed on a grid; no
    policy, no env steps."""

    iterations: int = Field(5_000, ge=1, description="reward gradient steps")
    reward_lr: float = Field(1e-3, gt=0)
    reward_batch: int = Field(20, ge=1, description="demo states per step")
    reward_hidden: tuple[int, ...] = (128,)
    grid: int = Field(310, ge=2, description="cells per axis of the partition-function grid")
    eval_every: int = Field(500, ge=1)


class BCConfig(_Learner):
    """Behaviour cloning of the policy mean onto demo actions (the policy architecture is ppo's)."""

    ppo: PPOConfig = PPOConfig()
    iterations: int = Field(5_000, ge=1, description="Adam steps")
    lr: float = Field(1e-4, gt=0)
    batch: int = Field(128, ge=1, description="demo transitions per step")
    clip_aware: bool = True  # see methods/bcirl.bc_loss
    eval_every: int = Field(500, ge=1)
    eval_episodes: int = Field(100, ge=1)


class BCIRLMPCConfig(_Probed):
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


def checked(cfg: _Config, field: str) -> _Config:
    """``cfg`` validated again (after a ``model_copy(update=...)``, which skips validation); a
    value past its bounds is a BcirlError naming ``field``."""
    try:
        return type(cfg).model_validate(cfg.model_dump(mode="json"))
    except ValidationError as e:
        err = e.errors()[0]
        raise BcirlError(f"{err['msg']} (got {err.get('input')!r})", field=field) from None


def with_overrides(cfg: _Config, items: Sequence[str]) -> _Config:
    """``cfg`` with KEY=VALUE overrides, validated by its model, so a typo or a bad value fails in
    one line before anything runs. Dotted keys reach nested settings (``ppo.lr=3e-4``); a value is
    read as JSON when it parses (numbers, true/false, lists) and as a plain string otherwise.
    Errors name the field ``overrides`` (the CLI's ``--set``)."""
    data = cfg.model_dump(mode="json")
    for item in items:
        key, sep, raw = item.partition("=")
        parts = key.strip().split(".")
        if not sep or not all(parts):
            raise BcirlError(f"{item!r}: expected KEY=VALUE, e.g. ppo.lr=3e-4", field="overrides")
        node: dict[str, Any] = data
        model: type[BaseModel] = type(cfg)
        for depth, part in enumerate(parts):
            fields = model.model_fields
            if part not in fields:
                raise BcirlError(
                    f"{item!r}: {model.__name__} has no setting {part!r} (it has: {', '.join(fields)})",
                    field="overrides",
                )
            if depth < len(parts) - 1:
                sub = fields[part].annotation
                if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
                    raise BcirlError(
                        f"{item!r}: {'.'.join(parts[: depth + 1])} is a value, not a group", field="overrides"
                    )
                node, model = node[part], sub
        try:
            node[parts[-1]] = json.loads(raw)
        except json.JSONDecodeError:
            node[parts[-1]] = raw
        value = node[parts[-1]]
        if isinstance(value, float) and not math.isfinite(value):
            raise BcirlError(f"{item!r}: {key.strip()} must be a finite number", field="overrides")
    try:
        return type(cfg).model_validate(data)
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"]) or type(cfg).__name__
        got = "" if isinstance(err.get("input"), dict) else f" (got {err.get('input')!r})"
        raise BcirlError(f"{where}: {err['msg']}{got}", field="overrides") from None

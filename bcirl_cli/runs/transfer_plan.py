"""Transfer plans: a transfer request checked once (ids, mode, distribution, backends, budget) into a
:class:`TransferPlan`, and the config a transfer run is registered with (``runs/transfer.py`` runs it).

Modes, the gt rewards and what each registers are described in ``runs/transfer.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bcirl_cli.bounds import ceiling
from bcirl_cli.config import PPOConfig, TrainConfig, outer_iterations
from bcirl_cli.envs import env_class
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import ArtefactMeta
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.policy_store import POLICY_FILE
from bcirl_cli.registry.shipped import with_shipped

MODES = ("reward", "policy", "policy+reward")
GT_REWARDS = ("gt-dense", "gt-sparse")


def train_config(
    env_id: str, *, reward: str = "learned", steps: int | None = None, ppo: PPOConfig | None = None
) -> TrainConfig:
    """The env's transfer preset with the run's reward, budget and (a method's) policy settings."""
    cfg = preset(env_id, "transfer")
    assert isinstance(cfg, TrainConfig)
    update: dict[str, Any] = {"reward": reward}
    if steps is not None:
        update["total_steps"] = steps
    if ppo is not None:
        update["ppo"] = ppo
    return cfg.model_copy(update=update)


def registered_config(
    *, mode: str, dist: str, reward: str, train: TrainConfig | None, episodes: int, backend: str, eval_backend: str
) -> dict[str, Any]:
    """The config a transfer run is registered with (its hash identifies equal runs);
    ``train`` is None in zero-shot ``policy`` mode."""
    return {
        "mode": mode,
        "dist": dist,
        "reward": reward,
        "train": None if train is None else train.model_dump(mode="json"),
        "episodes": episodes,
        "backend": backend,
        "eval_backend": eval_backend,
    }


def transfer_config(
    env_id: str,
    *,
    mode: str,
    dist: str,
    reward: str = "learned",
    steps: int | None = None,
    episodes: int = 100,
    backend: str = "torch",
    eval_backend: str | None = None,
    ppo: PPOConfig | None = None,
) -> dict[str, Any]:
    """``registered_config`` from the env's preset (for code that registers transfers itself)."""
    train = None if mode == "policy" else train_config(env_id, reward=reward, steps=steps, ppo=ppo)
    return registered_config(
        mode=mode,
        dist=dist,
        reward=reward,
        train=train,
        episodes=episodes,
        backend=backend,
        eval_backend=eval_backend or backend,
    )


def method_ppo(method: str, method_config: dict[str, Any]) -> PPOConfig | None:
    """The policy settings a reward is transferred with: those of the method that learned it.

    The paper uses each method's policy hyperparameters "both in the training and reward transfer
    settings" (appendix tables), and a reward is shaped for the policy it was learned with.
    Methods that train no PPO policy (maxent, bcirl-mpc) use the env's transfer preset (None).
    """
    from bcirl_cli.methods import method_spec

    if not method_spec(method).trains_policy:
        return None
    return PPOConfig.model_validate(method_config["ppo"])


@dataclass(frozen=True)
class TransferPlan:
    """A checked transfer request: what ``transfer`` will run (no training has happened yet)."""

    env_id: str
    method: str  # of the parent, or the gt reward's name
    reward_id: str
    parent: ArtefactMeta | None  # the reward or policy artefact (None for a gt reward)
    mode: str
    dist: str
    episodes: int
    backend: str
    eval_backend: str
    cfg: TrainConfig | None  # None in zero-shot policy mode

    @property
    def gt(self) -> str | None:
        return self.reward_id if self.parent is None else None

    @property
    def config(self) -> dict[str, Any]:
        return registered_config(
            mode=self.mode,
            dist=self.dist,
            reward=self.gt or "learned",
            train=self.cfg,
            episodes=self.episodes,
            backend=self.backend,
            eval_backend=self.eval_backend,
        )

    @property
    def total_updates(self) -> int:
        return 1 if self.cfg is None else outer_iterations(self.cfg.total_steps, self.cfg.ppo.batch_size)


def prepare_transfer(
    *,
    registry: Registry,
    reward_id: str,
    dist: str,
    mode: str = "reward",
    steps: int | None = None,
    episodes: int = 100,
    backend: str = "torch",
    eval_backend: str | None = None,
    env: str | None = None,
) -> TransferPlan:
    """Check a transfer request (ids, mode, distribution, backends, budget); BcirlError when bad."""
    if mode not in MODES:
        raise BcirlError(f"unknown mode {mode!r}; choose one of {', '.join(MODES)}", field="mode")
    if not 1 <= episodes <= ceiling("episodes"):
        raise BcirlError(f"must be 1 .. {ceiling('episodes'):,}, got {episodes}", field="episodes")
    if steps is not None and not 1 <= steps <= ceiling("steps"):
        raise BcirlError(f"must be 1 .. {ceiling('steps'):,} env steps, got {steps}", field="steps")
    parent: ArtefactMeta | None = None
    registry = with_shipped(registry, reward_id)  # reach:r1 with a plain Registry too
    if reward_id in GT_REWARDS:
        if env is None:
            raise BcirlError(f"{reward_id} is the env's own reward: name the env too", field="env")
        if mode != "reward":
            raise BcirlError(
                f"{mode!r} needs a learned policy; reward {reward_id} has none (use mode 'reward')", field="mode"
            )
        env_id, method = env, reward_id
        env_class(env_id)
    else:
        parent = registry.get(reward_id)  # BcirlError for a malformed or unknown id
        if parent.kind == "policy":
            if mode != "policy":
                raise BcirlError(
                    f"artefact {reward_id} is a {parent.method} policy with no reward: "
                    f"only zero-shot transfer (mode 'policy') applies, not {mode!r}",
                    field="mode",
                )
        elif parent.kind != "reward":
            raise BcirlError(f"artefact {reward_id} is a {parent.kind}, not a reward or a policy", field="reward")
        if env is not None and env != parent.env:
            raise BcirlError(f"reward {reward_id} was learned on {parent.env!r}, not {env!r}", field="env")
        if mode != "reward" and POLICY_FILE not in parent.files:
            raise BcirlError(
                f"{mode} needs the policy trained during reward learning, "
                f"but {parent.method} reward {reward_id} has no {POLICY_FILE}",
                field="mode",
            )
        env_id, method = parent.env, parent.method

    cls = env_class(env_id)
    if reward_id == "gt-sparse" and cls.own_reward:
        raise BcirlError(f"env {env_id!r} has no sparse reward; use gt-dense (its own reward)", field="reward")
    if hasattr(cls, "check_dist"):  # a gym env: a distribution is a kwargs label (envs/gym_env.py)
        cls.check_dist(dist)
    elif dist not in cls.distributions:
        raise BcirlError(
            f"unknown distribution {dist!r} for env {env_id!r}; choose one of {', '.join(cls.distributions)}",
            field="dist",
        )
    eval_backend = eval_backend or backend
    for name, b in (("backend", backend), ("eval_backend", eval_backend)):
        cls.check_backend(b, field=name)
    cfg = None
    if mode != "policy":
        ppo = method_ppo(parent.method, parent.config) if parent is not None else None
        cfg = train_config(env_id, reward="learned" if parent is not None else reward_id, steps=steps, ppo=ppo)
        if cfg.total_steps < cfg.ppo.batch_size:
            raise BcirlError(
                f"{cfg.total_steps} is less than one PPO update ({cfg.ppo.batch_size} env steps)", field="steps"
            )
        if cfg.ppo.num_steps != cls.horizon:
            raise BcirlError(
                f"the transfer preset for {env_id} rolls out {cfg.ppo.num_steps} steps, "
                f"the env's horizon is {cls.horizon}",
                field="env",
            )
    return TransferPlan(
        env_id=env_id,
        method=method,
        reward_id=reward_id,
        parent=parent,
        mode=mode,
        dist=dist,
        episodes=episodes,
        backend=backend,
        eval_backend=eval_backend,
        cfg=cfg,
    )

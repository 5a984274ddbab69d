"""Configs as pydantic models; the paper's hyperparameters (appendix tables) as named presets.

Where the paper and the authors' release disagree we follow the paper and say so in a comment.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from bcirl_cli.errors import BcirlError


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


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
    # Scale applied to the reward's random initial output layer (1 = PyTorch's default init).
    reward_init_gain: float = Field(1.0, gt=0)
    # Adam moments of the inner policy optimiser: "carry" keeps them (detached) across reward
    # steps like ordinary PPO; "fresh" restarts them every update as the authors' release does.
    inner_adam: Literal["carry", "fresh"] = "carry"
    # BC loss measured on executed actions: a demo action at the [-1, 1] bound is matched by any
    # command past it (see methods/bcirl.bc_loss). False = the authors' plain squared error.
    clip_aware_bc: bool = True
    eval_every: int = Field(100, ge=1, description="outer iterations between evaluations")
    eval_episodes: int = Field(100, ge=1)
    checkpoint_every: int = Field(500, ge=1, description="outer iterations between checkpoints")


PRESETS: dict[str, dict[str, _Config]] = {}


def _pm_ppo(**kw: object) -> PPOConfig:
    return PPOConfig(**kw)  # type: ignore[arg-type]


# Point mass (paper Table "2D navigation without obstacle"): policy batch 1280 = 256 envs x 5
# steps, 4 minibatches x 4 epochs (the release uses 2 epochs for BC-IRL), entropy 1e-4.
PRESETS["pointmass"] = {
    # tanh on the policy mean (the release leaves it unsquashed): PPO pushes an unsquashed mean
    # far past the action clip, where the reward can no longer steer it (see README, BC-IRL notes)
    "bcirl": BCIRLConfig(ppo=_pm_ppo(lr=1e-4, lr_decay=True, squash_mean=True), reward_lr=1e-4, reward_batch=20),
    "expert": TrainConfig(ppo=_pm_ppo(lr=3e-4, lr_decay=True), total_steps=1_000_000),
    "transfer": TrainConfig(ppo=_pm_ppo(lr=1e-4, lr_decay=True), total_steps=5_000_000, reward="learned"),
}
# Point mass with obstacle: T = 50, policy batch 6400 = 128 envs x 50, policy lr 3e-4, reward
# batch 256, 15M steps of reward learning (the paper; the release uses 2e7).
_pmo = dict(num_envs=128, num_steps=50, lr=3e-4, lr_decay=True)
PRESETS["pointmass-obstacle"] = {
    "bcirl": BCIRLConfig(ppo=_pm_ppo(**_pmo), total_steps=15_000_000, reward_lr=1e-4, reward_batch=256),
    "expert": TrainConfig(ppo=_pm_ppo(**_pmo), total_steps=5_000_000),
    "transfer": TrainConfig(ppo=_pm_ppo(**_pmo), total_steps=5_000_000, reward="learned"),
}


def preset(env: str, method: str) -> _Config:
    """The paper's config for (env, method); a clear error when there is none."""
    try:
        return PRESETS[env][method]
    except KeyError:
        have = ", ".join(sorted(PRESETS.get(env, {}))) or "none"
        raise BcirlError(f"no preset for --env {env!r} with method {method!r} (have: {have})") from None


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
PRESETS["fetch"] = {
    "bcirl": BCIRLConfig(ppo=_fetch_ppo, total_steps=1_000_000, reward_lr=3e-4, reward_batch=128),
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
PRESETS["trifinger"] = {
    "bcirl": BCIRLConfig(ppo=_trifinger_ppo, total_steps=500_000, reward_lr=1e-3, reward_batch=6),
    "expert": TrainConfig(ppo=_trifinger_expert_ppo, total_steps=200_000),
    "transfer": TrainConfig(ppo=_trifinger_ppo, total_steps=100_000, reward="learned"),
}
# ---- end of Fetch and TriFinger reach presets ----

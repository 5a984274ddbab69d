"""Point mass, without and with the obstacle (paper appendix, "2D navigation" tables)."""

from __future__ import annotations

from bcirl_cli.config import (
    AIRLConfig,
    BCConfig,
    BCIRLConfig,
    BCIRLMPCConfig,
    FIRLConfig,
    GAILConfig,
    GCLConfig,
    MaxEntConfig,
    PPOConfig,
    TrainConfig,
    _Config,
)

# Policy batch 1280 = 256 envs x 5 steps, 4 minibatches x 4 epochs (the release uses 2 epochs for
# BC-IRL), entropy 1e-4.
# BC-IRL's settings beyond the paper (why: docs/methods.md, "BC-IRL deviations"):
# - ppo.squash_mean: tanh on the policy mean, so PPO cannot push it far past the action clip,
#   where the reward no longer steers it;
# - reward_init_gain 0.01: the reward starts flat, not as a random tilt PPO climbs to a wall;
# - reward_feature_gain 4: tanh units that bend within ~0.4 of state, so the reward can peak at the goal.
POINTMASS: dict[str, _Config] = {
    "bcirl": BCIRLConfig(
        ppo=PPOConfig(lr=1e-4, lr_decay=True, squash_mean=True),
        reward_lr=1e-4,
        reward_batch=20,
        reward_init_gain=0.01,
        reward_feature_gain=4.0,
    ),
    "expert": TrainConfig(ppo=PPOConfig(lr=3e-4, lr_decay=True), total_steps=1_000_000),
    "transfer": TrainConfig(ppo=PPOConfig(lr=1e-4, lr_decay=True), total_steps=5_000_000, reward="learned"),
}

# With the obstacle: T = 50, policy batch 6400 = 128 envs x 50, policy lr 3e-4, reward batch 256,
# 15M steps of reward learning (the paper; the release uses 2e7).
_OBSTACLE_PPO = dict(num_envs=128, num_steps=50, lr=3e-4, lr_decay=True)
# BC-IRL: the point-mass init settings and tanh mean (with PyTorch's init and an unsquashed mean
# the policy is pushed into the obstacle and stays); reward lr 3e-4, which the paper does not
# give for this task (docs/obstacle.md compares it with 1e-4).
OBSTACLE: dict[str, _Config] = {
    "bcirl": BCIRLConfig(
        ppo=PPOConfig(**_OBSTACLE_PPO, squash_mean=True),
        total_steps=15_000_000,
        reward_lr=3e-4,
        reward_batch=256,
        reward_init_gain=0.01,
        reward_feature_gain=4.0,
    ),
    "expert": TrainConfig(ppo=PPOConfig(**_OBSTACLE_PPO), total_steps=5_000_000),
    "transfer": TrainConfig(ppo=PPOConfig(**_OBSTACLE_PPO), total_steps=5_000_000, reward="learned"),
}


def _baselines(ppo_kw: dict, total_steps: int, reward_batch: int, lr_override: float | None = None) -> dict:
    """Every baseline with the paper's per-method policy lr/decay over the task's batch. MaxEnt's
    policy settings do not apply: exact MaxEnt learns no policy (its Train cell is NA)."""

    def ppo(lr: float, decay: bool) -> PPOConfig:
        return PPOConfig(**{**ppo_kw, "lr": lr_override or lr, "lr_decay": decay})

    common = dict(total_steps=total_steps, reward_batch=reward_batch)
    return {
        # AIRL and GCL as the paper ran them: the raw Gaussian log pi, policy-only importance weights;
        # the corrections are named variants (bcirl_cli/runs/variants.py: executed-logprob, mixture-proposal)
        "airl": AIRLConfig(ppo=ppo(1e-4, True), reward_lr=1e-3, logprob="raw", **common),
        "gcl": GCLConfig(ppo=ppo(3e-4, True), reward_lr=3e-4, proposal="policy", **common),
        "maxent": MaxEntConfig(reward_lr=1e-3, reward_batch=reward_batch),
        "firl": FIRLConfig(ppo=ppo(3e-4, False), reward_lr=3e-4, reward_clamp=10.0, **common),
        "gail": GAILConfig(ppo=ppo(1e-4, True), reward_lr=1e-3, **common),
        "bc": BCConfig(ppo=ppo(1e-4, False), batch=reward_batch, lr=1e-3),
        "bcirl-mpc": BCIRLMPCConfig(reward_batch=reward_batch),
    }


POINTMASS.update(_baselines({}, 5_000_000, 20))
# obstacle: policy lr 3e-4 for every method, reward batch 256, policy batch 6400, 15M steps
OBSTACLE.update(_baselines(_OBSTACLE_PPO, 15_000_000, 256, lr_override=3e-4))
# MPC through T = 50 steps is slow per iteration and the paper reports it fails here
# (rejected steps give no action gradient), so 250 iterations.
OBSTACLE["bcirl-mpc"] = BCIRLMPCConfig(reward_batch=256, iterations=250)

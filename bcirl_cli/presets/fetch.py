"""Fetch reach (paper appendix, Fetch table; envs/fetch.py). Results: docs/reach.md."""

from __future__ import annotations

from typing import Any

from bcirl_cli.config import AIRLConfig, BCConfig, BCIRLConfig, GAILConfig, PPOConfig, TrainConfig, _Config

# 1 hidden layer of 128 tanh units for policy and reward (paper appendix). Policy batch 4096 in
# the paper; rollouts here are whole 20-step episodes, so 205 envs x 20 steps = 4100 (the nearest
# multiple of 20 that splits into 4 minibatches). 4 minibatches x 4 epochs, entropy 0, policy lr
# 3e-4 without decay, reward lr 3e-4, reward batch 128, 1M env steps per run.
PPO = PPOConfig(
    num_envs=205, num_steps=20, lr=3e-4, lr_decay=False, epochs=4, minibatches=4, ent_coef=0.0, hidden=(128,)
)
# Expert (the paper gives none): lr 1e-3 and an initial log-std of -1 (std 0.37 of the action
# box), with which every seed reaches the goals; with the policy's own settings some do not.
EXPERT_PPO = PPO.model_copy(update={"lr": 1e-3, "init_log_std": -1.0})
# The reward (and discriminator) settings the paper does not give, shared by every method:
# - reward_inputs "fetch-relative": [joints, goal - ee], so what is learnt carries to new goals;
# - reward_init_gain 0.01 / reward_feature_gain 4 (as on point mass): a flat start, and units
#   that can peak at the goal.
REWARD_SHAPE: dict[str, Any] = dict(reward_inputs="fetch-relative", reward_init_gain=0.01, reward_feature_gain=4.0)
# BC-IRL keeps the paper's lr, batch and budget, and adds: no reward-lr decay (the paper does not
# say it decays, and 1M steps are only 243 reward steps); initial log-std -1, as for the expert.
BCIRL_PPO = PPO.model_copy(update={"init_log_std": -1.0})
# AIRL and GAIL: the paper's reward lr 1e-4, reward batch 128, policy lr 1e-4 with decay. AIRL's
# logit is f alone (logprob "none"): with log pi in it, demo actions at the action bound saturate
# every expert logit under a narrow policy (docs/reach.md).
ADVERSARIAL_PPO = PPO.model_copy(update={"lr": 1e-4, "lr_decay": True, "init_log_std": -1.0})

PRESETS: dict[str, _Config] = {
    "bcirl": BCIRLConfig(
        ppo=BCIRL_PPO, total_steps=1_000_000, reward_lr=3e-4, reward_batch=128, reward_lr_decay=False, **REWARD_SHAPE
    ),
    "expert": TrainConfig(ppo=EXPERT_PPO, total_steps=1_000_000),
    "transfer": TrainConfig(ppo=PPO, total_steps=1_000_000, reward="learned"),
    "airl": AIRLConfig(
        ppo=ADVERSARIAL_PPO, total_steps=1_000_000, reward_lr=1e-4, reward_batch=128, logprob="none", **REWARD_SHAPE
    ),
    "gail": GAILConfig(ppo=ADVERSARIAL_PPO, total_steps=1_000_000, reward_lr=1e-4, reward_batch=128, **REWARD_SHAPE),
    "bc": BCConfig(ppo=PPO.model_copy(update={"lr": 1e-4, "lr_decay": False}), lr=1e-4, batch=128),
}

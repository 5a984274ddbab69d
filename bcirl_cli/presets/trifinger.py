"""TriFinger reach (paper appendix, TriFinger table; envs/trifinger.py). Results: docs/trifinger.md."""

from __future__ import annotations

from bcirl_cli.config import AIRLConfig, BCConfig, BCIRLConfig, PPOConfig, TrainConfig, _Config

# Policy batch 40 = 8 envs x 5 steps, 4 minibatches x 2 epochs, entropy 0.005, policy lr 1e-4
# without decay, reward lr 1e-3, reward batch 6; 500k steps of reward learning and 100k for each
# test-time policy.
PPO = PPOConfig(
    num_envs=8, num_steps=5, lr=1e-4, lr_decay=False, epochs=2, minibatches=4, ent_coef=0.005, hidden=(128,)
)
# Expert, and the test-time policies of transfers: lr 1e-3 decaying to 0 and an initial log-std
# of -1; with the paper's lr 1e-4 and std 1, PPO on the true reward is far from the goal within
# the 100k-step transfer budget.
EXPERT_PPO = PPO.model_copy(update={"lr": 1e-3, "lr_decay": True, "init_log_std": -1.0})
# BC-IRL: the inner policy takes the expert's settings and a tanh mean; its reward sees the joint
# angles centred on the demo's start (reward_inputs "trifinger-centred": on raw angles every tanh
# unit is nearly linear over the reachable set) and starts flat (reward_init_gain 0.01).
BCIRL_PPO = EXPERT_PPO.model_copy(update={"squash_mean": True})

PRESETS: dict[str, _Config] = {
    "bcirl": BCIRLConfig(
        ppo=BCIRL_PPO,
        total_steps=500_000,
        reward_lr=1e-3,
        reward_batch=6,
        reward_init_gain=0.01,
        reward_inputs="trifinger-centred",
    ),
    "expert": TrainConfig(ppo=EXPERT_PPO, total_steps=200_000),
    "transfer": TrainConfig(ppo=EXPERT_PPO, total_steps=100_000, reward="learned"),
    # AIRL: the paper's reward lr 1e-3, reward batch 6, policy lr 1e-3, on the raw observation
    # (the centred input did worse for AIRL: docs/trifinger.md). First reward layer x 4
    # (reward_feature_gain): on raw angles the units bend over the whole reachable set, so the
    # reward cannot peak sharply at the goal; x 4 was nearer on each of seeds 0-2 at 500k steps.
    "airl": AIRLConfig(
        ppo=PPO.model_copy(update={"lr": 1e-3}),
        total_steps=500_000,
        reward_lr=1e-3,
        reward_batch=6,
        reward_feature_gain=4.0,
    ),
    "bc": BCConfig(ppo=PPO, lr=1e-3, batch=5),
}

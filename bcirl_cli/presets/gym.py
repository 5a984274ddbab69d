"""Generic presets for a ``gym:ID`` env: one per method, sized from the env's horizon.

The paper tunes nothing for a user's env, so these are plain, documented starting points
(docs/byo-env.md); change any setting with ``--set KEY=VALUE``. Rollouts are whole episodes, so a
PPO batch is ``num_envs x horizon`` with ``num_envs`` the multiple of 4 nearest to 4096 / horizon
(at least 4): about 4k transitions a batch, split into 4 minibatches, 4 epochs (the paper's
point-mass split). Budgets: 1M env steps for the expert, reward learning and each transfer.
"""

from __future__ import annotations

from typing import Any

from bcirl_cli import config as C
from bcirl_cli.errors import BcirlError

#: transitions per PPO batch the env count is chosen for
TARGET_BATCH = 4096
STEPS = 1_000_000


def gym_ppo(horizon: int, **kw: object) -> C.PPOConfig:
    num_envs = max(4, 4 * round(TARGET_BATCH / horizon / 4))
    base = dict(
        num_envs=num_envs,
        num_steps=horizon,
        lr=3e-4,
        lr_decay=True,
        epochs=4,
        minibatches=4,
        ent_coef=0.0,
        hidden=(128, 128),
    )
    return C.PPOConfig(**{**base, **kw})


def gym_preset(env_id: str, method: str) -> C._Config:
    """The generic config of ``method`` on gym env ``env_id`` (BcirlError for a method that cannot run on it)."""
    from bcirl_cli.envs import env_class
    from bcirl_cli.methods import METHODS

    cls = env_class(env_id)
    if method in METHODS:  # maxent and bcirl-mpc: their entries say why they cannot run here
        METHODS[method].check_env(env_id, cls.obs_dim)
    horizon = cls.horizon
    ppo = gym_ppo(horizon)
    # a reward that starts near zero (output layer x 0.01), as on every built-in task: PPO does not
    # first climb a random landscape; BC-IRL's policy mean is tanh-squashed as there
    adv: dict[str, Any] = dict(
        total_steps=STEPS, reward_lr=3e-4, reward_batch=256, reward_init_gain=0.01, eval_every=10, eval_episodes=20
    )
    presets: dict[str, C._Config] = {
        "expert": C.TrainConfig(ppo=ppo, total_steps=STEPS, eval_every=10, eval_episodes=20),
        "transfer": C.TrainConfig(ppo=ppo, total_steps=STEPS, reward="learned", eval_every=10, eval_episodes=20),
        "bcirl": C.BCIRLConfig(
            ppo=gym_ppo(horizon, squash_mean=True),
            total_steps=STEPS,
            reward_lr=3e-4,
            reward_batch=256,
            reward_init_gain=0.01,
            eval_every=10,
            eval_episodes=20,
            checkpoint_every=50,
        ),
        "airl": C.AIRLConfig(ppo=ppo, checkpoint_every=50, **adv),
        "gail": C.GAILConfig(ppo=ppo, checkpoint_every=50, **adv),
        "gcl": C.GCLConfig(ppo=ppo, checkpoint_every=50, **adv),
        "firl": C.FIRLConfig(ppo=ppo, checkpoint_every=50, **adv),
        "bc": C.BCConfig(ppo=ppo, lr=1e-3, batch=256, iterations=5_000, eval_episodes=20),
    }
    # the reward probe (``presets.PROBES``): about every third of the run, 200k env steps
    probe = {"probe_every": max(1, STEPS // ppo.batch_size // 3), "probe_steps": 200_000}
    for m in ("bcirl", "airl", "gail", "gcl", "firl"):
        presets[m] = presets[m].model_copy(update=probe)
    try:
        return presets[method]
    except KeyError:
        raise BcirlError(
            f"env {env_id!r} has no preset for method {method!r} (have: {', '.join(sorted(presets))})", field="method"
        ) from None

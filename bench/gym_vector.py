"""Benchmark: env steps/s of a gym:ID env through the batched adapter, sync vs async vector env.

A rollout is what PPO collects: reset, then ``horizon`` steps of every copy with actions from a
small MLP policy (the preset's 128 x 128), so the rate includes the torch <-> numpy boundary.
``sync`` steps the copies in this process one after another; ``async`` runs one subprocess per
copy (gymnasium's AsyncVectorEnv) and pays a pipe round trip per step. Prints a table and writes
bench/results/gym_vector.json.

    python bench/gym_vector.py [--env gym:Pendulum-v1] [--envs 4 20] [--rollouts 3] [--busy-ms 0 1]

``--busy-ms X`` also times ``bench/BusyPendulum-v0``: Pendulum whose every step first spins the
CPU for X ms, standing in for a simulator with a costly step (MuJoCo, pybullet).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path


class BusyPendulum:
    """Pendulum-v1 plus ``busy_ms`` of pure-Python CPU work per step (registered below)."""

    @staticmethod
    def make(busy_ms: float = 1.0, **kw):
        import gymnasium as gym

        class Busy(gym.Wrapper):
            def step(self, action):
                end = time.perf_counter() + busy_ms / 1000
                while time.perf_counter() < end:
                    pass
                return self.env.step(action)

        return Busy(gym.make("Pendulum-v1", **kw))


def _register() -> None:
    import gymnasium as gym

    if "bench/BusyPendulum-v0" not in gym.registry:
        gym.register("bench/BusyPendulum-v0", entry_point=BusyPendulum.make, max_episode_steps=200)


def rate(env_name: str, num_envs: int, backend: str, rollouts: int) -> dict:
    import torch

    from bcirl_cli.config import PPOConfig
    from bcirl_cli.envs import make_env
    from bcirl_cli.rl.agent import Agent

    torch.set_num_threads(1)
    _register()
    env = make_env(env_name, num_envs=num_envs, seed=0, backend=backend)
    agent = Agent.create(
        obs_dim=env.obs_dim,
        act_dim=env.act_dim,
        cfg=PPOConfig(num_envs=num_envs, num_steps=env.horizon, minibatches=1),
        seed=0,
    )
    env.reset_torch(0)  # start-up (subprocesses) is not timed
    start = time.perf_counter()
    with torch.no_grad():
        for _ in range(rollouts):
            obs = env.reset_torch()
            for _ in range(env.horizon):
                obs = env.step_torch(agent.act(obs)).obs
    seconds = time.perf_counter() - start
    env.close()
    steps = rollouts * env.horizon * num_envs
    return {
        "env": env_name,
        "num_envs": num_envs,
        "backend": backend,
        "steps": steps,
        "seconds": round(seconds, 3),
        "steps_per_s": round(steps / seconds),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--env", default="gym:Pendulum-v1")
    ap.add_argument("--envs", type=int, nargs="+", default=[4, 20])
    ap.add_argument("--rollouts", type=int, default=3)
    ap.add_argument("--busy-ms", type=float, nargs="*", default=[1.0])
    args = ap.parse_args()
    envs = [args.env] + [f"gym:bench/BusyPendulum-v0[busy_ms={ms:g}]" for ms in args.busy_ms]
    rows = [rate(e, n, b, args.rollouts) for e in envs for n in args.envs for b in ("sync", "async")]
    print(f"{'env':<44} {'envs':>5} {'backend':<7} {'steps/s':>9}")
    for r in rows:
        print(f"{r['env']:<44} {r['num_envs']:>5} {r['backend']:<7} {r['steps_per_s']:>9}")
    out = Path(__file__).parent / "results" / "gym_vector.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(
        json.dumps({"machine": {"cpus": os.cpu_count(), "python": platform.python_version()}, "rows": rows}, indent=2)
        + "\n"
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

"""Environment throughput of the Fetch and TriFinger reach backends, plus the scripted experts.

    python bench/envs.py [--steps 300] [--envs 4096] [--bullet-envs 8] [--bullet-steps 100]

Torch backend: ``--envs`` copies stepped with uniform random actions for ``--steps`` steps
(resetting whenever the episode ends, which every copy does together), at 1 and at 2 torch
threads. pybullet backend: ``--bullet-envs`` DIRECT clients in this one process. Env steps/s =
copies x steps / wall time, resets included. The expert rows report the scripted experts'
success rate (Fetch) or mean final distance (TriFinger) over 4096 torch-backend episodes per
distribution. Prints a table and writes ``bench/results/envs.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch

from bcirl_cli.envs.experts import run_expert
from bcirl_cli.envs.fetch import FetchReachEnv
from bcirl_cli.envs.trifinger import TriFingerReachEnv

ENVS = {"fetch": FetchReachEnv, "trifinger": TriFingerReachEnv}


@torch.no_grad()
def steps_per_second(cls, *, backend: str, num_envs: int, steps: int, threads: int) -> float:
    torch.set_num_threads(threads)
    env = cls(num_envs=num_envs, dist="hard", seed=0, backend=backend)
    g = torch.Generator().manual_seed(0)
    env.reset_torch(0)
    for _ in range(3):  # warm up
        if env.step_torch(torch.rand(num_envs, cls.act_dim, generator=g) * 2 - 1).done:
            env.reset_torch()
    env.reset_torch(0)
    start = time.perf_counter()
    for _ in range(steps):
        res = env.step_torch(torch.rand(num_envs, cls.act_dim, generator=g) * 2 - 1)
        if res.done:
            env.reset_torch()
    elapsed = time.perf_counter() - start
    env.close()
    return num_envs * steps / elapsed


def expert_rows(episodes: int) -> list[dict]:
    torch.set_num_threads(1)
    rows = []
    for name, cls in ENVS.items():
        for dist in cls.distributions:
            final = run_expert(cls(num_envs=episodes, dist=dist, seed=0), seed=0)
            rows.append(
                {
                    "env": name,
                    "dist": dist,
                    "episodes": episodes,
                    "success_rate": float((final < cls.success_threshold).float().mean()),
                    "mean_final_distance": float(final.mean()),
                    "max_final_distance": float(final.max()),
                }
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--envs", type=int, default=4096)
    ap.add_argument("--bullet-envs", type=int, default=8)
    ap.add_argument("--bullet-steps", type=int, default=100)
    ap.add_argument("--expert-episodes", type=int, default=4096)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "envs.json")
    args = ap.parse_args()

    rows = []
    for name, cls in ENVS.items():
        for threads in (1, 2):
            sps = steps_per_second(cls, backend="torch", num_envs=args.envs, steps=args.steps, threads=threads)
            rows.append(
                {"env": name, "backend": "torch", "num_envs": args.envs, "threads": threads, "steps_per_s": sps}
            )
        sps = steps_per_second(cls, backend="pybullet", num_envs=args.bullet_envs, steps=args.bullet_steps, threads=1)
        rows.append(
            {"env": name, "backend": "pybullet", "num_envs": args.bullet_envs, "threads": 1, "steps_per_s": sps}
        )

    print(f"{'env':10s} {'backend':9s} {'envs':>6s} {'threads':>7s} {'env steps/s':>12s}")
    for r in rows:
        print(f"{r['env']:10s} {r['backend']:9s} {r['num_envs']:6d} {r['threads']:7d} {r['steps_per_s']:12,.0f}")

    experts = expert_rows(args.expert_episodes)
    print(f"\n{'env':10s} {'dist':14s} {'expert success':>14s} {'mean final dist (m)':>20s}")
    for r in experts:
        print(f"{r['env']:10s} {r['dist']:14s} {r['success_rate']:14.4f} {r['mean_final_distance']:20.5f}")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    meta = {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "cpus": os.cpu_count(),
        "load_avg_1min": os.getloadavg()[0],
        "steps": args.steps,
        "bullet_steps": args.bullet_steps,
    }
    args.out.write_text(json.dumps({"meta": meta, "throughput": rows, "experts": experts}, indent=2) + "\n")
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()

"""Benchmark: plain PPO on pointmass's hand-engineered reward — steps/s and the distance reached.

    python bench/ppo.py [--steps 1000000] [--lr 3e-4] [--threads 1]

Prints a table (env steps/s, wall time, final mean distance on train over 100 deterministic
episodes, with its standard error) and writes bench/results/ppo.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "ppo.json")
    args = ap.parse_args()

    import torch
    from rich.console import Console
    from rich.table import Table

    from bcirl_cli.config import PPOConfig
    from bcirl_cli.envs import make_env
    from bcirl_cli.rl.seeds import Seeds
    from bcirl_cli.rl.train import train_ppo

    torch.set_num_threads(args.threads)
    cfg = PPOConfig(lr=args.lr, lr_decay=True)  # 256 envs x 5 steps, 4 epochs x 4 minibatches
    env = make_env("pointmass", num_envs=cfg.num_envs, seed=args.seed)
    eval_env = make_env("pointmass", num_envs=100, seed=args.seed + 1)
    start = time.perf_counter()
    res = train_ppo(
        env=env,
        eval_env=eval_env,
        reward_fn=None,
        cfg=cfg,
        total_steps=args.steps,
        seeds=Seeds(args.seed),
        eval_every=10**9,
    )
    elapsed = time.perf_counter() - start
    row = {
        "steps": res.steps,
        "seconds": elapsed,
        "env_steps_per_s": res.steps / elapsed,
        "final_distance": res.final.mean,
        "final_distance_se": res.final.stderr,
        "lr": args.lr,
        "threads": args.threads,
        "machine": platform.processor() or platform.machine(),
    }
    table = Table(title="PPO on pointmass (hand-engineered dense reward), 256 envs x 5 steps")
    for col in ("env steps", "wall (s)", "env steps/s", "final distance (train)"):
        table.add_column(col, justify="right")
    table.add_row(
        f"{res.steps:,}",
        f"{elapsed:.1f}",
        f"{row['env_steps_per_s']:,.0f}",
        f"{res.final.mean:.4f} +- {res.final.stderr:.4f}",
    )
    Console().print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(row, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

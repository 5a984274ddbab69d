"""Benchmark: BC-IRL outer iterations/s, env steps/s and peak memory on pointmass.

256 envs x 5 steps per iteration, for two inner loops: the paper's (4 epochs x 4 minibatches)
and the authors' release's (2 x 4). Each setting runs in a fresh subprocess so that its peak
resident memory is its own. Prints a table and writes bench/results/bcirl_update.json.

    python bench/bcirl_update.py [--iterations 300] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

SETTINGS = {"paper (4 epochs x 4 minibatches)": 4, "release (2 epochs x 4 minibatches)": 2}


def run_one(epochs: int, iterations: int, threads: int) -> dict:
    import torch

    from bcirl_cli.config import preset
    from bcirl_cli.envs import make_env
    from bcirl_cli.methods.base import Demos
    from bcirl_cli.methods.bcirl import learn_bcirl

    torch.set_num_threads(threads)
    cfg = preset("pointmass", "bcirl")
    cfg = cfg.model_copy(update={"ppo": cfg.ppo.model_copy(update={"epochs": epochs}),
                                 "total_steps": cfg.ppo.batch_size * iterations, "eval_every": 10**9})
    # synthetic demos of the right shape: the timing does not depend on their content
    gen = torch.Generator().manual_seed(0)
    obs = torch.rand(20, 2, generator=gen) * 2 - 1
    demos = Demos(obs=obs, actions=-obs.clamp(-1, 1), next_obs=obs * 0.75)
    env = make_env("pointmass", num_envs=cfg.ppo.num_envs, seed=0)
    eval_env = make_env("pointmass", num_envs=100, seed=1)
    warm = cfg.model_copy(update={"total_steps": cfg.ppo.batch_size * 10})
    learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=warm, seed=0)  # warm-up
    start = time.perf_counter()
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seed=0)
    elapsed = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"epochs": epochs, "minibatches": cfg.ppo.minibatches, "iterations": iterations,
            "seconds": elapsed, "iterations_per_s": iterations / elapsed,
            "env_steps_per_s": res.env_steps / elapsed, "peak_rss_mb": peak_mb, "threads": threads}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)  # child mode: epochs
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bcirl_update.json")
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args.one, args.iterations, args.threads)))
        return

    rows = {}
    for name, epochs in SETTINGS.items():
        cmd = [sys.executable, __file__, "--one", str(epochs), "--iterations", str(args.iterations),
               "--threads", str(args.threads)]
        rows[name] = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1])

    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"BC-IRL on pointmass, 256 envs x 5 steps, {args.iterations} iterations, {args.threads} thread(s)")
    for col in ("inner loop", "iter/s", "env steps/s", "s/iter", "peak RSS (MB)"):
        table.add_column(col, justify="right")
    for name, r in rows.items():
        table.add_row(name, f"{r['iterations_per_s']:.1f}", f"{r['env_steps_per_s']:,.0f}",
                      f"{1 / r['iterations_per_s']:.4f}", f"{r['peak_rss_mb']:.0f}")
    Console().print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"machine": platform.processor() or platform.machine(), "python": platform.python_version(),
               "results": rows}
    args.out.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

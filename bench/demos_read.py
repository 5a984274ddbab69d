"""Benchmark: reading a demo file is linear in its episodes, and how long the largest file the
layout allows (``MAX_EPISODES``) takes.

Writes point-mass demo files of each size (5-step episodes: the layout's per-dataset overhead is
what dominates, so this is the slowest case per byte), reads each ``--repeats`` times with
``read_demos`` (every check included) and reports the best time, the time per episode, and the
ratio of the largest size's per-episode time to the smallest's (1.0: linear). Prints a table and
writes bench/results/demos_read.json.

    python bench/demos_read.py [--sizes 500,2000,8000] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bcirl_cli.demos.hdf5 import read_demos, write_demos  # noqa: E402
from bcirl_cli.demos.layout import MAX_EPISODES, DemoSet, Episode  # noqa: E402
from bcirl_cli.envs import env_class  # noqa: E402


def _demos(n: int) -> DemoSet:
    env = env_class("pointmass")
    rng = np.random.default_rng(0)
    t, o, a = env.horizon, env.obs_dim, env.act_dim
    episodes = [
        Episode.of(
            observations=rng.uniform(-1, 1, (t, o)).astype(np.float32),
            actions=rng.uniform(-1, 1, (t, a)).astype(np.float32),
            next_observations=rng.uniform(-1, 1, (t, o)).astype(np.float32),
            rewards=np.zeros(t, np.float32),
            terminals=np.arange(t) == t - 1,
            policy_means=rng.uniform(-1, 1, (t, a)).astype(np.float32),
        )
        for _ in range(n)
    ]
    return DemoSet.build(episodes, env_id="pointmass", dist="train", seed=0, expert_metric=0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="500,2000,8000", help="episodes per file, comma-separated")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            path = Path(tmp) / f"d{n}.h5"
            write_demos(path, _demos(n))
            best = float("inf")
            for _ in range(args.repeats):
                start = time.perf_counter()
                read_demos(path, env="pointmass")
                best = min(best, time.perf_counter() - start)
            mb = path.stat().st_size / 1e6
            rows.append({"episodes": n, "mb": mb, "best_s": best, "ms_per_episode": 1e3 * best / n})
    ratio = rows[-1]["ms_per_episode"] / rows[0]["ms_per_episode"]
    largest = rows[-1]["ms_per_episode"] * MAX_EPISODES / 1e3
    print(f"{'episodes':>9} {'MB':>7} {'best s':>8} {'ms/episode':>11}")
    for r in rows:
        print(f"{r['episodes']:>9,} {r['mb']:>7.1f} {r['best_s']:>8.2f} {r['ms_per_episode']:>11.2f}")
    print(f"per-episode time, largest size / smallest: {ratio:.2f} (1.0: linear)")
    print(f"a file of MAX_EPISODES = {MAX_EPISODES:,} episodes at the largest size's rate: about {largest:.0f} s")
    out = ROOT / "bench" / "results" / "demos_read.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    summary = {"rows": rows, "linearity_ratio": ratio, "max_episodes": MAX_EPISODES, "max_episodes_s": largest}
    summary["machine"] = {"cpu": platform.processor() or platform.machine(), "load_1min": load}
    out.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()

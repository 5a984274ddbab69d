"""Benchmark: what the reward probe costs a run, per task and method, at the presets.

For each (task, method) it times ``--iterations`` outer iterations of the preset's learning loop
(no evaluations, no probe) and one probe (``rl/probe.py``: a new policy trained for the preset's
``probe_steps``), then puts them together for a whole run at the preset's budget:

    probes' share = probes x probe time / (iterations x iteration time + probes x probe time)

Each row runs in a fresh subprocess, one torch thread. Prints a table and writes
bench/results/probe_cost.json.

    python bench/probe_cost.py [--iterations 20] [--rows fetch,trifinger]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: (task, method, variant or "") -> outer iterations timed (a task's iterations differ in cost)
ROWS = {
    ("pointmass", "bcirl", ""): 100,
    ("pointmass", "airl", ""): 100,
    ("pointmass", "bcirl", "population"): 40,
    ("pointmass-obstacle", "bcirl", ""): 20,
    ("pointmass-obstacle", "airl", ""): 20,
    ("pointmass-obstacle", "bcirl", "population"): 8,
    ("fetch", "bcirl", ""): 20,
    ("fetch", "airl", ""): 20,
    ("fetch", "bcirl", "population"): 8,
    ("trifinger", "bcirl", ""): 500,
    ("trifinger", "airl", ""): 500,
    ("trifinger", "bcirl", "population"): 200,
}


def run_row(env_id: str, method: str, variant: str, iterations: int) -> dict:
    import torch

    from bcirl_cli.envs import make_env
    from bcirl_cli.methods import method_spec
    from bcirl_cli.presets import preset
    from bcirl_cli.rl.probe import Probe
    from bcirl_cli.rl.seeds import Seeds
    from bcirl_cli.runs.learn import load_demos
    from bcirl_cli.runs.variants import variant_config

    torch.set_num_threads(1)
    cfg = variant_config(env_id, method, variant) if variant else preset(env_id, method)
    spec = method_spec(method)
    _, demos = load_demos(ROOT / "demos" / f"{env_id}.h5", env_id)
    env = make_env(env_id, num_envs=cfg.rollout_envs, seed=0)

    def learn(n: int) -> float:
        c = cfg.model_copy(
            update={"total_steps": cfg.budget_per_iteration * n, "eval_every": 10**9, "probe_every": None}
        )
        start = time.perf_counter()
        spec.learn(env=env, eval_env=make_env(env_id, num_envs=1, seed=1), demos=demos, cfg=c, seeds=Seeds(0))
        return time.perf_counter() - start

    learn(2)  # warm-up
    per_iteration = learn(iterations) / iterations
    probe = Probe(every=cfg.probe_every, steps=cfg.probe_steps, episodes=cfg.probe_episodes, ppo=cfg.ppo, seed=0)
    start = time.perf_counter()
    probe(env, _zero_reward(env.obs_dim))
    probe_seconds = time.perf_counter() - start
    n_probes = cfg.outer_iterations // cfg.probe_every
    run = cfg.outer_iterations * per_iteration
    return {
        "env": env_id,
        "method": method,
        "variant": variant,
        "outer_iterations": cfg.outer_iterations,
        "iteration_seconds": per_iteration,
        "probe_steps": cfg.probe_steps,
        "probes": n_probes,
        "probe_seconds": probe_seconds,
        "run_seconds_without_probes": run,
        "probe_share": n_probes * probe_seconds / (run + n_probes * probe_seconds),
    }


def _zero_reward(obs_dim: int):
    """A reward of the run's shape (the probe's cost does not depend on its values)."""
    from bcirl_cli.rl.nets import RewardNet, RewardSpec

    return RewardNet(RewardSpec(obs_dim=obs_dim), out_gain=0.01)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rows", help="comma-separated substrings of 'task method variant': only those rows")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "probe_cost.json")
    args = ap.parse_args()
    if args.one is not None:
        env_id, method, variant = args.one.split("|")
        print(json.dumps(run_row(env_id, method, variant, ROWS[(env_id, method, variant)])))
        return
    wanted = [w for w in (args.rows or "").split(",") if w]
    load = os.getloadavg()
    rows = []
    for key in ROWS:
        name = " ".join(k for k in key if k)
        if wanted and not any(w in name for w in wanted):
            continue
        out = subprocess.run(
            [sys.executable, __file__, "--one", "|".join(key)], check=True, capture_output=True, text=True
        ).stdout
        rows.append(json.loads(out.splitlines()[-1]))

    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"the reward probe's share of a run at the presets; 1 torch thread; load {load[0]:.1f} at the start"
    )
    for col in (
        "task",
        "method",
        "iterations",
        "s / iteration",
        "probes x steps",
        "s / probe",
        "run (min)",
        "probes' share",
    ):
        table.add_column(col, justify="right")
    for r in rows:
        label = r["method"] + (f" ({r['variant']})" if r["variant"] else "")
        total = r["run_seconds_without_probes"] + r["probes"] * r["probe_seconds"]
        table.add_row(
            r["env"],
            label,
            f"{r['outer_iterations']:,}",
            f"{r['iteration_seconds']:.4f}",
            f"{r['probes']} x {r['probe_steps']:,}",
            f"{r['probe_seconds']:.1f}",
            f"{total / 60:.1f}",
            f"{100 * r['probe_share']:.0f}%",
        )
    Console(width=140).print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "machine": platform.processor() or platform.machine(),
                "load_average_start": load,
                "load_average_end": os.getloadavg(),
                "results": rows,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

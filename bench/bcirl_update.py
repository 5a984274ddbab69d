"""Benchmark: BC-IRL outer iterations/s, env steps/s and peak memory on pointmass and TriFinger.

Pointmass: 256 envs x 5 steps per iteration, for two inner loops: the paper's (4 epochs x 4
minibatches) and the authors' release's (2 x 4), without evaluations. TriFinger: its preset
(8 envs x 5 steps, 2 x 4), evaluations included at the preset's interval, so its rate is a whole
run's; the 500k-step budget's wall time is projected from it. Its phases (rollout, the
differentiable PPO update, the outer BC backward, the reward's Adam step, evaluation) are timed
separately after the run. Each setting runs in a fresh subprocess so that its peak resident
memory is its own. Prints a table and writes bench/results/bcirl_update.json.

    python bench/bcirl_update.py [--iterations 300] [--trifinger-iterations 2000] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

SETTINGS = {"paper (4 epochs x 4 minibatches)": 4, "release (2 epochs x 4 minibatches)": 2}
TRIFINGER = "trifinger preset (8 envs x 5 steps, 2 x 4)"
TRIFINGER_BUDGET = 500_000  # env steps of the preset's reward learning


def run_one(epochs: int, iterations: int, threads: int) -> dict:
    if epochs == 0:
        return run_trifinger(iterations, threads)
    import torch


    from bcirl_cli.presets import preset
    from bcirl_cli.envs import make_env
    from bcirl_cli.methods.base import Demos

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
    res, elapsed, peak_mb = _timed_bcirl(env, eval_env, demos, cfg, warmup_iterations=10)
    return {"epochs": epochs, "minibatches": cfg.ppo.minibatches, "iterations": iterations,
            "seconds": elapsed, "iterations_per_s": iterations / elapsed,
            "env_steps_per_s": res.env_steps / elapsed, "peak_rss_mb": peak_mb, "threads": threads}


def _timed_bcirl(env, eval_env, demos, cfg, *, warmup_iterations: int):
    """A warm-up run, then the timed ``learn_bcirl`` run: (result, seconds, peak RSS in MB)."""
    from bcirl_cli.methods.bcirl import learn_bcirl
    from bcirl_cli.rl.seeds import Seeds

    warm = cfg.model_copy(update={"total_steps": cfg.ppo.batch_size * warmup_iterations})
    learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=warm, seeds=Seeds(0))
    start = time.perf_counter()
    res = learn_bcirl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(0))
    elapsed = time.perf_counter() - start
    return res, elapsed, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run_trifinger(iterations: int, threads: int) -> dict:
    import torch

    from bcirl_cli.presets import preset
    from bcirl_cli.envs import make_env
    from bcirl_cli.envs.trifinger import S0_DEMO
    from bcirl_cli.methods.base import Demos

    torch.set_num_threads(threads)
    cfg = preset("trifinger", "bcirl")
    cfg = cfg.model_copy(update={"total_steps": cfg.ppo.batch_size * iterations})
    # synthetic demos of the shipped one's shape (5 transitions): the timing ignores their content
    gen = torch.Generator().manual_seed(0)
    obs = torch.tensor(S0_DEMO) + 0.1 * torch.randn(5, 9, generator=gen)
    demos = Demos(obs=obs, actions=torch.rand(5, 9, generator=gen) * 2 - 1, next_obs=obs + 0.05)
    env = make_env("trifinger", num_envs=cfg.ppo.num_envs, seed=0)
    eval_env = make_env("trifinger", num_envs=cfg.eval_episodes, seed=1)
    res, elapsed, peak_mb = _timed_bcirl(env, eval_env, demos, cfg, warmup_iterations=20)
    rate = res.env_steps / elapsed
    return {"epochs": cfg.ppo.epochs, "minibatches": cfg.ppo.minibatches, "iterations": iterations,
            "seconds": elapsed, "iterations_per_s": iterations / elapsed, "env_steps_per_s": rate,
            "peak_rss_mb": peak_mb, "threads": threads, "budget_minutes": TRIFINGER_BUDGET / rate / 60,
            "phases_ms": trifinger_phases(env, eval_env, demos, cfg, n=min(iterations, 500))}


def trifinger_phases(env, eval_env, demos, cfg, *, n: int) -> dict[str, float]:
    """Mean ms per outer iteration of each phase of ``learn_bcirl``'s loop (same calls, timed apart)."""
    import torch

    from bcirl_cli.methods.bcirl import bc_loss, differentiable_inner_update
    from bcirl_cli.rl.nets import RewardNet, RewardSpec
    from bcirl_cli.rl.ppo import Agent, evaluate, rollout

    agent = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=cfg.ppo, seed=0)
    reward = RewardNet(RewardSpec(obs_dim=env.obs_dim, hidden=cfg.reward_hidden))
    opt = torch.optim.Adam(reward.parameters(), lr=cfg.reward_lr)
    psi = list(reward.parameters())
    gen = torch.Generator().manual_seed(0)
    env.reset_torch(0)
    total = dict.fromkeys(("rollout", "inner PPO update (differentiable)", "outer BC loss + backward",
                           "reward Adam step + detach", "evaluation (amortised)"), 0.0)
    names = list(total)
    for it in range(n):
        t0 = time.perf_counter()
        ro = rollout(env, agent, generator=gen)
        t1 = time.perf_counter()
        differentiable_inner_update(agent, reward, ro, cfg.ppo, lr=cfg.ppo.lr, generator=gen)
        t2 = time.perf_counter()
        idx = torch.randperm(len(demos), generator=gen)[: cfg.reward_batch]
        loss = bc_loss(agent, agent.actor_params, demos.obs[idx], demos.actions[idx])
        for p, g in zip(psi, torch.autograd.grad(loss, psi)):
            p.grad = g
        t3 = time.perf_counter()
        opt.step()
        agent.detach_()
        t4 = time.perf_counter()
        if (it + 1) % cfg.eval_every == 0:
            evaluate(eval_env, agent, seed=10_000)
        t5 = time.perf_counter()
        for name, dt in zip(names, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
            total[name] += dt
    return {k: 1000 * v / n for k, v in total.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--iterations", type=int, default=300)
    ap.add_argument("--trifinger-iterations", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)  # child mode: epochs (0: trifinger)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bcirl_update.json")
    args = ap.parse_args()
    if args.one is not None:
        print(json.dumps(run_one(args.one, args.iterations, args.threads)))
        return

    rows = {}
    runs = [(name, epochs, args.iterations) for name, epochs in SETTINGS.items()]
    runs.append((TRIFINGER, 0, args.trifinger_iterations))
    for name, epochs, iterations in runs:
        cmd = [sys.executable, __file__, "--one", str(epochs), "--iterations", str(iterations),
               "--threads", str(args.threads)]
        rows[name] = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.splitlines()[-1])

    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"BC-IRL: pointmass 256 envs x 5 steps, {args.iterations} iterations; trifinger "
                        f"{args.trifinger_iterations} iterations; {args.threads} thread(s)")
    for col in ("setting", "iter/s", "env steps/s", "s/iter", "peak RSS (MB)", "500k steps (min)"):
        table.add_column(col, justify="right")
    for name, r in rows.items():
        budget = f"{r['budget_minutes']:.1f}" if "budget_minutes" in r else "-"
        table.add_row(name, f"{r['iterations_per_s']:.1f}", f"{r['env_steps_per_s']:,.0f}",
                      f"{1 / r['iterations_per_s']:.4f}", f"{r['peak_rss_mb']:.0f}", budget)
    console = Console()
    console.print(table)
    phases = Table(title="TriFinger: ms per outer iteration, by phase")
    phases.add_column("phase")
    phases.add_column("ms", justify="right")
    for name, ms in rows[TRIFINGER]["phases_ms"].items():
        phases.add_row(name, f"{ms:.2f}")
    console.print(phases)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"machine": platform.processor() or platform.machine(), "python": platform.python_version(),
               "load_average": os.getloadavg(), "results": rows}
    args.out.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

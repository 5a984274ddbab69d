"""Benchmark: env steps/s and peak memory of BC-IRL, AIRL and PPO, one seed and stacked seeds.

Rows, each in a fresh subprocess (so that its peak resident memory is its own), in one run:

* BC-IRL on point mass (256 envs x 5 steps an iteration, no evaluations) with the paper's inner
  loop (4 epochs x 4 minibatches) and the authors' release's (2 x 4); the release loop also with
  the critic's steps in line (``BCIRL_CRITIC_THREAD=off``) and always on the thread (``on``);
* the same with 3 seeds side by side in one process (``learn_bcirl_seeds``), whose rate is summed
  over the seeds: its ratio to the one-seed row is the stack's speed-up;
* BC-IRL on TriFinger's preset (8 envs x 5 steps, 2 x 4, evaluations at the preset's interval, so
  its rate is a whole run's), one seed and 3 stacked, with the one-seed run's phases timed apart;
* AIRL on point mass (its preset's PPO and discriminator steps), and PPO on point mass's own
  reward, one seed and 3 stacked (``train_ppo_seeds``);
* BC-IRL on every task (point mass, obstacle, Fetch, TriFinger, gym:Pendulum-v1) at its preset
  and as its population variant of 4 learners, the same outer iterations each: "time x" is the
  population's wall time over the one learner's (it does 4 times the work).

Prints a table and writes bench/results/bcirl_update.json.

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

STACK = 3  # seeds side by side in the stacked rows
TRIFINGER_BUDGET = 500_000  # env steps of the preset's reward learning
#: row -> (what runs, its parameters, BCIRL_CRITIC_THREAD)
ROWS: dict[str, tuple[str, dict, str]] = {
    "bcirl pointmass, paper (4 x 4)": ("bcirl", {"epochs": 4, "seeds": 1}, "auto"),
    "bcirl pointmass, paper (4 x 4), 3 seeds stacked": ("bcirl", {"epochs": 4, "seeds": STACK}, "auto"),
    "bcirl pointmass, release (2 x 4)": ("bcirl", {"epochs": 2, "seeds": 1}, "auto"),
    "bcirl pointmass, release (2 x 4), 3 seeds stacked": ("bcirl", {"epochs": 2, "seeds": STACK}, "auto"),
    "bcirl pointmass, release (2 x 4), critic in line": ("bcirl", {"epochs": 2, "seeds": 1}, "off"),
    "bcirl trifinger preset (8 x 5, 2 x 4)": ("trifinger", {"seeds": 1}, "auto"),
    "bcirl trifinger preset (8 x 5, 2 x 4), 3 seeds stacked": ("trifinger", {"seeds": STACK}, "auto"),
    "bcirl trifinger preset (8 x 5, 2 x 4), critic on a thread": ("trifinger", {"seeds": 1}, "on"),
    "airl pointmass preset": ("airl", {}, "auto"),
    "ppo pointmass (4 x 4)": ("ppo", {"seeds": 1}, "auto"),
    "ppo pointmass (4 x 4), 3 seeds stacked": ("ppo", {"seeds": STACK}, "auto"),
}
#: BC-IRL's preset and its population variant (runs/variants.py) on every task, at the same number of
#: outer iterations: the population's x is its wall time over the one learner's (K times the work)
POPULATION = 4
TASK_ITERATIONS = {"pointmass": 100, "pointmass-obstacle": 20, "fetch": 20, "trifinger": 500, "gym:Pendulum-v1": 4}
for _env, _its in TASK_ITERATIONS.items():
    ROWS[f"bcirl {_env}, one learner"] = ("task", {"env": _env, "population": 1, "iterations": _its}, "auto")
    ROWS[f"bcirl {_env}, population of {POPULATION}"] = (
        "task",
        {"env": _env, "population": POPULATION, "iterations": _its},
        "auto",
    )


def _pointmass_demos():
    """Synthetic demos of the shipped file's shape: the timing does not depend on their content."""
    import torch

    from bcirl_cli.methods.base import Demos

    gen = torch.Generator().manual_seed(0)
    obs = torch.rand(20, 2, generator=gen) * 2 - 1
    return Demos(obs=obs, actions=-obs.clamp(-1, 1), next_obs=obs * 0.75)


def _trifinger_demos():
    import torch

    from bcirl_cli.envs.trifinger import S0_DEMO
    from bcirl_cli.methods.base import Demos

    gen = torch.Generator().manual_seed(0)
    obs = torch.tensor(S0_DEMO) + 0.1 * torch.randn(5, 9, generator=gen)
    return Demos(obs=obs, actions=torch.rand(5, 9, generator=gen) * 2 - 1, next_obs=obs + 0.05)


def _envs(env_id: str, cfg, n: int):
    from bcirl_cli.envs import make_env

    episodes = getattr(cfg, "eval_episodes", 100)
    num_envs = cfg.ppo.num_envs if hasattr(cfg, "ppo") else cfg.num_envs
    return (
        [make_env(env_id, num_envs=num_envs, seed=s) for s in range(n)],
        [make_env(env_id, num_envs=episodes, seed=s + 1) for s in range(n)],
    )


def _timed(run, warm_up) -> tuple[object, float]:
    warm_up()
    start = time.perf_counter()
    out = run()
    return out, time.perf_counter() - start


def run_row(kind: str, params: dict, iterations: int) -> dict:
    """One row: runs ``iterations`` outer iterations after a short warm-up; env steps/s summed over seeds."""
    from bcirl_cli.methods.airl import learn_airl
    from bcirl_cli.methods.bcirl import learn_bcirl_seeds
    from bcirl_cli.presets import preset
    from bcirl_cli.rl.seeds import Seeds
    from bcirl_cli.rl.train import train_ppo_seeds

    n = params.get("seeds", 1)
    seeds = [Seeds(s) for s in range(n)]
    if kind == "task":
        return task_row(params)
    if kind in ("bcirl", "trifinger"):
        env_id = "pointmass" if kind == "bcirl" else "trifinger"
        cfg = preset(env_id, "bcirl")
        update = {"total_steps": cfg.ppo.batch_size * iterations}
        if kind == "bcirl":
            update.update(ppo=cfg.ppo.model_copy(update={"epochs": params["epochs"]}), eval_every=10**9)
        cfg = cfg.model_copy(update=update)
        demos = _pointmass_demos() if kind == "bcirl" else _trifinger_demos()
        envs, eval_envs = _envs(env_id, cfg, n)
        warm = cfg.model_copy(update={"total_steps": cfg.ppo.batch_size * 10})

        def learn(c):
            return learn_bcirl_seeds(envs=envs, eval_envs=eval_envs, demos=demos, cfg=c, seeds=seeds)

        results, elapsed = _timed(lambda: learn(cfg), lambda: learn(warm))
        steps = sum(r.env_steps for r in results)
    elif kind == "airl":
        cfg = preset("pointmass", "airl")
        cfg = cfg.model_copy(update={"total_steps": cfg.ppo.batch_size * iterations, "eval_every": 10**9})
        warm = cfg.model_copy(update={"total_steps": cfg.ppo.batch_size * 10})
        (env,), (eval_env,) = _envs("pointmass", cfg, 1)

        def learn(c):
            return learn_airl(env=env, eval_env=eval_env, demos=_pointmass_demos(), cfg=c, seeds=seeds[0])

        result, elapsed = _timed(lambda: learn(cfg), lambda: learn(warm))
        steps = result.env_steps
    else:
        cfg = preset("pointmass", "transfer").ppo
        envs, eval_envs = _envs("pointmass", cfg, n)

        def train(total):
            return train_ppo_seeds(
                envs=envs,
                eval_envs=eval_envs,
                reward_fns=[None] * n,
                cfg=cfg,
                total_steps=total,
                seeds=seeds,
                eval_every=10**9,
            )

        results, elapsed = _timed(lambda: train(cfg.batch_size * iterations), lambda: train(cfg.batch_size * 10))
        steps = sum(r.steps for r in results)
    row = {
        "kind": kind,
        **params,
        "iterations": iterations,
        "seconds": elapsed,
        "env_steps": steps,
        "env_steps_per_s": steps / elapsed,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "critic_thread": os.environ.get("BCIRL_CRITIC_THREAD", "auto"),
    }
    if kind == "trifinger":
        row["budget_minutes"] = TRIFINGER_BUDGET * n / row["env_steps_per_s"] / 60  # every seed's budget
        if n == 1:
            row["phases_ms"] = trifinger_phases(envs[0], eval_envs[0], demos, cfg, n=min(iterations, 500))
    return row


def task_row(params: dict) -> dict:
    """BC-IRL on ``params["env"]`` at its preset (population 1) or its population variant, for a
    fixed number of outer iterations after a warm-up of 2; no evaluations, no probe."""
    import torch

    from bcirl_cli.envs import make_env
    from bcirl_cli.methods.base import Demos
    from bcirl_cli.methods.bcirl import learn_bcirl
    from bcirl_cli.rl.seeds import Seeds
    from bcirl_cli.runs.learn import load_demos
    from bcirl_cli.runs.variants import variant_config

    env_id, its = params["env"], params["iterations"]
    cfg = variant_config(env_id, "bcirl", "population")
    if params["population"] == 1:
        cfg = cfg.model_copy(update={"population": 1, "population_lifetime": None})
    per_iteration = cfg.ppo.batch_size * cfg.inner_updates
    env = make_env(env_id, num_envs=cfg.ppo.num_envs, seed=0)
    if env_id.startswith("gym:"):  # synthetic demos of the env's shapes: the timing does not depend on them
        gen = torch.Generator().manual_seed(0)
        obs = torch.randn(400, env.obs_dim, generator=gen)
        demos = Demos(obs=obs, actions=torch.rand(400, env.act_dim, generator=gen) * 2 - 1, next_obs=obs)
    else:
        demos = load_demos(Path(__file__).resolve().parents[1] / "demos" / f"{env_id}.h5", env_id)[1]

    def learn(iterations: int):
        c = cfg.model_copy(update={"total_steps": per_iteration * iterations, "eval_every": 10**9, "probe_every": None})
        return learn_bcirl(env=env, eval_env=make_env(env_id, num_envs=1, seed=1), demos=demos, cfg=c, seeds=Seeds(0))

    result, elapsed = _timed(lambda: learn(its), lambda: learn(2))
    return {
        "kind": "task",
        **params,
        "seconds": elapsed,
        "env_steps": result.env_steps,
        "env_steps_per_s": result.env_steps / elapsed,
        "iterations_per_s": its / elapsed,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "critic_thread": os.environ.get("BCIRL_CRITIC_THREAD", "auto"),
    }


def trifinger_phases(env, eval_env, demos, cfg, *, n: int) -> dict[str, float]:
    """Mean ms per outer iteration of each phase of ``learn_bcirl``'s loop (same calls, timed apart)."""
    import torch

    from bcirl_cli.methods.bcirl import bc_loss, differentiable_inner_update
    from bcirl_cli.rl.agent import Agent
    from bcirl_cli.rl.evaluation import evaluate
    from bcirl_cli.rl.nets import RewardNet, RewardSpec
    from bcirl_cli.rl.ppo import rollout

    agent = Agent.create(obs_dim=env.obs_dim, act_dim=env.act_dim, cfg=cfg.ppo, seed=0)
    reward = RewardNet(RewardSpec(obs_dim=env.obs_dim, hidden=cfg.reward_hidden))
    opt = torch.optim.Adam(reward.parameters(), lr=cfg.reward_lr)
    psi = list(reward.parameters())
    gen = torch.Generator().manual_seed(0)
    env.reset_torch(0)
    total = dict.fromkeys(
        (
            "rollout",
            "inner PPO update (differentiable)",
            "outer BC loss + backward",
            "reward Adam step + detach",
            "evaluation (amortised)",
        ),
        0.0,
    )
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
    ap.add_argument("--rows", help="comma-separated substrings: only the rows whose name holds one")
    ap.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="run the rows this many times, interleaved, and keep each row's fastest (a shared machine's load varies)",
    )
    ap.add_argument(
        "--profile",
        metavar="ROW",
        help="run one row (its full name) under the torch profiler and print its ops by CPU time instead",
    )
    ap.add_argument("--one", help=argparse.SUPPRESS)  # child mode: a row's name
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bcirl_update.json")
    args = ap.parse_args()
    if args.one is not None:
        import torch

        from bcirl_cli.rl.ppo import set_critic_thread

        torch.set_num_threads(args.threads)
        set_critic_thread(os.environ.get("BCIRL_CRITIC_THREAD", "auto"))
        kind, params, _ = ROWS[args.one]
        iterations = args.trifinger_iterations if kind == "trifinger" else params.get("iterations", args.iterations)
        print(json.dumps(run_row(kind, params, iterations)))
        return

    if args.profile is not None:
        import torch
        from torch.profiler import ProfilerActivity, profile

        torch.set_num_threads(args.threads)
        kind, params, critic = ROWS[args.profile]
        from bcirl_cli.rl.ppo import set_critic_thread

        set_critic_thread(critic)
        os.environ["BCIRL_CRITIC_THREAD"] = critic
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            row = run_row(kind, params, args.trifinger_iterations if kind == "trifinger" else args.iterations)
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=25))
        print(f"{args.profile}: {row['env_steps_per_s']:,.0f} env steps/s under the profiler")
        return

    wanted = [w for w in (args.rows or "").split(",") if w]
    rows = {}
    load_before = os.getloadavg()
    for _repeat in range(args.repeats):
        for name, (_, _, critic) in ROWS.items():
            if wanted and not any(w in name for w in wanted):
                continue
            cmd = [
                sys.executable,
                __file__,
                "--one",
                name,
                "--iterations",
                str(args.iterations),
                "--trifinger-iterations",
                str(args.trifinger_iterations),
                "--threads",
                str(args.threads),
            ]
            env = {**os.environ, "BCIRL_CRITIC_THREAD": critic}
            out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env).stdout
            row = {**json.loads(out.splitlines()[-1]), "repeats": args.repeats}
            if name not in rows or row["env_steps_per_s"] > rows[name]["env_steps_per_s"]:
                rows[name] = row

    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"env steps/s summed over seeds; pointmass {args.iterations} iterations, trifinger "
        f"{args.trifinger_iterations}; {args.threads} torch thread(s); best of {args.repeats}; load "
        f"{load_before[0]:.1f} at the start"
    )
    for col in ("row", "env steps/s", "x one seed", "s", "peak RSS (MB)", "500k steps per seed (min)"):
        table.add_column(col, justify="right")
    for name, r in rows.items():
        single = rows.get(name.split(", 3 seeds")[0].split(", critic")[0])
        ratio = f"{r['env_steps_per_s'] / single['env_steps_per_s']:.2f}" if single and single is not r else "-"
        if r["kind"] == "task":  # the population's wall time over the one learner's, same iterations
            one = rows.get(name.split(", population")[0] + ", one learner")
            ratio = f"time x {r['seconds'] / one['seconds']:.2f}" if one and one is not r else "-"
        budget = f"{r['budget_minutes'] / r.get('seeds', 1):.1f}" if "budget_minutes" in r else "-"
        table.add_row(
            name, f"{r['env_steps_per_s']:,.0f}", ratio, f"{r['seconds']:.1f}", f"{r['peak_rss_mb']:.0f}", budget
        )
    console = Console(width=140)
    console.print(table)
    tri = next((r for r in rows.values() if "phases_ms" in r), None)
    if tri is not None:
        phases = Table(title="TriFinger, one seed: ms per outer iteration, by phase")
        phases.add_column("phase")
        phases.add_column("ms", justify="right")
        for name, ms in tri["phases_ms"].items():
            phases.add_row(name, f"{ms:.2f}")
        console.print(phases)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "load_average_start": load_before,
        "load_average_end": os.getloadavg(),
        "results": rows,
    }
    args.out.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

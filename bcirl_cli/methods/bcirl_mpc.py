"""BC-IRL with gradient-based MPC as the inner loop (paper appendix; after Das et al. 2020).

The inner "policy" is a planner: from a state it optimises an action sequence a = tanh(u) by
``plan_steps`` plain gradient-ascent steps on the predicted return sum_t r_psi(s_{t+1}) under the
env's own (known, differentiable) dynamics, starting from u = 0. Every step is taken with
``create_graph=True``, so the planned first action is a differentiable function of psi, and the
outer loop steps psi by the BC loss of planned first actions at demo states against the demo
actions. No env steps are taken: the dynamics are the model.

The planner steps are plain (unnormalised) gradient steps: they are the simplest to
differentiate twice, and the outer loop learns the reward's scale, hence the effective step size.
"""

from __future__ import annotations

import torch

from bcirl_cli.config import BCIRLMPCConfig
from bcirl_cli.envs.base import BatchedEnv
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import MPC_ENVS
from bcirl_cli.methods.base import Demos, MethodResult
from bcirl_cli.methods.bcirl import action_loss
from bcirl_cli.rl.evaluation import Evaluation, evaluate_controller
from bcirl_cli.rl.loop import Progress, run_loop
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.probe import Probe
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds

#: envs whose ``dynamics`` is torch, known to the learner and differentiable in the action.
#: (The obstacle's rejected steps have zero action gradient, which is why the method fails there.)
SUPPORTED = MPC_ENVS


def check_env(env: BatchedEnv) -> None:
    if env.env_id not in SUPPORTED:
        raise BcirlError(
            f"bcirl-mpc plans through the env's known differentiable dynamics, which env "
            f"{env.env_id!r} does not offer; it runs on {', '.join(SUPPORTED)}",
            field="method",
        )


def plan(
    reward: RewardNet,
    env: BatchedEnv,
    states: torch.Tensor,
    cfg: BCIRLMPCConfig,
    create_graph: bool = False,
    *,
    steps_left: torch.Tensor | None = None,
) -> torch.Tensor:
    """Planned actions (B, H, act_dim) from ``states`` (B, obs_dim), H = max(steps_left).

    ``steps_left`` (B,) is the episode's remaining horizon at each state (default: the whole
    horizon): rewards past it are masked out, so a state near the episode's end is planned for
    what the episode still scores, as the expert acted. tanh keeps every action inside the box
    without the env's clip (whose gradient is zero past the bound) and makes the planner smooth.
    ``create_graph`` keeps the graph of every planning step (for the reward gradient).
    """
    b = states.shape[0]
    if steps_left is None:
        steps_left = torch.full((b,), env.horizon, dtype=torch.long)
    h = int(steps_left.max())
    mask = (torch.arange(h)[None, :] < steps_left[:, None]).to(states.dtype)  # (B, H)
    u = states.new_zeros(b, h, env.act_dim).requires_grad_(True)
    with torch.enable_grad():
        for _ in range(cfg.plan_steps):
            a, s, visited = torch.tanh(u), states, []
            for t in range(h):
                s = env.dynamics(s, a[:, t])
                visited.append(s)
            # one reward call on all H states: a 5x smaller graph to differentiate twice
            ret = (mask * reward(torch.stack(visited, 1))).sum()
            # each sequence's return depends on its own u only, so one grad gives all B gradients
            (g,) = torch.autograd.grad(ret, u, create_graph=create_graph)
            u = u + cfg.plan_lr * g
            if not create_graph:
                u = u.detach().requires_grad_(True)
    a = torch.tanh(u)
    return a if create_graph else a.detach()


def demo_bc_loss(
    reward: RewardNet, env: BatchedEnv, demos: Demos, idx: torch.Tensor, cfg: BCIRLMPCConfig, create_graph: bool = True
) -> torch.Tensor:
    """BC loss of the planned first action at demo transitions ``idx``. Demos are whole episodes
    in order, so transition i is at step i % horizon and has horizon - that steps left."""
    steps_left = env.horizon - idx % env.horizon
    first = plan(reward, env, demos.obs[idx], cfg, create_graph, steps_left=steps_left)[:, 0]
    # clip-aware as in bcirl.bc_loss; with tanh actions that only bites in the limit |u| -> inf
    return action_loss(first, demos.actions[idx])


def evaluate_planner(reward: RewardNet, env: BatchedEnv, cfg: BCIRLMPCConfig, *, seed: int) -> Evaluation:
    """Receding-horizon MPC: re-plan from u = 0 at every step for the remaining horizon and execute
    the first action. That is exactly the situation the BC loss trains (a fresh plan from each demo
    state), and re-planning gives the finite-step planner plan_steps more steps per state."""

    def act(obs: torch.Tensor) -> torch.Tensor:
        left = torch.full((env.num_envs,), env.horizon - env.t, dtype=torch.long)
        return plan(reward, env, obs, cfg, steps_left=left)[:, 0]

    return evaluate_controller(env, act, seed=seed)


def learn_bcirl_mpc(
    *,
    env: BatchedEnv,
    eval_env: BatchedEnv,
    demos: Demos,
    cfg: BCIRLMPCConfig,
    seeds: Seeds,
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    probe: Probe | None = None,
) -> MethodResult:
    """``checkpoint`` snapshots the loop (see ``rl.resume``) and may hold one to continue from."""
    check_env(env)
    check_env(eval_env)
    demos.check_env(env)
    seeds.seed_reward_init()
    reward = RewardNet(RewardSpec(obs_dim=env.obs_dim, hidden=cfg.reward_hidden))
    psi = list(reward.parameters())
    opt = torch.optim.Adam(psi, lr=cfg.reward_lr)
    gen = seeds.generator()

    def iteration(it: int) -> dict[str, float]:
        idx = torch.randperm(len(demos), generator=gen)[: cfg.reward_batch]
        loss = demo_bc_loss(reward, env, demos, idx, cfg)
        # the output bias shifts r everywhere, so no plan (and no BC loss) depends on it
        grads = torch.autograd.grad(loss, psi, allow_unused=True, materialize_grads=True)
        for p, g in zip(psi, grads):
            p.grad = g
        opt.step()
        return {"bc_loss": float(loss.detach())}

    loop = run_loop(
        iterations=cfg.iterations,
        step=iteration,
        parts=dict(reward=reward, opt=opt, generator=gen, eval_env=eval_env),
        seeds=seeds,
        eval_every=cfg.eval_every,
        evaluate=lambda seed: evaluate_planner(reward, eval_env, cfg, seed=seed),
        curve_stats=("bc_loss",),
        progress=progress,
        checkpoint=checkpoint,
        probe=None if probe is None else probe.on(env, reward),
    )
    final = loop.final
    final_bc = float(demo_bc_loss(reward, env, demos, torch.arange(len(demos)), cfg, create_graph=False))
    metrics = {
        "train_distance": final.mean,
        "train_distance_se": final.stderr,
        "train_success": final.success_rate,
        "bc_loss": final_bc,
    }
    return MethodResult(reward=reward, agent=None, curve=loop.curve, metrics=metrics, env_steps=0)

"""Seeds side by side (rl/stack.py): every seed of a stack has the bytes of its own single run."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.methods.bcirl import learn_bcirl, learn_bcirl_seeds
from bcirl_cli.rl.nets import linear
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.rl.stack import EnvStack, GeneratorStack, take
from bcirl_cli.rl.train import train_ppo, train_ppo_seeds
from bcirl_cli.runs.learn import prepare_learn

SEEDS = (0, 1, 3)

#: (env, env steps, --set) small enough for the default run, long enough for several updates
TASKS = {
    "pointmass": (2400, ["ppo.num_envs=16", "eval_episodes=4", "eval_every=5"]),
    "pointmass-obstacle": (1000, ["ppo.num_envs=4", "eval_episodes=4", "reward_batch=8"]),
    "fetch": (320, ["ppo.num_envs=4", "eval_episodes=4"]),
    "trifinger": (400, ["eval_episodes=4"]),
}


def _cpu() -> str:
    """The CPU's vendor and the kernels torch dispatches to, e.g. ``AuthenticAMD/AVX512``."""
    with open("/proc/cpuinfo") as f:
        vendor = next((line.split(":", 1)[1].strip() for line in f if line.startswith("vendor_id")), "?")
    return f"{vendor}/{torch.backends.cpu.get_cpu_capability()}"


#: CPUs on which a stack is known not to keep a task's single-run bytes at these test sizes (the
#: earlier CI machines kept all four). On AMD EPYC (AVX-512, and AVX2-only ones alike) MKL's
#: results depend on where each seed's slice starts in memory: MKL_CBWR=AUTO,STRICT brings the
#: obstacle back, not Fetch and TriFinger (docs/benchmarks.md). Strict: a fix shows as an
#: unexpected pass.
_AMD_DIFFERS = {"pointmass-obstacle", "fetch", "trifinger"}
STACK_DIFFERS = {"AuthenticAMD/AVX512": _AMD_DIFFERS, "AuthenticAMD/AVX2": _AMD_DIFFERS}


def _task(env_id: str):
    differs = env_id in STACK_DIFFERS.get(_cpu(), set())
    return pytest.param(env_id, marks=pytest.mark.xfail(differs, strict=True, reason=f"known to differ on {_cpu()}"))


def _envs(env_id: str, cfg, seed: int):
    s = Seeds(seed)
    return (
        make_env(env_id, num_envs=cfg.ppo.num_envs, dist="train", seed=s.train_env),
        make_env(env_id, num_envs=cfg.eval_episodes, dist="train", seed=s.curve_env),
    )


def _same_agent(a, b) -> bool:
    return (
        torch.equal(a.actor_params, b.actor_params)
        and torch.equal(a.critic_params, b.critic_params)
        and torch.equal(a.actor_opt.m, b.actor_opt.m)
        and torch.equal(a.critic_opt.v, b.critic_opt.v)
    )


@pytest.mark.parametrize("env_id", [_task(e) for e in TASKS])
def test_bcirl_stack_has_each_seeds_single_run_bytes(env_id: str) -> None:
    steps, sets = TASKS[env_id]
    plan = prepare_learn(env_id=env_id, method="bcirl", steps=steps, overrides=sets)
    singles = [
        learn_bcirl(
            **dict(zip(("env", "eval_env"), _envs(env_id, plan.cfg, s))), demos=plan.demos, cfg=plan.cfg, seeds=Seeds(s)
        )
        for s in SEEDS
    ]
    pairs = [_envs(env_id, plan.cfg, s) for s in SEEDS]
    stacked = learn_bcirl_seeds(
        envs=[e for e, _ in pairs],
        eval_envs=[v for _, v in pairs],
        demos=plan.demos,
        cfg=plan.cfg,
        seeds=[Seeds(s) for s in SEEDS],
    )
    assert len(stacked) == len(SEEDS)
    for one, many in zip(singles, stacked):
        r1, r2 = one.reward.state_dict(), many.reward.state_dict()
        assert r1.keys() == r2.keys() and all(torch.equal(r1[k], r2[k]) for k in r1)
        assert _same_agent(one.agent, many.agent)
        assert one.curve == many.curve and one.metrics == many.metrics and one.env_steps == many.env_steps
    # the seeds did differ: a stack that trained one seed three times would pass the above too
    assert not torch.equal(stacked[0].agent.actor_params, stacked[1].agent.actor_params)


def test_ppo_stack_with_one_reward_per_seed_has_single_run_bytes() -> None:
    from bcirl_cli.presets import preset

    cfg = preset("pointmass", "transfer").ppo.model_copy(update={"num_envs": 16})
    goals = [torch.tensor([0.3, 0.0]), torch.tensor([0.0, -0.4]), torch.tensor([-0.2, 0.2])]
    rewards = [lambda o, g=g: -(o - g).norm(dim=-1) for g in goals]

    def envs(seed: int):
        s = Seeds(seed)
        return (
            make_env("pointmass", num_envs=16, dist="test", seed=s.train_env),
            make_env("pointmass", num_envs=4, dist="test", seed=s.curve_env),
        )

    singles = [
        train_ppo(
            env=envs(s)[0], eval_env=envs(s)[1], reward_fn=r, cfg=cfg, total_steps=800, seeds=Seeds(s), eval_every=3
        )
        for s, r in zip(SEEDS, rewards)
    ]
    pairs = [envs(s) for s in SEEDS]
    stacked = train_ppo_seeds(
        envs=[e for e, _ in pairs],
        eval_envs=[v for _, v in pairs],
        reward_fns=rewards,
        cfg=cfg,
        total_steps=800,
        seeds=[Seeds(s) for s in SEEDS],
        eval_every=3,
    )
    for one, many in zip(singles, stacked):
        assert _same_agent(one.agent, many.agent)
        assert one.curve == many.curve and one.final.mean == many.final.mean


def test_env_stack_steps_each_env_as_its_own() -> None:
    actions = torch.linspace(-1.5, 1.5, 3 * 8 * 2).reshape(3, 8, 2)
    alone = [make_env("pointmass-obstacle", num_envs=8, seed=s) for s in SEEDS]
    starts = [e.reset_torch(s + 5) for e, s in zip(alone, SEEDS)]
    steps = [e.step_torch(a) for e, a in zip(alone, actions)]
    stack = EnvStack([make_env("pointmass-obstacle", num_envs=8, seed=s) for s in SEEDS])
    assert stack.rowwise
    assert torch.equal(stack.reset_torch([s + 5 for s in SEEDS]), torch.stack(starts))
    step = stack.step_torch(actions)
    assert torch.equal(step.obs, torch.stack([s.obs for s in steps]))
    assert torch.equal(step.info["distance"], torch.stack([s.info["distance"] for s in steps]))
    assert stack.t == 1 and step.done is False


@pytest.mark.parametrize(
    "rows,ins,outs",
    [
        (10, 4, 5),
        (320, 2, 128),
        (320, 128, 128),
        (40, 9, 128),
        (64, 1, 128),
        (320, 128, 1),
        (1, 13, 256),
        (1280, 16, 2),
    ],
)
def test_a_stacked_layer_and_its_gradients_are_each_seeds(rows: int, ins: int, outs: int) -> None:
    torch.manual_seed(rows + ins + outs)
    x, w, b = (torch.randn(*shape, requires_grad=True) for shape in ((3, rows, ins), (3, outs, ins), (3, outs)))
    g = torch.randn(3, rows, outs)
    stacked = linear(x, w, b)
    alone = torch.stack([torch.nn.functional.linear(x[i], w[i], b[i]) for i in range(3)])
    assert torch.equal(stacked, alone)
    for a, c in zip(
        torch.autograd.grad((stacked * g).sum(), (x, w, b)), torch.autograd.grad((alone * g).sum(), (x, w, b))
    ):
        assert torch.equal(a, c)


def test_stacked_draws_are_each_seeds() -> None:
    gens = GeneratorStack([torch.Generator().manual_seed(s) for s in SEEDS])
    perms = gens.randperm(6)
    assert all(
        torch.equal(perms[i], torch.randperm(6, generator=torch.Generator().manual_seed(s)))
        for i, s in enumerate(SEEDS)
    )
    data = torch.arange(3 * 6).reshape(3, 6)
    assert torch.equal(take(data, perms), torch.stack([data[i][perms[i]] for i in range(3)]))

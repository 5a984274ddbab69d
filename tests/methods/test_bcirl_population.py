"""BC-IRL through a population of inner learners (``rl/population.py``, ``methods/bcirl.py``)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
import torch
from run_helpers import run_learn
from typer.testing import CliRunner

from bcirl_cli.cli import app
from bcirl_cli.config import PPOConfig
from bcirl_cli.registry.checkpoints import RunCheckpoints
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.population import Restarts, counted_per_member, fresh_agent, restart
from bcirl_cli.rl.seeds import Seeds

ROOT = Path(__file__).resolve().parents[2]


def test_restarts_are_staggered_over_a_lifetime_and_member_0_never_restarts() -> None:
    r = Restarts(size=4, lifetime=6)
    assert [r.offset(k) for k in (1, 2, 3)] == [0, 2, 4]
    due = {it: r.due(it) for it in range(20)}
    assert due[0] == [] and due[2] == [(2, 1)] and due[4] == [(3, 1)] and due[6] == [(1, 1)]
    assert due[8] == [(2, 2)] and due[12] == [(1, 2)]
    assert all(k != 0 for d in due.values() for k, _ in d)
    # from the first lifetime on, the members' ages (iterations since their last start) differ
    age = {1: 0, 2: 0, 3: 0}
    for it in range(1, 20):
        for k in age:
            age[k] += 1
        for k, _ in due[it]:
            age[k] = 0
        if it >= 6:
            assert sorted(age.values()) == sorted({age[1], age[2], age[3]}) and max(age.values()) < 6
    assert Restarts(size=3, lifetime=None).due(5) == [] and Restarts(size=1, lifetime=4).due(4) == []


def test_a_decaying_policy_lr_decays_over_each_members_own_life() -> None:
    """Member 0 follows the run's schedule; a member restarted late still starts at the full rate."""
    r = Restarts(size=3, lifetime=4)  # offsets 0, 2: member 2's first life is 2 iterations long
    rates = lambda it: r.learning_rates(
        1.0,
        decay=True,
        it=it,
        update=0,
        updates_per_iteration=1,  # noqa: E731
        total_updates=10,
    ).tolist()
    assert rates(0) == [1.0, 1.0, 1.0]
    assert rates(1) == [0.9, 0.75, 0.5]
    assert rates(2) == [0.8, 0.5, 1.0]  # member 2 restarted
    assert rates(4) == [0.6, 1.0, 0.5]  # member 1 restarted
    assert r.learning_rates(1.0, decay=False, it=3, update=0, updates_per_iteration=1, total_updates=10) == 1.0
    assert (
        Restarts(size=3, lifetime=None).learning_rates(
            1.0, decay=True, it=5, update=0, updates_per_iteration=1, total_updates=10
        )
        == 0.5
    )


def test_a_restarted_member_is_its_fresh_init_with_zero_moments_and_the_others_are_untouched() -> None:
    cfg = PPOConfig(num_envs=8, num_steps=5)
    seeds = [Seeds(5).member(k) for k in range(3)]
    agent = Agent.stack([Agent.create(obs_dim=9, act_dim=9, cfg=cfg, seed=s.policy_init) for s in seeds])
    counted_per_member(agent)
    agent.actor_opt = type(agent.actor_opt)(agent.actor_opt.step + 7, agent.actor_opt.m + 1, agent.actor_opt.v + 1)
    before = agent.actor_params.detach().clone()
    fresh = fresh_agent(obs_dim=9, act_dim=9, cfg=cfg, seeds=seeds[2], generation=3)
    rng = torch.get_rng_state()
    restart(agent, 2, fresh)
    assert torch.equal(torch.get_rng_state(), rng)
    assert torch.equal(agent.actor_params[2], fresh.actor_params) and torch.equal(agent.actor_params[:2], before[:2])
    assert agent.actor_opt.step.tolist() == [7.0, 7.0, 0.0]
    assert agent.actor_opt.m[2].abs().sum() == 0 and agent.actor_opt.m[:2].eq(1).all()
    assert not torch.equal(
        fresh.actor_params, Agent.create(obs_dim=9, act_dim=9, cfg=cfg, seed=seeds[2].policy_init).actor_params
    )


def _cli(registry: Path, *args: str) -> dict:
    res = CliRunner().invoke(app, ["--registry", str(registry), *args, "--json"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_a_population_of_one_without_restarts_is_todays_bcirl_to_the_byte(tmp_path: Path) -> None:
    from test_golden import RUNS, _check

    env, method, steps, sets = RUNS["bcirl"]
    args = [
        "learn-reward",
        "--env",
        env,
        "--method",
        method,
        "--seed",
        "3",
        "--steps",
        str(steps),
        "--demos",
        str(ROOT / "demos" / f"{env}.h5"),
        *[x for s in sets for x in ("--set", s)],
    ]
    out = _cli(tmp_path, *args, "--set", "population=1")
    folder = tmp_path / out["id"]
    _check(
        "bcirl",
        {
            p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir())
            if p.name in ("reward.safetensors", "policy.pt")
        },
    )
    plain = _cli(tmp_path, *args)
    with Registry(tmp_path) as reg:  # the same config, dumped the same: found and reused as today's runs are
        assert reg.get(plain["id"]).config == reg.get(out["id"]).config


POP = ["eval_episodes=4", "population=3", "population_lifetime=2", "checkpoint_every=2"]


def _population(reg: Registry, **kw):
    return run_learn(
        reg,
        env_id="trifinger",
        method="bcirl",
        steps=200,
        overrides=POP,
        seed=2,
        demos_path=ROOT / "demos" / "trifinger.h5",
        checkpoint_every=2,
        **kw,
    )


def test_a_population_takes_every_members_env_steps_and_registers_member_0(tmp_path: Path) -> None:
    with Registry(tmp_path) as reg:
        out = _population(reg)
        assert out.meta.info["env_steps"] == 3 * 200  # 5 outer iterations of 40 env steps, 3 learners
        assert "population_bc_loss" in out.meta.curve[-1]
        one = run_learn(
            reg,
            env_id="trifinger",
            method="bcirl",
            steps=200,
            overrides=POP[:1],
            seed=2,
            demos_path=ROOT / "demos" / "trifinger.h5",
        )
        assert one.meta.info["env_steps"] == 200
        # a different computation: the shared reward also learnt from members 1 and 2
        assert (
            reg.path(out.meta.id, "reward.safetensors").read_bytes()
            != reg.path(one.meta.id, "reward.safetensors").read_bytes()
        )


class Killed(BaseException):
    pass


def test_a_killed_population_run_resumes_to_the_same_bytes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with Registry(tmp_path / "a") as reg:
        straight = _population(reg).meta
        want = {f: reg.path(straight.id, f).read_bytes() for f in ("reward.safetensors", "policy.pt")}
    original = RunCheckpoints.write

    def write_then_die(self, snap):
        original(self, snap)
        if snap["iteration"] == 4:  # after two restarts of member 1 and one of member 2
            raise Killed

    with Registry(tmp_path / "b") as reg:
        monkeypatch.setattr(RunCheckpoints, "write", write_then_die)
        with pytest.raises(Killed):
            _population(reg)
        monkeypatch.undo()
        out = _population(reg, resume=True)
        assert out.resumed_from == 4
        assert {f: reg.path(out.meta.id, f).read_bytes() for f in want} == want
        assert out.meta.curve == straight.curve

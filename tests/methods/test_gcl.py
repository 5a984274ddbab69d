"""GCL: the importance-sampled MaxEnt loss learns to rank demo states above the policy's."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from bcirl_cli.config import GCLConfig
from bcirl_cli.envs import make_env
from bcirl_cli.methods.base import Demos
from bcirl_cli.methods.gcl import DemoDensity, GCLObjective, demo_trajectories, learn_gcl, trajectory_logq
from bcirl_cli.presets import preset
from bcirl_cli.rl.agent import Agent, executed_logprob
from bcirl_cli.rl.ppo import Rollout
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.learn import load_demos

DEMOS = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"


def _cfg(**update: object) -> GCLConfig:
    cfg = preset("pointmass", "gcl")
    assert isinstance(cfg, GCLConfig)
    return cfg.model_copy(update=update)


def _fixed_loss(obj: GCLObjective, ro: Rollout, agent: Agent, demos: Demos) -> float:
    """The loss on the same demo batch every time (same generator seed)."""
    with torch.no_grad():
        return float(obj.loss(ro, agent, demos, generator=torch.Generator().manual_seed(0))[0])


def test_demos_must_be_whole_episodes(demos):
    with pytest.raises(ValueError, match="whole episodes"):
        demo_trajectories(Demos(demos.obs[:7], demos.actions[:7], demos.next_obs[:7]), 5)


@pytest.mark.parametrize("mean,std", [(0.0, 1.0), (-3.0, 0.5), (0.7, 0.2)])
def test_executed_action_likelihood_is_normalised(mean, std):
    """Density inside (-1, 1) plus the two atoms at the bounds integrate to 1, and an
    overshooting mean makes the bound it overshoots (near) certain."""
    m, ls = torch.tensor([[mean]], dtype=torch.float64), torch.tensor([[math.log(std)]], dtype=torch.float64)
    a = torch.linspace(-1, 1, 20_001, dtype=torch.float64)[1:-1, None]
    inside = torch.trapezoid(executed_logprob(m, ls, a).exp(), a[:, 0])
    atoms = sum(float(executed_logprob(m, ls, torch.tensor([[b]], dtype=torch.float64)).exp()) for b in (-1.0, 1.0))
    assert float(inside) + atoms == pytest.approx(1.0, abs=1e-4)
    if mean < -1:
        assert float(executed_logprob(m, ls, torch.tensor([[-1.0]], dtype=torch.float64))) > -0.01


def test_updates_close_the_gap_to_the_loss_floor_and_rank_demo_states_first(demos, samples):
    """With the demos among the importance samples, log Z_hat >= log(M/n) + mean_demo(R - log q)
    (Jensen), so the loss is bounded below by -mean_demo log q + log(M/n), a floor independent
    of the reward (with policy samples alone it would fall without bound). Reward steps on fixed
    samples approach that floor by pushing the policy's trajectories down relative to the demos'."""
    agent, ro = samples
    torch.manual_seed(1)
    obj = GCLObjective(obs_dim=2, horizon=5, cfg=_cfg(reward_lr=1e-2, reward_batch=20))
    obs, actions, _ = demo_trajectories(demos, 5)
    M, n = 4, 4 + ro.obs.shape[1]
    floor = float(-trajectory_logq(agent, obs, actions).max()) + math.log(M / n)  # for any demo batch
    before = _fixed_loss(obj, ro, agent, demos)
    gen = torch.Generator().manual_seed(0)
    for _ in range(150):
        stats = obj.update(ro, agent, demos, generator=gen)
    after = _fixed_loss(obj, ro, agent, demos)
    assert floor - 1e-3 <= after < before
    assert before - after > 0.8 * (before - floor), (before, after, floor)  # ~14.2 -> ~11.2, floor ~11.0
    assert stats["demo_return"] > stats["sample_return"] + 5.0, stats
    with torch.no_grad():
        demo_r, policy_r = obj.reward(demos.next_obs), obj.reward(ro.next_obs.reshape(-1, 2))
        goal_r = obj.reward(torch.zeros(1, 2))
    assert demo_r.mean() > policy_r.mean() + 1.0
    # the goal, where every demo ends, outranks 95% of the states the random policy visited
    assert (policy_r < goal_r).float().mean() > 0.95


@pytest.mark.slow
def test_learn_gcl_brings_the_policy_near_the_goal_and_keeps_it_there():
    """~2 min: at 2M steps (of the paper's 5M) the policy trained alongside the reward ends near
    the goal from every train start (it starts at distance 1). With pi alone as the proposal it
    had got there by 0.8-1.2M steps and drifted back out to 0.71-0.79 by 2M (methods/gcl.py)."""
    _, demos = load_demos(DEMOS, "pointmass")
    cfg = _cfg(total_steps=2_000_000, eval_episodes=100, eval_every=100, proposal="mixture")  # the variant
    env = make_env("pointmass", num_envs=cfg.ppo.num_envs, dist="train", seed=0)
    eval_env = make_env("pointmass", num_envs=cfg.eval_episodes, dist="train", seed=1)
    res = learn_gcl(env=env, eval_env=eval_env, demos=demos, cfg=cfg, seeds=Seeds(0))
    assert res.metrics["train_distance"] < 0.25, res.curve
    assert max(c["distance"] for c in res.curve[-4:]) < 0.25, res.curve  # settled, not passing through
    assert max(c["loss"] for c in res.curve) < 20  # the partition estimate never degenerates


def test_demo_density_fits_the_demo_actions(demos):
    """q_demo's mean reproduces the executed demo actions and its std shrinks to the floor."""
    torch.manual_seed(1)
    cfg = _cfg()
    q = DemoDensity(obs_dim=2, act_dim=2, min_std=cfg.demo_density_min_std)
    with torch.no_grad():
        before = float(-q.logprob(demos.obs, demos.actions).mean())
    after = q.fit(demos, steps=cfg.demo_density_steps)
    assert after < before - 2.0, (before, after)
    with torch.no_grad():
        executed = q.mean(demos.obs).clamp(-1, 1)
    assert (executed - demos.actions).abs().mean() < 0.1
    assert float(q.log_std.clamp(min=q.min_log_std).exp().max()) < 0.2


def test_mixture_keeps_the_demos_from_taking_over_z_hat(demos):
    """The failure the mixture fixes: as the policy narrows, its likelihood of the demos falls
    without bound, so with pi alone as the proposal their weights exp(R - log pi) outgrow every
    policy sample's. With 1/2 pi + 1/2 q_demo, log mu of a demo cannot fall below
    log q_demo - log 2, however narrow the policy."""
    torch.manual_seed(1)
    q = DemoDensity(obs_dim=2, act_dim=2, min_std=0.1)
    q.fit(demos, steps=_cfg().demo_density_steps)
    obs, actions, _ = demo_trajectories(demos, 5)
    floor = q.trajectory_logq(obs, actions) - math.log(2.0)
    demo_logq: dict[str, list[float]] = {"policy": [], "mixture": []}
    for log_std in (0.0, -2.0, -4.0):
        narrow = Agent.create(obs_dim=2, act_dim=2, cfg=_cfg().ppo, seed=0)
        with torch.no_grad():
            narrow.actor.layout.unflatten(narrow.actor_params)["log_std"].fill_(log_std)
        for name, density in (("policy", None), ("mixture", q)):
            obj = GCLObjective(obs_dim=2, horizon=5, cfg=_cfg(), demo_density=density)
            logq = obj.log_proposal(narrow, obs, actions)
            demo_logq[name].append(float(logq.mean()))
            if density is not None:
                assert (logq >= floor - 1e-5).all()
    policy, mixture = demo_logq["policy"], demo_logq["mixture"]
    assert policy[0] > policy[1] > policy[2] and policy[0] - policy[2] > 100, policy
    assert min(mixture) > float(floor.mean()) - 1e-5 and max(mixture) - min(mixture) < 1.0, mixture

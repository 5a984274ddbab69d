"""Exact MaxEnt IRL: the learned state density peaks where the expert goes, on an exact grid Z."""

from __future__ import annotations

import copy
import functools
import math
from pathlib import Path

import pytest
import torch

from bcirl_cli.envs import make_env
from bcirl_cli.envs.pointmass import ARENA, inside_obstacle
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods.maxent import grid_states, learn_maxent, log_partition
from bcirl_cli.presets import preset
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.learn import load_demos

DEMO_DIR = Path(__file__).resolve().parents[2] / "demos"
CORNERS = torch.tensor([[ARENA, ARENA], [-ARENA, ARENA], [ARENA, -ARENA], [-ARENA, -ARENA]])


def _small_cfg(**kw):
    # grid 40: the midpoint rule's log Z is already close to a fine grid's on these smooth rewards
    base = dict(grid=40, iterations=500, reward_lr=1e-2, eval_every=100)
    return preset("pointmass", "maxent").model_copy(update={**base, **kw})


# cached, not module-scoped: a module fixture would run before conftest's one-thread fixture
@pytest.fixture
def pointmass_run():
    return _pointmass_run()


@functools.cache
def _pointmass_run():
    _, demos = load_demos(DEMO_DIR / "pointmass.h5", "pointmass")
    env = make_env("pointmass", num_envs=4, seed=0)
    calls: list[tuple] = []
    res = learn_maxent(
        env=env, eval_env=env, demos=demos, cfg=_small_cfg(), seeds=Seeds(0), progress=lambda *a: calls.append(a)
    )
    return demos, res, calls


def test_loss_decreases_and_result_shape(pointmass_run):
    _, res, calls = pointmass_run
    losses = [c["loss"] for c in res.curve]
    assert [c["step"] for c in res.curve] == [100, 200, 300, 400, 500]
    assert losses[-1] < losses[0] - 1.5, losses  # measured: -0.36 -> -2.69
    assert res.agent is None and res.env_steps == 0 and res.metrics["train_distance"] is None
    assert res.metrics["loss"] < losses[0]
    assert len(calls) == 500 and all(c[2] == 0 and c[1] == 500 for c in calls)


def test_reward_peaks_at_demo_states(pointmass_run):
    demos, res, _ = pointmass_run
    grid, _ = grid_states("pointmass", 100)
    with torch.no_grad():
        values = res.reward(grid)
        peak = grid[values.argmax()]
        assert (demos.next_obs - peak).norm(dim=1).min() < 0.2
        # every demo state is rated above every arena corner, which no demo comes near
        assert res.reward(demos.next_obs).min() > res.reward(CORNERS).max() + 1.0


def test_returned_reward_is_the_normalised_log_density(pointmass_run):
    """The offset is pinned so that exp(r) integrates to 1 over the arena (log Z = 0)."""
    _, res, _ = pointmass_run
    grid, area = grid_states("pointmass", 40)
    with torch.no_grad():
        total = res.reward(grid).exp().sum() * area
    assert total.item() == pytest.approx(1.0, rel=1e-4)
    # the metric is the offset removed: the log Z of the reward as learnt, before the pin
    learnt = copy.deepcopy(res.reward)
    with torch.no_grad():
        learnt.net[-1].bias += res.metrics["log_partition"]
        log_z, _ = log_partition(learnt, grid, math.log(area))
    assert log_z.item() == pytest.approx(res.metrics["log_partition"], abs=1e-4)


def test_chunked_log_partition_and_gradient_match_one_batched_pass():
    grid, area = grid_states("pointmass", 100)  # 10,000 points: several chunks
    torch.manual_seed(0)
    net = RewardNet(RewardSpec(obs_dim=2, hidden=(16, 16)))
    with torch.no_grad():
        net.net[-1].weight.mul_(5.0)  # a peaked density, so the chunks' weights differ a lot
    direct = torch.logsumexp(net(grid), 0) + math.log(area)
    expected = torch.autograd.grad(direct, list(net.parameters()))
    log_z, grads = log_partition(net, grid, math.log(area), grad=True)
    assert log_z.item() == pytest.approx(direct.item(), abs=1e-5)
    for g, e in zip(grads, expected):
        torch.testing.assert_close(g, e, rtol=1e-4, atol=1e-5)


def test_same_seed_same_reward():
    _, demos = load_demos(DEMO_DIR / "pointmass.h5", "pointmass")
    env = make_env("pointmass", num_envs=4, seed=0)
    cfg = _small_cfg(grid=20, iterations=30)
    a, b = (learn_maxent(env=env, eval_env=env, demos=demos, cfg=cfg, seeds=Seeds(3)) for _ in range(2))
    for pa, pb in zip(a.reward.parameters(), b.reward.parameters()):
        assert torch.equal(pa, pb)


def test_grid_covers_the_arena():
    pts, area = grid_states("pointmass", 10)
    assert pts.shape == (100, 2) and area == pytest.approx((2 * ARENA / 10) ** 2)
    assert pts.min().item() == pytest.approx(-ARENA + 0.15) and pts.max().item() == pytest.approx(ARENA - 0.15)


def test_obstacle_cells_are_excluded_from_the_partition_function():
    full, area_full = grid_states("pointmass", 200)
    pts, area = grid_states("pointmass-obstacle", 200)
    assert area == area_full
    dropped = inside_obstacle(full).sum().item()
    assert dropped > 0 and pts.shape[0] == full.shape[0] - dropped
    assert not inside_obstacle(pts).any()


def test_learns_on_the_obstacle_env():
    _, demos = load_demos(DEMO_DIR / "pointmass-obstacle.h5", "pointmass-obstacle")
    env = make_env("pointmass-obstacle", num_envs=1, seed=0)
    cfg = preset("pointmass-obstacle", "maxent").model_copy(update=dict(grid=40, iterations=100, reward_lr=1e-2))
    res = learn_maxent(env=env, eval_env=env, demos=demos, cfg=cfg, seeds=Seeds(0))
    with torch.no_grad():
        assert res.reward(demos.next_obs).mean() > res.reward(CORNERS).max()


def test_envs_without_a_grid_get_a_clear_error():
    _, demos = load_demos(DEMO_DIR / "pointmass.h5", "pointmass")
    env = make_env("fetch", num_envs=1, seed=0)
    with pytest.raises(BcirlError, match=r"maxent needs a state space it can grid: env 'fetch' has 16-D") as e:
        learn_maxent(env=env, eval_env=env, demos=demos, cfg=_small_cfg(), seeds=Seeds(0))
    assert "pointmass" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(BcirlError, match="trifinger"):
        grid_states("trifinger", 10)

"""Figures: written as PNG and PDF, non-empty and not blank; the heatmap and obstacle are right."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from demo_helpers import write_proportional_demos
from matplotlib.image import imread
from run_helpers import run_transfer
from typer.testing import CliRunner

from bcirl_cli.envs.pointmass import OBSTACLE_CENTRE, OBSTACLE_SIZE, inside_obstacle
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.arena import obstacle_corners, reward_grid
from bcirl_cli.report.figures import make_figure
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.transfer_plan import transfer_config


def bump_reward() -> RewardNet:
    """Peaked at the goal: tanh(2(x+.5)) - tanh(2(x-.5)) + the same in y."""
    net = RewardNet(RewardSpec(obs_dim=2, hidden=(4,)))
    with torch.no_grad():
        net.net[0].weight.copy_(torch.tensor([[2.0, 0], [2.0, 0], [0, 2.0], [0, 2.0]]))
        net.net[0].bias.copy_(torch.tensor([1.0, -1.0, 1.0, -1.0]))
        net.net[2].weight.copy_(torch.tensor([[1.0, -1.0, 1.0, -1.0]]))
        net.net[2].bias.zero_()
    return net


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    """r1: pointmass bump reward with demos and a policy; r2, r3: more seeds of it (curves);
    r4: obstacle reward whose demos file is gone; t1: a real transfer of r1; t2..t4: synthetic curves."""
    torch.set_num_threads(1)
    base = tmp_path_factory.mktemp("figures")
    demos = write_proportional_demos(base / "pm.h5")
    cfg = preset("pointmass", "bcirl")
    buf = io.BytesIO()
    torch.save(Agent.create(obs_dim=2, act_dim=2, cfg=cfg.ppo, seed=0).state_dict(), buf)
    root = base / "reg"
    with Registry(root) as reg:
        for seed in range(3):
            reg.register(
                "reward",
                env="pointmass",
                method="bcirl",
                config=cfg,
                seed=seed,
                reward=bump_reward(),
                demos=demos,
                files={"policy.pt": buf.getvalue()},
                metrics={"train_distance": 0.5},
                curve=[{"step": 1280 * k, "distance": 1.0 - 0.1 * k - 0.05 * seed} for k in range(1, 6)],
            )
        reg.register(
            "reward",
            env="pointmass-obstacle",
            method="bcirl",
            config=preset("pointmass-obstacle", "bcirl"),
            seed=0,
            reward=bump_reward(),
            demos=str(base / "gone.h5"),
            demos_sha256="0" * 64,
        )
        run_transfer(reg, reward_id="r1", dist="test", steps=1280, episodes=10)
        for seed, parent in enumerate(["r1", "r2", "r3"]):
            reg.register(
                "transfer",
                env="pointmass",
                method="bcirl",
                parent=parent,
                seed=seed,
                config=transfer_config("pointmass", mode="reward", dist="train", steps=6400),
                info={"mode": "reward", "dist": "train"},
                metrics={"distance": 0.3},
                curve=[{"step": 1280 * k, "distance": 1.0 / k + 0.02 * seed} for k in range(1, 6)],
            )
    return root


def check_image(paths: list[Path]) -> np.ndarray:
    assert sorted(p.suffix for p in paths) == [".pdf", ".png"]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 2000, p
    pdf = next(p for p in paths if p.suffix == ".pdf")
    assert pdf.read_bytes().startswith(b"%PDF")
    img = imread(next(p for p in paths if p.suffix == ".png"))
    gray = img[..., :3].mean(axis=-1)
    assert gray.shape[0] > 200 and gray.shape[1] > 200
    assert gray.var() > 1e-3, "blank image"
    return img


def test_reward_heatmap_peaks_at_the_goal(root):
    with Registry(root) as reg:
        xs, values = reward_grid(reg, "r1", n=61)
    i, j = np.unravel_index(values.argmax(), values.shape)
    assert abs(xs[j]) < 0.06 and abs(xs[i]) < 0.06
    assert values.max() > values[0, 0] + 1.0  # corner is much lower


def test_obstacle_rectangle_matches_the_env():
    corners = obstacle_corners()
    assert corners.mean(axis=0) == pytest.approx(OBSTACLE_CENTRE)
    sides = sorted(np.linalg.norm(corners[k] - corners[(k + 1) % 4]) for k in range(4))
    assert sides == pytest.approx([OBSTACLE_SIZE[1]] * 2 + [OBSTACLE_SIZE[0]] * 2)
    c = torch.tensor(OBSTACLE_CENTRE)
    pts = torch.tensor(corners, dtype=torch.float32)
    assert inside_obstacle(c + 0.99 * (pts - c)).all() and not inside_obstacle(c + 1.05 * (pts - c)).any()


@pytest.mark.parametrize(
    "name, reward_id, transfer_id",
    [
        ("reward", "r1", None),  # demos overlaid
        ("reward", "r4", None),  # obstacle; demos file missing
        ("rollouts", "r1", None),  # the reward-learning policy, train and test starts
        ("rollouts", "r4", None),
        ("rollouts", None, "t1"),  # a transfer's own policy
        ("curves", "r1", None),  # reward learning over 3 seeds + transfers with a band
        ("curves", "r4", None),  # no transfers at all
        ("curves", None, "t2"),
    ],
)
def test_figures_are_written_and_not_blank(root, tmp_path, name, reward_id, transfer_id):
    with Registry(root) as reg:
        if reward_id == "r4" and name == "rollouts":
            with pytest.raises(BcirlError, match="no policy"):
                make_figure(name, registry=reg, reward_id=reward_id, out_dir=tmp_path)
            return
        paths = make_figure(name, registry=reg, reward_id=reward_id, transfer_id=transfer_id, out_dir=tmp_path / "f")
    check_image(paths)
    assert paths[0].stem == f"{name}-{transfer_id or reward_id}"


def test_demos_change_the_reward_figure(root, tmp_path):
    """The same reward drawn with and without its demos: the pictures differ."""
    with Registry(root) as reg:
        with_demos = check_image(make_figure("reward", registry=reg, reward_id="r1", out_dir=tmp_path / "a"))
        meta = reg.get("r1")
    Path(meta.demos).rename(Path(meta.demos).with_suffix(".bak"))
    try:
        with Registry(root) as reg:
            without = check_image(make_figure("reward", registry=reg, reward_id="r1", out_dir=tmp_path / "b"))
    finally:
        Path(meta.demos).with_suffix(".bak").rename(meta.demos)
    assert with_demos.shape == without.shape and not np.allclose(with_demos, without)


def test_figure_errors(root, tmp_path):
    with Registry(root) as reg:
        with pytest.raises(BcirlError, match="unknown figure"):
            make_figure("violin", registry=reg, reward_id="r1", out_dir=tmp_path)
        with pytest.raises(BcirlError, match="not a reward"):
            make_figure("reward", registry=reg, reward_id="t1", out_dir=tmp_path)
        with pytest.raises(BcirlError, match="needs a reward id"):
            make_figure("rollouts", registry=reg, reward_id=None, out_dir=tmp_path)


def test_cli_report_figure(root, tmp_path):
    from bcirl_cli.cli.app import app

    res = CliRunner().invoke(
        app,
        ["--registry", str(root), "report", "--figure", "reward", "--reward", "r1", "--out", str(tmp_path / "figs")],
    )
    assert res.exit_code == 0, res.output
    written = [Path(line) for line in res.stdout.split()]
    assert {p.name for p in written} == {"reward-r1.png", "reward-r1.pdf"} and all(p.is_file() for p in written)
    assert math.isfinite(imread(written[0]).var())


def test_frames_figure_of_a_reach_policy_and_refusal_on_pointmass(root, tmp_path):
    cfg = preset("fetch", "bcirl")
    agent = Agent.create(obs_dim=16, act_dim=7, cfg=cfg.ppo, seed=0)
    with Registry(tmp_path / "reg") as reg:
        meta = reg.register(
            "reward",
            env="fetch",
            method="bcirl",
            config=cfg,
            seed=0,
            reward=RewardNet(RewardSpec(obs_dim=16)),
            files={"policy.pt": agent.to_bytes()},
        )
        paths = make_figure("frames", registry=reg, reward_id=meta.id, out_dir=tmp_path / "figs")
    img = check_image(paths)
    assert img.shape[1] > 3 * img.shape[0]  # a row of frames
    with Registry(root) as reg, pytest.raises(BcirlError, match="pybullet"):
        make_figure("frames", registry=reg, reward_id="r1", out_dir=tmp_path / "x")

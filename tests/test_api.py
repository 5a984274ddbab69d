"""The library API (load_reward, LearnedRewardWrapper) and the ``rewards`` CLI sub-app."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
import typer
from cli_helpers import bcirl_here, one_line
from typer.testing import CliRunner

import bcirl_cli
from bcirl_cli.cli.rewards import rewards_app
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.shipped import SHIPPED, ReadOnlyRegistry
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.transfer import transfer
from bcirl_cli.runs.transfer_plan import prepare_transfer


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """A registry with reward r1 (2-D, seed 0), transfer t1 of r1 and policy p1."""
    torch.manual_seed(0)
    with Registry(tmp_path / "reg") as reg:
        reg.register(
            "reward",
            env="pointmass",
            method="bcirl",
            config=preset("pointmass", "bcirl"),
            seed=0,
            reward=RewardNet(RewardSpec(obs_dim=2)),
            metrics={"train": 0.031, "test": 0.04},
            curve=[{"step": 1280, "distance": 0.8}, {"step": 2560, "distance": 0.3}],
        )
        reg.register(
            "transfer",
            env="pointmass",
            method="ppo",
            config=preset("pointmass", "transfer"),
            seed=1,
            parent="r1",
            metrics={"test": 0.05},
            info={"dist": "test"},
        )
        reg.register("policy", env="pointmass", method="bc", config={"lr": 1e-4}, files={"policy.pt": b"weights"})
    return tmp_path / "reg"


def expected_net() -> RewardNet:
    torch.manual_seed(0)
    return RewardNet(RewardSpec(obs_dim=2))


# -- library API --------------------------------------------------------------------------------
def test_load_reward_by_path_and_env_var(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    x = torch.randn(9, 2)
    want = expected_net()(x)
    r = bcirl_cli.load_reward("r1", registry=root)
    assert isinstance(r, torch.nn.Module) and not r.training
    assert all(not p.requires_grad for p in r.parameters())
    assert r(x).shape == (9,) and torch.equal(r(x), want)
    monkeypatch.setenv("BCIRL_HOME", str(root))
    assert torch.equal(bcirl_cli.load_reward("r1")(x), want)
    with pytest.raises(BcirlError, match="artefact t1 is a transfer, not a reward"):
        bcirl_cli.load_reward("t1")
    monkeypatch.setenv("BCIRL_HOME", str(root.parent / "elsewhere"))
    with pytest.raises(BcirlError, match="no registry at"):
        bcirl_cli.load_reward("r1")


def test_wrapper_replaces_reward_with_learned_one(root: Path) -> None:
    net = expected_net()
    env = bcirl_cli.LearnedRewardWrapper(gym.make("bcirl/PointMass-v0"), "r1", registry=root)
    obs, _ = env.reset(seed=3)
    steps = 0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(np.array([-0.3, -0.3], dtype=np.float32))
        done = terminated or truncated
        steps += 1
        want = float(net(torch.as_tensor(obs).reshape(1, 2))[0].detach())
        assert reward == pytest.approx(want, abs=1e-6)
        assert info["task_reward"] == pytest.approx(-float(np.linalg.norm(obs)), abs=1e-6)  # env's dense reward
        assert reward != pytest.approx(info["task_reward"])
    assert steps == 5

    # a module works too, and a reward for the wrong state size is refused
    env2 = bcirl_cli.LearnedRewardWrapper(gym.make("bcirl/PointMass-v0"), net)
    env2.reset(seed=0)
    assert isinstance(env2.step(np.zeros(2, dtype=np.float32))[1], float)
    with pytest.raises(BcirlError, match="takes 5-D states"):
        bcirl_cli.LearnedRewardWrapper(gym.make("bcirl/PointMass-v0"), RewardNet(RewardSpec(obs_dim=5)))


# -- the CLI's ids: shipped ones need no registry of yours -------------------------------------------
@pytest.fixture
def shipped_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty working folder, no BCIRL_HOME, the shipped registries on (conftest turns them off)."""
    monkeypatch.delenv("BCIRL_SHIPPED", raising=False)
    monkeypatch.delenv("BCIRL_HOME", raising=False)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _shipped_net(layer: str, local: str) -> torch.nn.Module:
    with ReadOnlyRegistry(SHIPPED / layer) as reg:
        return reg.load_reward(local).requires_grad_(False)


@pytest.mark.parametrize(
    "artefact_id, gym_id", [("reach:r1", "bcirl/FetchReach-v0"), ("pointmass:r2", "bcirl/PointMass-v0")]
)
def test_shipped_ids_load_with_no_registry_given(shipped_only: Path, artefact_id: str, gym_id: str) -> None:
    want = _shipped_net(*artefact_id.split(":"))
    reward = bcirl_cli.load_reward(artefact_id)
    x = torch.randn(16, want.spec.obs_dim)
    assert torch.equal(reward(x), want(x))
    env = bcirl_cli.LearnedRewardWrapper(gym.make(gym_id), artefact_id)
    env.reset(seed=0)
    obs, r, *_ = env.step(env.action_space.sample())
    assert r == float(want(torch.as_tensor(obs, dtype=torch.float32).reshape(1, -1))[0])
    assert not (shipped_only / "rewards").exists()  # reading made no registry


def test_a_plain_registry_takes_a_shipped_id_in_the_plan_functions(shipped_only: Path) -> None:
    with Registry(shipped_only / "mine") as reg:
        plan = prepare_transfer(registry=reg, reward_id="reach:r1", dist="hard", steps=4100, episodes=4)
        assert plan.parent is not None and plan.parent.id == "reach:r1" and plan.env_id == "fetch"
        out = transfer(plan, registry=reg, seed=0)
        assert out.meta.id == "t1" and out.meta.parent == "reach:r1"
        assert reg.get("t1").parent == "reach:r1"


@pytest.mark.parametrize("bad", ["nope:r1", "reach:r99999", "reach:x", "r1"])
def test_the_library_says_what_the_cli_says(shipped_only: Path, bad: str, capsys) -> None:
    res = bcirl_here(capsys, "transfer", "--reward", bad, "--dist", "hard", registry=shipped_only / "rewards")
    line = one_line(res.stderr)
    assert res.returncode == 2 and line.startswith("error: ")
    calls = [
        lambda: bcirl_cli.load_reward(bad),
        lambda: bcirl_cli.LearnedRewardWrapper(gym.make("bcirl/FetchReach-v0"), bad),
    ]
    if bad != "r1":  # a registry of your own: the plan functions take one
        calls.append(lambda: prepare_transfer(registry=Registry(shipped_only / "mine"), reward_id=bad, dist="hard"))
    for call in calls:
        with pytest.raises(BcirlError) as e:
            call()
        assert "error: " + str(e.value) == line


# -- CLI sub-app ----------------------------------------------------------------------------------
def make_app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def main(ctx: typer.Context, registry: Path = typer.Option(..., "--registry")) -> None:
        ctx.obj = {"registry": registry}

    app.add_typer(rewards_app, name="rewards")
    return app


def run(root: Path, *args: str):
    return CliRunner().invoke(make_app(), ["--registry", str(root), "rewards", *args])


def test_cli_list_and_show_json(root: Path) -> None:
    res = run(root, "list", "--json")
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert [a["id"] for a in data["artefacts"]] == ["p1", "r1", "t1"] and data["problems"] == []
    assert data["artefacts"][1]["metrics"] == {"train": 0.031, "test": 0.04}

    res = run(root, "list", "--kind", "transfer", "--json")
    assert [a["id"] for a in json.loads(res.stdout)["artefacts"]] == ["t1"]
    res = run(root, "list", "--method", "bcirl", "--env", "pointmass", "--json")
    assert [a["id"] for a in json.loads(res.stdout)["artefacts"]] == ["r1"]

    res = run(root, "show", "t1", "--json")
    data = json.loads(res.stdout)
    assert data["lineage"] == ["t1", "r1"] and data["children"] == []
    assert data["artefact"]["info"] == {"dist": "test"} and data["artefact"]["parent"] == "r1"
    data = json.loads(run(root, "show", "r1", "--json").stdout)
    assert data["children"] == ["t1"] and len(data["artefact"]["curve"]) == 2

    res = run(root, "list")  # the human table
    assert res.exit_code == 0 and "r1" in res.stdout and "bcirl" in res.stdout
    res = run(root, "show", "r1")
    assert res.exit_code == 0 and "t1" in res.stdout and "reward.pt2" in res.stdout


def test_cli_export_rm_verify(root: Path, tmp_path: Path) -> None:
    res = run(root, "export", "r1", str(tmp_path / "r.pt2"), "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout) == {"id": "r1", "path": str(tmp_path / "r.pt2")}
    m = torch.export.load(str(tmp_path / "r.pt2")).module()
    x = torch.randn(3, 2)
    assert torch.allclose(m(x), expected_net()(x).detach(), atol=1e-6)

    res = run(root, "verify", "--json")
    assert res.exit_code == 0 and json.loads(res.stdout) == {
        "registry": str(root),
        "checked": 3,
        "ok": True,
        "problems": [],
    }

    res = run(root, "rm", "r1", "--json")  # refused: t1 derives from it
    assert res.exit_code != 0 and isinstance(res.exception, BcirlError)
    assert "r1 has children t1" in str(res.exception)
    assert (root / "r1").is_dir()
    res = run(root, "rm", "p1", "--json")
    assert res.exit_code == 0 and json.loads(res.stdout) == {"removed": "p1", "orphaned_children": []}

    (root / "t1" / "meta.json").write_text("{}")  # damage
    res = run(root, "verify", "--json")
    data = json.loads(res.stdout)
    assert res.exit_code == 1 and data["ok"] is False
    assert [(p["id"], p["severity"]) for p in data["problems"]] == [("t1", "error")]
    res = run(root, "list", "--json")
    data = json.loads(res.stdout)
    assert [a["id"] for a in data["artefacts"]] == ["r1"] and [p["id"] for p in data["problems"]] == ["t1"]

    res = run(root, "show", "r7")
    assert isinstance(res.exception, BcirlError) and "no artefact r7" in str(res.exception)

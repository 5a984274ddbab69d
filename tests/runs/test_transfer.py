"""Transfer runs: a frozen reward (learned or hand-engineered) trains new policies; a stored policy
runs zero-shot or is fine-tuned; every run is a registered t<N> with lineage, metrics and policy."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch
from run_helpers import run_transfer
from typer.testing import CliRunner

from bcirl_cli.envs import make_env
from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.policy_store import load_policy
from bcirl_cli.rl.agent import Agent
from bcirl_cli.rl.evaluation import evaluate
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.rl.seeds import Seeds
from bcirl_cli.runs.transfer import find_transfer
from bcirl_cli.runs.transfer_plan import method_ppo, transfer_config

UPDATE = 1280  # env steps of one point-mass PPO update (256 envs x 5 steps)


def bump_reward(k: float = 2.0, c: float = 0.5) -> RewardNet:
    """A hand-set 'learned' reward: tanh(k(x+c)) - tanh(k(x-c)) + the same in y, peaked at the goal."""
    net = RewardNet(RewardSpec(obs_dim=2, hidden=(4,)))
    with torch.no_grad():
        net.net[0].weight.copy_(torch.tensor([[k, 0.0], [k, 0.0], [0.0, k], [0.0, k]]))
        net.net[0].bias.copy_(torch.tensor([k * c, -k * c, k * c, -k * c]))
        net.net[2].weight.copy_(torch.tensor([[1.0, -1.0, 1.0, -1.0]]))
        net.net[2].bias.zero_()
    return net


def register_reward(
    reg: Registry,
    *,
    policy: bytes | None = None,
    net: RewardNet | None = None,
    seed: int = 0,
    env: str = "pointmass",
    ppo_from: str = "bcirl",
) -> str:
    """``ppo_from``: the preset whose policy architecture ``policy`` was trained with."""
    cfg = preset(env, "bcirl")
    cfg = cfg.model_copy(update={"ppo": preset(env, ppo_from).ppo})
    if policy is None and net is None:  # an untrained policy of the preset's architecture
        policy = Agent.create(obs_dim=2, act_dim=2, cfg=cfg.ppo, seed=seed).to_bytes()
    files = {"policy.pt": policy} if policy is not None else {}
    meta = reg.register(
        "reward",
        env=env,
        method="bcirl",
        config=cfg,
        seed=seed,
        reward=net or bump_reward(),
        metrics={"train_distance": 0.5},
        files=files,
    )
    return meta.id


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> dict:
    """One registry: r1 = bump reward + untrained policy; t1 = 20 PPO updates on gt-dense (test);
    t2 = 20 updates with r1's reward (test); r2 = the bump reward holding t1's trained policy."""
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("transfer") / "reg"
    with Registry(root) as reg:
        r1 = register_reward(reg)
        before = reg.load_reward(r1).state_dict()
        gt = run_transfer(reg, reward_id="gt-dense", env="pointmass", dist="test", steps=20 * UPDATE, seed=0)
        learned = run_transfer(reg, reward_id=r1, dist="test", steps=20 * UPDATE, seed=0)
        r2 = register_reward(reg, policy=reg.path(gt.meta.id, "policy.pt").read_bytes(), seed=0, ppo_from="transfer")
        after = reg.load_reward(r1).state_dict()
    # where both runs' policies started: a fresh policy of the same seed on the same 100 test episodes
    seeds = Seeds(0)
    fresh = Agent.create(obs_dim=2, act_dim=2, cfg=preset("pointmass", "bcirl").ppo, seed=seeds.policy_init)
    start = evaluate(
        make_env("pointmass", num_envs=100, dist="test", seed=seeds.final_env), fresh, seed=seeds.transfer_eval
    )
    return {
        "root": root,
        "r1": r1,
        "r2": r2,
        "gt": gt,
        "learned": learned,
        "before": before,
        "after": after,
        "start": start,
    }


def test_reward_mode_trains_a_new_policy_with_the_frozen_reward(trained):
    out = trained["learned"]
    m = out.meta
    assert m.id == "t2" and m.kind == "transfer" and m.parent == "r1" and m.method == "bcirl"
    assert m.env == "pointmass" and m.seed == 0
    assert m.config["mode"] == "reward" and m.config["dist"] == "test" and m.config["reward"] == "learned"
    assert m.config["train"]["total_steps"] == 20 * UPDATE and m.config["episodes"] == 100
    assert m.info["mode"] == "reward" and m.info["dist"] == "test" and "agent_ppo" in m.info
    # lineage only: recorded, but not in the config (whose hash finds equal runs), so reuse is unaffected
    assert isinstance(m.info["wall_seconds"], float) and "wall_seconds" not in json.dumps(m.config)
    # the reward steers a fresh policy from the unit circle (distance ~1.0) halfway to the goal
    # (0.998 +- 0.0001 -> 0.481 +- 0.0008 here; s.e. over 100 episodes)
    assert m.metrics["distance"] < trained["start"].mean - 0.4, (m.metrics, trained["start"].mean)
    assert 0 < m.metrics["distance_se"] < 0.1 and m.metrics["episodes"] == 100
    assert 0.0 <= m.metrics["success_rate"] <= 1.0 and m.metrics["env_steps"] == 20 * UPDATE
    assert m.curve and m.curve[-1]["step"] == 20 * UPDATE and m.curve[-1]["distance"] < trained["start"].mean - 0.4
    # the reward stayed frozen
    assert all(torch.equal(trained["before"][k], trained["after"][k]) for k in trained["before"])


def test_a_learned_reward_is_transferred_with_its_methods_policy_settings(trained):
    """The paper uses each method's policy hyperparameters in training and in transfer; gt rewards
    (and methods that train no PPO policy) use the env's transfer preset."""
    bcirl_ppo = preset("pointmass", "bcirl").ppo
    env_ppo = preset("pointmass", "transfer").ppo
    assert bcirl_ppo.squash_mean and not env_ppo.squash_mean  # the two differ, so the check bites
    learned, gt = trained["learned"].meta, trained["gt"].meta
    assert learned.config["train"]["ppo"] == bcirl_ppo.model_dump(mode="json")
    assert learned.info["agent_ppo"]["squash_mean"] is True
    assert gt.config["train"]["ppo"] == env_ppo.model_dump(mode="json")
    assert method_ppo("maxent", preset("pointmass", "maxent").model_dump(mode="json")) is None
    assert method_ppo("airl", preset("pointmass", "airl").model_dump(mode="json")) == preset("pointmass", "airl").ppo


def test_stored_policy_reproduces_the_registered_metric(trained):
    """policy.pt of a transfer, rebuilt by load_policy, gives the registered distance exactly."""
    with Registry(trained["root"]) as reg:
        agent = load_policy(reg, trained["learned"].meta.id)
    env = make_env("pointmass", num_envs=100, dist="test", seed=0 + 2)
    ev = evaluate(env, agent, seed=Seeds(0).transfer_eval)
    assert ev.mean == pytest.approx(trained["learned"].metrics["distance"], abs=1e-6)


def test_gt_reward_runs_have_no_parent_and_name_the_reward(trained):
    m = trained["gt"].meta
    assert m.parent is None and m.method == "gt-dense" and m.info["gt_reward"] == "gt-dense"
    assert m.config["reward"] == "gt-dense" and m.config["train"]["reward"] == "gt-dense"
    assert m.metrics["distance"] < trained["start"].mean - 0.4  # the true reward, the same 20 updates
    sparse = transfer_config("pointmass", mode="reward", dist="test", reward="gt-sparse", steps=20 * UPDATE)
    with Registry(trained["root"]) as reg:
        assert find_transfer(reg, reward_id="gt-dense", env_id="pointmass", config=m.config, seed=0).id == m.id
        assert find_transfer(reg, reward_id="gt-sparse", env_id="pointmass", config=sparse, seed=0) is None


def test_policy_mode_runs_the_reward_learning_policy_zero_shot(trained):
    with Registry(trained["root"]) as reg:
        out = run_transfer(reg, reward_id=trained["r2"], dist="test", mode="policy", seed=0)
        assert out.meta.parent == trained["r2"] and out.meta.config["train"] is None
        assert "policy.pt" not in out.meta.files and out.metrics["env_steps"] == 0
        # the same policy, the same evaluation episodes: exactly the trained run's result
        assert out.metrics["distance"] == pytest.approx(trained["gt"].metrics["distance"], abs=1e-6)
        # load_policy of a zero-shot run falls back to its parent's policy
        agent = load_policy(reg, out.meta.id)
        assert torch.equal(agent.actor_params, load_policy(reg, trained["r2"]).actor_params)


def test_policy_plus_reward_fine_tunes_from_the_stored_policy(trained):
    with Registry(trained["root"]) as reg:
        tuned = run_transfer(reg, reward_id=trained["r2"], dist="test", mode="policy+reward", steps=2 * UPDATE, seed=0)
        scratch = run_transfer(reg, reward_id=trained["r2"], dist="test", mode="reward", steps=2 * UPDATE, seed=0)
        assert tuned.meta.config["mode"] == "policy+reward" and "policy.pt" in tuned.meta.files
        # starts from the trained policy (step-0 point of the curve), so it is far ahead of a
        # from-scratch policy given the same two updates
        assert tuned.curve[0]["step"] == 0 and tuned.curve[0]["distance"] < trained["start"].mean - 0.4
        assert tuned.metrics["distance"] < scratch.metrics["distance"] - 0.1, (tuned.metrics, scratch.metrics)
        assert set(reg.children(trained["r2"])) >= {tuned.meta.id, scratch.meta.id}


@pytest.fixture(scope="module")
def error_root(tmp_path_factory) -> Path:
    """r1 with a policy, r2 without one."""
    root = tmp_path_factory.mktemp("errors") / "reg"
    with Registry(root) as reg:
        register_reward(reg)
        reg.register(
            "reward", env="pointmass", method="bcirl", config=preset("pointmass", "bcirl"), seed=1, reward=bump_reward()
        )
    return root


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"reward_id": "r99", "dist": "test"}, "no artefact r99"),
        ({"reward_id": "banana", "dist": "test"}, "not an artefact id"),
        ({"reward_id": "r1", "dist": "moon"}, "unknown distribution 'moon'"),
        ({"reward_id": "r1", "dist": "test", "mode": "sideways"}, "^mode: unknown mode"),
        ({"reward_id": "r1", "dist": "test", "steps": 100}, "less than one PPO update"),
        ({"reward_id": "r1", "dist": "test", "env": "pointmass-obstacle"}, "was learned on 'pointmass'"),
        ({"reward_id": "r2", "dist": "test", "mode": "policy"}, "has no policy.pt"),
        ({"reward_id": "r2", "dist": "test", "mode": "policy+reward"}, "has no policy.pt"),
        ({"reward_id": "gt-dense", "dist": "test"}, "^env: gt-dense is the env's own reward"),
        ({"reward_id": "gt-sparse", "dist": "test", "env": "pointmass", "mode": "policy"}, "needs a learned policy"),
        ({"reward_id": "r1", "dist": "test", "backend": "pybullet"}, "no backend 'pybullet'"),
    ],
)
def test_bad_requests_are_clear_errors_and_register_nothing(error_root, kwargs, needle):
    with Registry(error_root) as reg:
        with pytest.raises(BcirlError, match=needle.replace("(", r"\(")):
            run_transfer(reg, **kwargs)
        assert reg.find("transfer") == []


def test_cli_transfer_json_and_rewards_show_lists_children(tmp_path):
    from bcirl_cli.cli.app import app

    root = tmp_path / "reg"
    with Registry(root) as reg:
        register_reward(reg)
    runner = CliRunner()
    res = runner.invoke(
        app,
        [
            "--registry",
            str(root),
            "transfer",
            "--reward",
            "r1",
            "--dist",
            "train",
            "--steps",
            str(UPDATE),
            "--episodes",
            "10",
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    payload = json.loads(res.stdout.strip().splitlines()[-1])
    assert payload["id"] == "t1" and payload["parent"] == "r1" and payload["metrics"]["episodes"] == 10
    show = runner.invoke(app, ["--registry", str(root), "rewards", "show", "r1", "--json"])
    assert show.exit_code == 0 and json.loads(show.stdout)["children"] == ["t1"]


def test_cli_bad_distribution_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    from bcirl_cli import cli

    root = tmp_path / "reg"
    with Registry(root) as reg:
        register_reward(reg)
    monkeypatch.setattr(sys, "argv", ["bcirl", "--registry", str(root), "transfer", "--reward", "r1", "--dist", "moon"])
    with pytest.raises(SystemExit) as exit_info:
        cli.main()
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "moon" in lines[0] and "Traceback" not in err
    with Registry(root) as reg:
        assert reg.find("transfer") == []


@pytest.mark.slow
def test_gt_dense_transfer_solves_the_test_distribution(tmp_path):
    """The transfer preset's PPO, on the hand-engineered reward, reaches the goal from test starts."""
    with Registry(tmp_path / "reg") as reg:
        out = run_transfer(reg, reward_id="gt-dense", env="pointmass", dist="test", steps=300 * UPDATE)
    assert out.metrics["distance"] < 0.1, out.metrics


def _fetch_reward_with_policy(reg: Registry) -> str:
    """A Fetch reward artefact (an untrained net) with a fresh policy beside it."""
    cfg = preset("fetch", "bcirl")
    agent = Agent.create(obs_dim=16, act_dim=7, cfg=cfg.ppo, seed=0)
    reward = RewardNet(RewardSpec(obs_dim=16))
    return reg.register(
        "reward", env="fetch", method="bcirl", config=cfg, seed=0, reward=reward, files={"policy.pt": agent.to_bytes()}
    ).id


def test_zero_shot_on_pybullet_matches_the_torch_model(tmp_path):
    """Train-side torch, evaluation on pybullet physics: the same policy lands in the same place."""
    with Registry(tmp_path / "reg") as reg:
        rid = _fetch_reward_with_policy(reg)
        on_torch = run_transfer(reg, reward_id=rid, dist="train", mode="policy", episodes=4, seed=0)
        on_bullet = run_transfer(
            reg,
            reward_id=rid,
            dist="train",
            mode="policy",
            episodes=4,
            seed=0,
            backend="torch",
            eval_backend="pybullet",
        )
    assert on_bullet.meta.config["eval_backend"] == "pybullet"
    assert on_torch.metrics["distance"] == pytest.approx(on_bullet.metrics["distance"], abs=0.02)


def test_a_reward_run_evaluated_elsewhere_reuses_the_policy_trained_on_torch(tmp_path):
    """Training never reads the evaluation backend: the pybullet-evaluated run of a reward-mode
    transfer takes the torch-evaluated twin's policy (same bytes) and only evaluates it."""
    with Registry(tmp_path / "reg") as reg:
        rid = _fetch_reward_with_policy(reg)
        first = run_transfer(reg, reward_id=rid, dist="easy", steps=4100, episodes=20, seed=0)
        second = run_transfer(reg, reward_id=rid, dist="easy", steps=4100, episodes=20, seed=0, eval_backend="pybullet")
        assert second.meta.info["policy_from"] == first.meta.id and "policy_from" not in first.meta.info
        assert reg.path(second.meta.id, "policy.pt").read_bytes() == reg.path(first.meta.id, "policy.pt").read_bytes()
        assert second.meta.config["eval_backend"] == "pybullet" and second.meta.info["env_steps"] == 4100
        # one policy, the same 20 episodes, two physics: the kinematic model and pybullet agree to
        # well under a millimetre at the end effector (docs/reach.md), so do their final distances
        assert second.metrics["distance"] == pytest.approx(first.metrics["distance"], abs=1e-3)

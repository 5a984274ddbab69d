"""The shipped registry as a read-only layer: read beside the user's, never written, and a
transfer of a shipped reward registered in the user's registry with the shipped id as parent."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
import torch
from cli_helpers import bcirl

from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.core import Registry
from bcirl_cli.registry.shipped import SHIPPED, open_layered, shipped_roots
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.transfer_plan import transfer_config


def _tree_hash(root: Path) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture()
def shipped(tmp_path, monkeypatch) -> Path:
    torch.manual_seed(0)
    base = tmp_path / "study"
    with Registry(base / "pm") as reg:
        for seed in (0, 1):
            r = reg.register(
                "reward",
                env="pointmass",
                method="bcirl",
                config=preset("pointmass", "bcirl"),
                seed=seed,
                reward=RewardNet(RewardSpec(obs_dim=2)),
                metrics={"train_distance": 0.01 * (seed + 1)},
            )
            reg.register(
                "transfer",
                env="pointmass",
                method="bcirl",
                seed=seed,
                parent=r.id,
                config=transfer_config("pointmass", mode="reward", dist="test", steps=1280),
                metrics={"distance": 0.02 * (seed + 1), "episodes": 100},
                info={"mode": "reward", "dist": "test"},
            )
    monkeypatch.setenv("BCIRL_SHIPPED", str(base))
    return base


def test_layers_are_found_and_can_be_turned_off(shipped, monkeypatch):
    assert shipped_roots() == {"pm": shipped / "pm"}
    monkeypatch.setenv("BCIRL_SHIPPED", "none")
    assert shipped_roots() == {}


def test_report_reads_the_shipped_runs_without_a_user_registry_and_writes_nothing(shipped, tmp_path):
    before = _tree_hash(shipped)
    user = tmp_path / "mine"
    res = bcirl("report", "--table", "pointmass", "--format", "json", registry=user)
    assert res.returncode == 0, res.stderr
    cells = {(c["row"], c["method"]): c for c in json.loads(res.stdout)["cells"]}
    assert cells[("Eval (Test)", "bcirl")]["values"] == pytest.approx([0.02, 0.04])
    assert cells[("Eval (Test)", "bcirl")]["ids"] == ["pm:t1", "pm:t2"]
    assert not user.exists() and _tree_hash(shipped) == before


def test_a_transfer_of_a_shipped_reward_lands_in_the_user_registry(shipped, tmp_path):
    before = _tree_hash(shipped)
    user = tmp_path / "mine"
    res = bcirl("transfer", "--reward", "pm:r1", "--dist", "test", "--steps", "1280", "--json", registry=user)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["id"] == "t1" and out["parent"] == "pm:r1"
    show = json.loads(bcirl("rewards", "show", "t1", "--json", registry=user).stdout)
    assert show["lineage"] == ["t1", "pm:r1"]
    assert _tree_hash(shipped) == before  # nothing in the shipped folder changed
    verify = bcirl("rewards", "verify", registry=user)
    assert verify.returncode == 0 and "0 errors, 0 warnings" in verify.stdout + verify.stderr
    bad = bcirl("transfer", "--reward", "nope:r1", "--dist", "test", registry=user)
    assert bad.returncode == 2 and "no shipped registry 'nope'" in bad.stderr


def test_rewards_show_and_export_read_shipped_ids(shipped, tmp_path):
    before = _tree_hash(shipped)
    user = tmp_path / "mine"
    show = bcirl("rewards", "show", "pm:r1", "--json", registry=user)
    assert show.returncode == 0, show.stderr
    out = json.loads(show.stdout)
    assert out["artefact"]["id"] == "pm:r1" and out["children"] == ["pm:t1"]
    assert Path(out["path"]) == shipped / "pm" / "r1"
    res = bcirl("rewards", "export", "pm:r1", str(tmp_path / "r1.pt2"), registry=user)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "r1.pt2").read_bytes() == (shipped / "pm" / "r1" / "reward.pt2").read_bytes()
    # a user's transfer of the shipped reward is one of its children too
    assert bcirl("transfer", "--reward", "pm:r1", "--dist", "test", "--steps", "1280", registry=user).returncode == 0
    assert json.loads(bcirl("rewards", "show", "pm:r1", "--json", registry=user).stdout)["children"] == ["pm:t1", "t1"]
    missing = bcirl("rewards", "show", "pm:r9", registry=user)
    assert missing.returncode == 2 and "r9" in missing.stderr
    assert not (user / "r1").exists() and _tree_hash(shipped) == before


def test_the_shipped_layer_refuses_writes(shipped):
    with open_layered(shipped / "mine", create=False) as reg:
        with pytest.raises(BcirlError, match="read-only"):
            reg.layers["pm"].register(
                "reward",
                env="pointmass",
                method="bcirl",
                config=preset("pointmass", "bcirl"),
                seed=0,
                reward=RewardNet(RewardSpec(obs_dim=2)),
            )
        assert [m.id for m in reg.find("reward")] == ["pm:r1", "pm:r2"]
        assert reg.get("pm:t2").parent == "pm:r2"


def test_the_package_ships_its_registries(monkeypatch):
    """Found through the package however it is installed (a checkout's rewards/study, a wheel's
    package data), with every folder of the study."""
    monkeypatch.delenv("BCIRL_SHIPPED")
    assert {"reach", "pointmass", "pointmass-obstacle"} <= set(shipped_roots())
    assert all(root.parent == SHIPPED for root in shipped_roots().values())
    total = sum(p.stat().st_size for p in SHIPPED.rglob("*") if p.is_file())
    assert total <= 50 * 2**20, total  # it ships in every wheel

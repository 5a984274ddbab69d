"""Registry.ingest: an artefact made in another registry (a Ray worker's) registered from its
metadata and its files' bytes, with the same lineage; damaged or mismatched input is refused."""

from __future__ import annotations

import pytest
import torch

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.nets import RewardNet, RewardSpec
from bcirl_cli.runs.jobs import pack


def _made_elsewhere(root) -> tuple:
    """A reward r1 and its transfer t1 in a registry of their own."""
    torch.manual_seed(0)
    with Registry(root) as reg:
        r = reg.register(
            "reward",
            env="pointmass",
            method="bcirl",
            config={"lr": 1e-3},
            seed=3,
            metrics={"train_distance": 0.1},
            reward=RewardNet(RewardSpec(obs_dim=2, hidden=(8,))),
            files={"policy.pt": b"policy"},
            info={"backend": "torch"},
        )
        t = reg.register(
            "transfer",
            env="pointmass",
            method="bcirl",
            config={"mode": "reward"},
            seed=3,
            parent=r.id,
            files={"policy.pt": b"new policy"},
        )
        return pack(reg, r.id), pack(reg, t.id)


def test_ingest_keeps_everything_but_the_id(tmp_path):
    reward, run = _made_elsewhere(tmp_path / "worker")
    with Registry(tmp_path / "mine") as reg:
        reg.register("reward", env="pointmass", method="airl", config={}, reward=RewardNet(RewardSpec(obs_dim=2)))
        got = reg.ingest(reward.meta, reward.files)
        child = reg.ingest(run.meta.model_copy(update={"parent": got.id}), run.files)
        assert (got.id, child.id, child.parent) == ("r2", "t1", "r2")
        assert reg.lineage("t1") == ["t1", "r2"] and reg.verify() == []
        same = {"id", "parent"}
        assert got.model_dump(exclude=same) == reward.meta.model_dump(exclude=same)
        assert pack(reg, "r2").files == reward.files  # byte for byte
        assert reg.load_reward("r2") is not None


def test_ingest_with_its_own_id_for_a_workers_inputs(tmp_path):
    reward, run = _made_elsewhere(tmp_path / "worker")
    with Registry(tmp_path / "w2") as reg:
        reg.ingest(reward.meta.model_copy(update={"id": "r7"}), reward.files, keep_id=True)
        assert reg.ingest(run.meta.model_copy(update={"parent": "r7"}), run.files).parent == "r7"
        after = reg.register(
            "reward", env="pointmass", method="airl", config={}, reward=RewardNet(RewardSpec(obs_dim=2))
        )
        assert after.id == "r8"  # the counter never goes back
        with pytest.raises(BcirlError, match="r7 is already in"):
            reg.ingest(reward.meta.model_copy(update={"id": "r7"}), reward.files, keep_id=True)


@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda f: {**f, "policy.pt": b"other"}, "does not match its sha256"),
        (lambda f: {k: v for k, v in f.items() if k != "policy.pt"}, "are not those"),
        (lambda f: {**f, "extra.bin": b"x"}, "are not those"),
    ],
)
def test_ingest_refuses_files_that_do_not_match_the_meta(tmp_path, damage, words):
    reward, _ = _made_elsewhere(tmp_path / "worker")
    with Registry(tmp_path / "mine") as reg:
        with pytest.raises(BcirlError, match=words):
            reg.ingest(reward.meta, damage(reward.files))
        assert reg.find("reward") == [] and list(tmp_path.joinpath("mine").glob(".tmp-*")) == []


def test_ingest_refuses_a_parent_not_registered_here(tmp_path):
    _, run = _made_elsewhere(tmp_path / "worker")
    with Registry(tmp_path / "mine") as reg:
        with pytest.raises(BcirlError, match="parent r1 is not in the registry"):
            reg.ingest(run.meta, run.files)
        assert reg.find("transfer") == []

"""Cases 1 and 2 of the fault trial (issue 28): a rolled-back ``rewards rm`` is never a deletion,
whatever runs after it (``reindex``, ``verify --clean``), and a run killed at any step of its
registration is registered once: ``--resume`` adopts it, never trains it again."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import cli, tiny_registry
from fault_helpers import LEARN, ROOT, kill_at, snapshot

from bcirl_cli.registry.core import Registry

REMOVE_T2 = ("rewards", "rm", "t2")


def ids(root: Path) -> list[str]:
    with Registry(root) as reg:
        return [m.id for m in reg.list()]


@pytest.mark.parametrize("damage", ["none", "index-deleted"])
def test_rolled_back_rm_survives_reindex_and_clean(tmp_path: Path, damage: str, capsys) -> None:
    root = tiny_registry(tmp_path / "reg")
    before = snapshot(root)
    kill_at(root, "remove-marked", *REMOVE_T2)  # killed before its COMMIT: nothing was removed
    if damage == "index-deleted":  # then the index is lost too: the removal's outcome cannot be told
        (root / "registry.db").unlink()
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "reindex")
    assert code == 0 and "indexed 3 artefacts" in err and "kept" in err, err
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify", "--clean")
    assert code == 0 and "deleted" not in err, err
    assert ids(root) == ["r1", "t1", "t2"]
    assert snapshot(root) == before  # every byte of every artefact is still there
    assert not list(root.glob(".removing-*"))


def test_committed_rm_stays_removed_through_reindex(tmp_path: Path, capsys) -> None:
    root = tiny_registry(tmp_path / "reg")
    kill_at(root, "remove-committed", *REMOVE_T2)  # killed after its COMMIT: t2 is removed
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "reindex")
    assert code == 0 and "indexed 2 artefacts" in err and "t2" in err, err
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify", "--clean")
    assert code == 0, err
    assert ids(root) == ["r1", "t1"] and not (root / "t2").exists()
    with Registry(root) as reg:
        assert reg.verify() == []


def _only_reward(root: Path) -> bytes:
    with Registry(root) as reg:
        rewards = reg.list(kind="reward")
        assert [m.id for m in rewards] == ["r1"], [m.id for m in rewards]  # nothing doubled
        assert [p for p in reg.verify() if p.severity == "error"] == []
        return reg.path("r1", "reward.safetensors").read_bytes()


_STRAIGHT: dict[str, bytes] = {}


@pytest.fixture
def straight(tmp_path_factory, capsys) -> bytes:
    """The uninterrupted run's reward bytes (run once, in this process)."""
    if "r1" not in _STRAIGHT:
        root = tmp_path_factory.mktemp("straight")
        code, _, err = cli(capsys, "--registry", str(root), *LEARN)
        assert code == 0, err
        _STRAIGHT["r1"] = (root / "r1" / "reward.safetensors").read_bytes()
    return _STRAIGHT["r1"]


#: each step of a learning run's registration, and whether the killed run's result is registered
POINTS = {
    "checkpoint-claimed": False,  # the claim is written, the folder has not taken the id
    "register-renamed": True,  # the folder has its id, no row: adopted
    "register-committed": True,  # registered; its checkpoint folder is still there
}


@pytest.mark.parametrize("point", list(POINTS))
def test_run_killed_while_registering_is_registered_once(tmp_path: Path, point: str, straight: bytes, capsys) -> None:
    root = tmp_path / "reg"
    kill_at(root, point, *LEARN)
    (claim,) = (root / "checkpoints").glob("*/*/registered.json")  # the killed run's claim on r1
    assert json.loads(claim.read_text())["id"] == "r1"
    code, _, err = cli(capsys, "--registry", str(root), *LEARN, "--resume")
    assert code == 0, err
    if POINTS[point]:
        assert "adopted, nothing retrained" in err and "resumed from" not in err, err
    else:
        assert "resumed from iteration" in err, err  # its last checkpoint: nothing lost either
    assert _only_reward(root) == straight  # the same bytes as the run never killed
    assert not list((root / "checkpoints").glob("*/*"))  # the leftover checkpoint is gone


#: a transfer of the ground-truth reward, two PPO updates, a checkpoint after each
TRANSFER = (
    "import sys; from bcirl_cli.registry.core import Registry; from bcirl_cli.runs import checks\n"
    "from bcirl_cli.runs.transfer import transfer; from bcirl_cli.runs.transfer_plan import prepare_transfer\n"
    "checks.set_determinism()\n"
    "with Registry(sys.argv[1]) as reg:\n"
    "    plan = prepare_transfer(registry=reg, reward_id='gt-dense', env='pointmass', dist='train',"
    " steps=2 * 1280, episodes=4)\n"
    "    print(transfer(plan, registry=reg, seed=1, resume=True, checkpoint_every=1).meta.id)\n"
)


def test_transfer_killed_after_its_commit_is_adopted_on_resume(tmp_path: Path) -> None:
    root = tmp_path / "reg"

    def run(fault: str | None) -> subprocess.CompletedProcess:
        env = {k: v for k, v in os.environ.items() if k != "BCIRL_FAULT"}
        env.update({"BCIRL_FAULT": fault} if fault else {})
        return subprocess.run(
            [sys.executable, "-c", TRANSFER, str(root)], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
        )

    assert run("register-committed").returncode < 0  # SIGKILLed, its checkpoint folder left behind
    assert list((root / "checkpoints").glob("*/*/registered.json"))
    again = run(None)
    assert again.returncode == 0 and again.stdout.strip() == "t1", again.stderr
    assert ids(root) == ["t1"] and not list((root / "checkpoints").glob("*/*"))  # adopted, not a t2

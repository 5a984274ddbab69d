"""Cases 3-6 of the fault trial (issue 28): a damaged or cut checkpoint is named and refused, the
shipped layers are read-only however they are opened, ``verify`` runs SQLite's integrity check,
and an index that is missing (or a folder) beside artefact folders is an error naming reindex."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from cli_helpers import cli, one_line, tiny_registry
from fault_helpers import LEARN, kill_at, snapshot

from bcirl_cli.registry.core import Registry


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory) -> Path:
    """A registry whose learning run was SIGKILLed after its second checkpoint (made once)."""
    root = tmp_path_factory.mktemp("killed") / "reg"
    kill_at(root, "checkpoint-written:2", *LEARN)
    return root


@pytest.mark.parametrize("damage", ["flipped-byte", "truncated"])
def test_damaged_checkpoint_is_named_and_refused(killed_run: Path, tmp_path: Path, damage: str, capsys) -> None:
    root = tmp_path / "reg"
    shutil.copytree(killed_run, root)
    (latest,) = (root / "checkpoints").glob("*/*/latest.pt")
    data = bytearray(latest.read_bytes())
    if damage == "flipped-byte":
        data[len(data) // 2] ^= 0x01
    else:
        data = data[: len(data) // 3]
    latest.write_bytes(bytes(data))
    code, out, err = cli(capsys, "--registry", str(root), *LEARN, "--resume")
    line = one_line(err)
    assert code == 2 and str(latest) in line and "nothing was run" in line, err
    assert out == "" and ("sha256" in line or "cut short" in line)
    with Registry(root) as reg:
        assert reg.list() == []  # nothing trained, nothing registered
    assert latest.read_bytes() == bytes(data)  # the evidence is left as it was


def test_clean_checkpoint_still_resumes(killed_run: Path, tmp_path: Path, capsys) -> None:
    root = tmp_path / "reg"
    shutil.copytree(killed_run, root)
    code, _, err = cli(capsys, "--registry", str(root), *LEARN, "--resume")
    assert code == 0 and "resumed from iteration 2" in err, err


@pytest.fixture
def shipped_copy(tmp_path: Path, monkeypatch) -> Path:
    """A shipped layer, as ``BCIRL_SHIPPED`` names one: a registry of r1, t1, t2."""
    base = tmp_path / "study"
    tiny_registry(base / "pm")
    monkeypatch.setenv("BCIRL_SHIPPED", str(base))
    return base / "pm"


@pytest.mark.parametrize(
    "args",
    [
        ("rewards", "rm", "t1"),
        ("rewards", "rm", "--force", "r1"),
        ("rewards", "verify", "--clean"),
        ("rewards", "reindex"),
    ],
)
def test_shipped_layer_is_read_only_by_path(shipped_copy: Path, args: tuple[str, ...], capsys) -> None:
    before = {p: p.read_bytes() for p in sorted(shipped_copy.rglob("*")) if p.is_file()}
    code, out, err = cli(capsys, "--registry", str(shipped_copy), *args)
    line = one_line(err)
    assert code == 2 and "read-only" in line and "nothing was changed" in line, err
    after = {p: p.read_bytes() for p in sorted(shipped_copy.rglob("*")) if p.is_file()}
    assert after == before  # not a byte written, not a file added


def test_rm_of_a_shipped_id_says_read_only(tmp_path: Path, capsys) -> None:
    root = tiny_registry(tmp_path / "reg")
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "rm", "reach:r1")
    assert code == 2 and "read-only" in one_line(err), err


def test_the_package_study_is_read_only_by_path(capsys) -> None:
    """The real shipped study, by its path (refused before anything is opened for writing)."""
    from bcirl_cli.util import shipped_data

    reach = shipped_data("study") / "reach"
    if not (reach / "registry.db").is_file():
        pytest.skip(f"no shipped study at {reach}")
    before = sorted(p.name for p in reach.iterdir())
    code, _, err = cli(capsys, "--registry", str(reach), "rewards", "rm", "t1")
    assert code == 2 and "read-only" in one_line(err), err
    assert sorted(p.name for p in reach.iterdir()) == before


def test_verify_runs_the_integrity_check(tmp_path: Path, capsys) -> None:
    root = tiny_registry(tmp_path / "reg", transfers=40)  # enough rows for an index past page 4
    db = root / "registry.db"
    assert db.stat().st_size > 5 * 4096, db.stat().st_size
    with open(db, "r+b") as f:  # dd if=/dev/urandom of=registry.db bs=4096 seek=4 count=1 conv=notrunc
        f.seek(4 * 4096)
        f.write(os.urandom(4096))
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify")
    damaged = ("integrity_check" in err or "malformed" in err) and "rewards reindex" in err
    assert code != 0 and damaged, err  # a found error (exit 1), or the one-line refusal (exit 2)
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify", "--clean")
    assert code != 0 and "rewards reindex" in err and "deleted" not in err, err
    assert sorted(p.name for p in root.iterdir() if p.is_dir()) == sorted(["r1", *(f"t{k}" for k in range(1, 41))])


@pytest.mark.parametrize("damage", ["deleted", "a-folder"])
@pytest.mark.parametrize(
    "args",
    [
        ("report", "--table", "pointmass"),
        ("rewards", "show", "r1"),
        ("rewards", "list"),
        ("rewards", "export", "r1", "OUT"),
        ("transfer", "--reward", "r1", "--env", "pointmass", "--dist", "train", "--steps", "1280"),
    ],
)
def test_missing_index_names_reindex(tmp_path: Path, damage: str, args: tuple[str, ...], capsys, monkeypatch) -> None:
    root = tiny_registry(tmp_path / "reg")
    before = snapshot(root)
    (root / "registry.db").unlink()
    if damage == "a-folder":
        (root / "registry.db").mkdir()
    monkeypatch.delenv("BCIRL_SHIPPED")  # with the shipped layers on, as a user has them
    args = tuple(str(tmp_path / "out") if a == "OUT" else a for a in args)
    code, out, err = cli(capsys, "--registry", str(root), *args)
    line = one_line(err)
    assert code == 2 and "rewards reindex" in line and "3 artefact folder" in line, (args, err)
    assert out == "" and snapshot(root) == before
    if damage == "a-folder":
        shutil.rmtree(root / "registry.db")
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "reindex")
    assert code == 0 and snapshot(root) == before, err

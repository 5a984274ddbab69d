"""Fault injection: a real SIGKILL at each step of a registration or removal (``BCIRL_FAULT``, read
by ``bcirl_cli.faults``), and each kind of index damage. After every one, nothing registered is
lost, the artefact being written is registered or invisible, and every message is one line."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import cli, one_line, tiny_registry

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry

ROOT = Path(__file__).resolve().parents[2]

#: registers t3 (a transfer with one file) in the registry given as argv[1]
REGISTER = (
    "import sys; from bcirl_cli.registry.core import Registry\n"
    "with Registry(sys.argv[1]) as r:\n"
    "    r.register('transfer', env='pointmass', method='ppo', config={'k': 3}, seed=3, parent='r1',"
    " files={'policy.pt': b'p' * 4000})\n"
)
REMOVE = (
    "import sys; from bcirl_cli.registry.core import Registry\nwith Registry(sys.argv[1]) as r:\n    r.remove('t2')\n"
)


@pytest.fixture
def filled(tmp_path: Path) -> Path:
    """A registry holding r1 (a reward), t1 and t2 (its transfers)."""
    return tiny_registry(tmp_path / "reg")


def snapshot(root: Path) -> dict[str, bytes]:
    """Every file of r1, t1 and t2, by path."""
    return {
        str(p.relative_to(root)): p.read_bytes()
        for a in ("r1", "t1", "t2")
        for p in sorted((root / a).rglob("*"))
        if p.is_file()
    }


def kill_at(point: str, script: str, root: Path) -> None:
    res = subprocess.run(
        [sys.executable, "-c", script, str(root)],
        env={**os.environ, "BCIRL_FAULT": point},
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert res.returncode == -signal.SIGKILL, res.stderr


def assert_intact(root: Path, before: dict[str, bytes], *, removed: bool = False) -> None:
    with Registry(root) as reg:
        ids = [m.id for m in reg.list()]
        expect = ["r1", "t1"] if removed else ["r1", "t1", "t2"]
        assert ids[: len(expect)] == expect
        assert [p for p in reg.verify() if p.severity == "error"] == []
        for a in expect:
            for name in reg.get(a).files:
                reg.path(a, name)  # hash-checked
    assert {k: v for k, v in snapshot(root).items() if not (removed and k.startswith("t2"))} == {
        k: v for k, v in before.items() if not (removed and k.startswith("t2"))
    }


# which state each kill must leave the new artefact t3 in, before and after `verify --clean`
KILLS = {
    "register-files-written": ("invisible", "abandoned temporary folder"),
    "register-meta-written": ("invisible", "abandoned temporary folder"),
    "register-renamed": ("orphan", "--clean` adopts it"),
    "register-inserted": ("orphan", "--clean` adopts it"),
    "register-committed": ("registered", None),
}


@pytest.mark.parametrize("point", list(KILLS))
def test_kill_at_each_registration_step(filled: Path, point: str, capsys) -> None:
    before = snapshot(filled)
    kill_at(point, REGISTER, filled)
    state, warning = KILLS[point]
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "verify")
    assert code == 0, err  # warnings only: nothing is damaged
    lines = err.strip().splitlines()
    assert all("Traceback" not in ln for ln in lines) and "delete it by hand" not in err
    if warning:
        assert len(lines) == 2 and warning in lines[0], err  # one line per finding, then the summary
    with Registry(filled) as reg:
        assert ("t3" in [m.id for m in reg.list()]) == (state == "registered")
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "verify", "--clean")
    assert code == 0, err
    assert_intact(filled, before)
    with Registry(filled) as reg:
        listed = [m.id for m in reg.list()]
        assert ("t3" in listed) == (state in ("registered", "orphan"))  # complete ones are adopted
        assert reg.verify() == []
        assert sorted(p.name for p in filled.iterdir() if p.name.startswith(".")) == []
        nxt = reg.register("transfer", env="pointmass", method="ppo", config={"k": 9}, seed=9)
        assert nxt.id == ("t4" if "t3" in listed else "t3")


def test_next_registration_adopts_an_orphan(filled: Path) -> None:
    kill_at("register-renamed", REGISTER, filled)
    with Registry(filled) as reg:
        assert reg.register("transfer", env="pointmass", method="ppo", config={"k": 9}, seed=9).id == "t4"
        assert [m.id for m in reg.list(kind="transfer")] == ["t1", "t2", "t3", "t4"]
        assert reg.verify() == []


@pytest.mark.parametrize("point", ["remove-marked", "remove-committed", "remove-trashed"])
def test_kill_during_removal(filled: Path, point: str, capsys) -> None:
    before = snapshot(filled)
    kill_at(point, REMOVE, filled)
    removed = point != "remove-marked"  # killed before its COMMIT: the removal never happened
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "verify", "--clean")
    assert code == 0 and "adopts" not in err and "adopted" not in err, err  # a removed artefact stays removed
    assert_intact(filled, before, removed=removed)
    with Registry(filled) as reg:
        assert ("t2" in [m.id for m in reg.list()]) == (not removed)
        assert reg.verify() == [] and (filled / "t2").exists() == (not removed)
        assert [p.name for p in filled.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("damage", ["deleted", "zero-length"])
def test_missing_index_is_refused_then_rebuilt(filled: Path, damage: str, capsys, tmp_path: Path) -> None:
    before = snapshot(filled)
    db = filled / "registry.db"
    if damage == "deleted":
        db.unlink()
    else:
        db.write_bytes(b"")
    for args in (
        ["rewards", "list"],
        ["rewards", "verify"],
        ["report", "--table", "pointmass"],
        ["learn-reward", "--env", "pointmass", "--steps", "1280"],
        ["transfer", "--reward", "gt-dense", "--env", "pointmass", "--dist", "train", "--steps", "1280"],
    ):
        code, out, err = cli(capsys, "--registry", str(filled), *args)
        line = one_line(err)
        assert code == 2 and "rewards reindex" in line and "3 artefact folder" in line, (args, err)
        assert out == ""
    assert not db.exists() or db.stat().st_size == 0  # nothing started a new, empty index
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "reindex")
    assert code == 0 and "indexed 3 artefacts" in err, err
    assert_intact(filled, before)
    with Registry(filled) as reg:  # ids never go back
        assert reg.register("transfer", env="pointmass", method="ppo", config={}, seed=5).id == "t3"


def test_reindex_skips_damaged_folders_and_keeps_the_old_index(filled: Path, capsys) -> None:
    (filled / "t1" / "policy.pt").write_bytes(b"rot")
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "reindex")
    assert code == 1 and "t1: not indexed: file policy.pt is damaged" in err, err
    assert (filled / "t1").is_dir()  # reported, never deleted
    assert list(filled.glob("registry.db.before-reindex-*"))
    with Registry(filled) as reg:
        assert [m.id for m in reg.list()] == ["r1", "t2"]


def _corrupt_page(db: Path) -> None:
    data = bytearray(db.read_bytes())
    page = 4096 if len(data) > 8192 else 1024
    data[page + 8 : page + 400] = os.urandom(392)  # the second page: the schema's tables live past it
    db.write_bytes(bytes(data))


#: a learn-reward that would train (1 outer iteration) if its registry let it start
TINY_LEARN = ("learn-reward", "--env", "pointmass", "--steps", "1280", "--demos", str(ROOT / "demos" / "pointmass.h5"))


def test_corrupt_index_fails_before_training(filled: Path, capsys) -> None:
    before = snapshot(filled)
    db = filled / "registry.db"
    _corrupt_page(db)
    code, _, err = cli(capsys, "--registry", str(filled), *TINY_LEARN)
    line = one_line(err)
    assert code == 2 and str(filled) in line and "reindex" in line, err
    assert not list((filled / "checkpoints").glob("*/*/latest.pt"))  # no training happened
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "reindex")
    assert code == 0, err
    assert_intact(filled, before)


def test_immutable_index_fails_before_training(filled: Path, capsys) -> None:
    db = filled / "registry.db"
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(db)], capture_output=True).returncode:
        pytest.skip("chattr +i is not permitted here")
    try:
        code, _, err = cli(capsys, "--registry", str(filled), *TINY_LEARN)
    finally:
        subprocess.run(["chattr", "-i", str(db)], check=True)
    line = one_line(err)
    assert code == 2 and "writable" in line and str(filled) in line, err


def test_sqlite_errors_are_one_line(filled: Path) -> None:
    _corrupt_page(filled / "registry.db")
    with pytest.raises(BcirlError, match=r"registry .*reg: index .* failed \(.*\); .*") as info:
        with Registry(filled) as reg:
            reg.list()
            reg.preflight()
    assert "\n" not in str(info.value)


def test_verify_never_says_to_delete_a_valid_artefact(filled: Path, capsys) -> None:
    with Registry(filled) as reg:  # an artefact whose row is gone but whose folder is complete
        reg.db.execute("DELETE FROM artefacts WHERE id = 't2'")
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "verify")
    assert "delete" not in err and "adopts it" in err, err
    code, _, err = cli(capsys, "--registry", str(filled), "rewards", "verify", "--clean")
    with Registry(filled) as reg:
        assert [m.id for m in reg.list()] == ["r1", "t1", "t2"] and reg.verify() == []


def test_list_points_at_an_unindexed_artefact(filled: Path, capsys) -> None:
    kill_at("register-renamed", REGISTER, filled)
    code, out, err = cli(capsys, "--registry", str(filled), "rewards", "list", "--json")
    assert code == 0 and "t3" not in out and "t3 have no index row" in one_line(err)

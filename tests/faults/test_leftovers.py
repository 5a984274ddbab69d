"""Cases 8 and 9 of the fault trial (issue 28): ``verify`` reports every leftover a kill leaves
(a checkpoint folder without a snapshot, a killed reindex's half-built index) with what
``--clean`` does, and ``reindex`` never re-indexes a meta.json the old index knew otherwise."""

from __future__ import annotations

import json
import os
from pathlib import Path

from cli_helpers import cli, tiny_registry
from fault_helpers import snapshot

from bcirl_cli.registry.checkpoints import RunCheckpoints
from bcirl_cli.registry.core import Registry


def test_verify_reports_and_cleans_stale_leftovers(tmp_path: Path, capsys) -> None:
    root = tiny_registry(tmp_path / "reg")
    before = snapshot(root)
    dead, _ = RunCheckpoints.open(root / "checkpoints", "pointmass-key", resume=False)
    # its run was SIGKILLed before its first checkpoint: a folder holding only its (free) lock
    # (a run that ends any other way removes such a folder itself: RunCheckpoints.release)
    assert dead._fd is not None
    os.close(dead._fd)
    dead._fd = None
    live, _ = RunCheckpoints.open(root / "checkpoints", "pointmass-key", resume=False)  # alive: left alone
    for name in (".registry.db.reindex-0123abcd", ".registry.db.reindex-0123abcd-journal"):
        (root / name).write_bytes(b"half an index")
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify")
    assert code == 0 and err.count("interrupted `rewards reindex`") == 2, err
    assert err.count("no snapshot") == 1 and dead.folder.name in err and live.folder.name not in err, err
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify", "--clean")
    assert code == 0 and err.count("deleted") == 3, err
    assert not dead.folder.exists() and live.folder.exists() and not list(root.glob(".registry.db.reindex-*"))
    live.finish()
    with Registry(root) as reg:
        assert reg.verify() == []
    assert snapshot(root) == before


def test_reindex_drops_a_killed_reindexs_temporary_index(tmp_path: Path, capsys) -> None:
    root = tiny_registry(tmp_path / "reg")
    (root / ".registry.db.reindex-feed").write_bytes(b"half an index")
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "reindex")
    assert code == 0 and not list(root.glob(".registry.db.reindex-*")), err


def test_reindex_refuses_a_meta_the_old_index_knew_otherwise(tmp_path: Path, capsys) -> None:
    root = tiny_registry(tmp_path / "reg")
    meta_path = root / "t1" / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["metrics"] = {"distance": 0.0}  # still a valid meta.json, its files' hashes intact
    meta_path.write_text(json.dumps(meta, indent=2) + "\n")
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "verify")
    assert code == 1 and "t1" in err, err  # the index flags it
    code, _, err = cli(capsys, "--registry", str(root), "rewards", "reindex")
    assert code == 1 and "t1: not indexed" in err and "old index" in err, err
    assert (root / "t1").is_dir()  # reported, never deleted
    for args in (["verify"], ["verify", "--clean"]):  # still reported; never adopted, never deleted
        code, _, err = cli(capsys, "--registry", str(root), "rewards", *args)
        assert code == 1 and "t1" in err and "never adopted" in err, err
    assert (root / "t1" / "policy.pt").is_file()
    with Registry(root) as reg:
        assert [m.id for m in reg.list()] == ["r1", "t2"]

"""The artefact registry: round trips, torch.export, concurrency, damage detection, removal."""

from __future__ import annotations

import fcntl
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import pytest
import torch

from bcirl_cli.errors import BcirlError
from bcirl_cli.presets import preset
from bcirl_cli.registry.artefacts import ArtefactMeta, config_hash
from bcirl_cli.registry.core import Registry
from bcirl_cli.rl.nets import RewardNet, RewardSpec


def make_net(obs_dim: int = 2, seed: int = 0, **kw) -> RewardNet:
    torch.manual_seed(seed)
    return RewardNet(RewardSpec(obs_dim=obs_dim, **kw))


def add_reward(reg: Registry, net: RewardNet | None = None, **kw) -> ArtefactMeta:
    args = dict(env="pointmass", method="bcirl", config=preset("pointmass", "bcirl"), seed=0)
    return reg.register("reward", reward=net or make_net(), **{**args, **kw})


def add_transfer(reg: Registry, parent: str | None, **kw) -> ArtefactMeta:
    args = dict(env="pointmass", method="ppo", config=preset("pointmass", "transfer"), seed=1, parent=parent)
    return reg.register("transfer", **{**args, **kw})


@pytest.fixture
def reg(tmp_path: Path) -> Registry:
    with Registry(tmp_path / "reg") as r:
        yield r


def visible(reg: Registry) -> list[str]:
    return sorted(p.name for p in reg.root.iterdir() if p.name != "registry.db")


def test_reward_round_trip(reg: Registry, tmp_path: Path) -> None:
    net = make_net(obs_dim=3, hidden=(16, 8), clamp=2.0, seed=4)
    ckpt = tmp_path / "ckpt.bin"
    ckpt.write_bytes(b"checkpoint")
    cfg = preset("pointmass", "bcirl")
    meta = add_reward(
        reg,
        net,
        metrics={"train": 0.25, "test": float("nan"), "n": torch.tensor(3.0)},
        curve=[{"step": 1280, "distance": 0.9}],
        demos=ckpt,
        files={"policy.pt": b"abc", "ckpt/last.bin": ckpt, "curve.csv": lambda p: p.write_text("step\n1\n")},
    )
    assert meta.id == "r1" and meta.kind == "reward"
    assert meta.config_hash == config_hash(cfg) and meta.config == cfg.model_dump(mode="json")
    assert meta.metrics == {"train": 0.25, "test": None, "n": 3.0}
    assert meta.created_at.endswith("+00:00") and meta.package_version
    assert meta.demos_sha256 is not None and len(meta.demos_sha256) == 64
    assert set(meta.files) == {
        "reward.safetensors",
        "spec.json",
        "reward.pt2",
        "policy.pt",
        "ckpt/last.bin",
        "curve.csv",
    }
    assert reg.get("r1") == meta
    assert json.loads((reg.root / "r1" / "meta.json").read_text())["id"] == "r1"
    assert reg.path("r1", "policy.pt").read_bytes() == b"abc"
    assert reg.path("r1", "ckpt/last.bin").read_bytes() == b"checkpoint"
    assert reg.path("r1", "curve.csv").read_text() == "step\n1\n"

    loaded = reg.load_reward("r1")
    assert loaded.spec == net.spec
    x = torch.randn(50, 3) * 3
    assert torch.equal(loaded(x), net(x))
    assert loaded(x).abs().max() <= 2.0
    assert reg.verify() == []
    assert visible(reg) == ["r1"]  # no temporary folder left behind


def test_pt2_loads_with_plain_torch(reg: Registry, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    net = make_net(obs_dim=2, hidden=(32, 32), seed=1)
    add_reward(reg, net)
    pt2 = reg.export("r1", tmp_path / "reward.pt2")
    # Loading must not need this package: make every bcirl_cli module unimportable meanwhile.
    for name in [n for n in sys.modules if n == "bcirl_cli" or n.startswith("bcirl_cli.")]:
        monkeypatch.setitem(sys.modules, name, None)
    m = torch.export.load(str(pt2)).module()
    monkeypatch.undo()
    for n in (1, 2, 7, 1000):
        x = torch.randn(n, 2)
        y = m(x)
        assert y.shape == (n,) and y.dtype == torch.float32
        assert torch.allclose(y, net(x).detach(), atol=1e-6)
    assert pt2.read_bytes() == reg.path("r1", "reward.pt2").read_bytes()


def _register_many(root: str, worker: int, start, n_transfers: int, results) -> None:
    with Registry(Path(root)) as reg:
        start.wait(timeout=120)  # all workers register at the same moment
        ids = [
            reg.register(
                "policy",
                env="pointmass",
                method="bc",
                config={"w": worker},
                seed=worker,
                files={"policy.pt": bytes([worker]) * 5000},
            ).id
        ]
        for i in range(n_transfers):
            payload = bytes([worker]) * (1000 * (i + 1))
            ids.append(add_transfer(reg, "r1", seed=100 * worker + i, files={"policy.pt": payload}).id)
    results.put(ids)


def test_concurrent_registration(tmp_path: Path) -> None:
    root = tmp_path / "reg"
    with Registry(root) as reg:
        add_reward(reg)
    ctx = mp.get_context("spawn")  # not fork: torch in a forked child can deadlock
    workers, n_transfers = 2, 6
    start, queue = ctx.Barrier(workers), ctx.Queue()
    procs = [ctx.Process(target=_register_many, args=(str(root), w, start, n_transfers, queue)) for w in range(workers)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=180) for _ in procs]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    ids = [i for r in results for i in r]
    assert len(set(ids)) == len(ids) == workers * (1 + n_transfers)
    assert sorted(r[0] for r in results) == [f"p{k}" for k in range(1, workers + 1)]
    assert sorted(int(i[1:]) for i in ids if i[0] == "t") == list(range(1, workers * n_transfers + 1))
    with Registry(root) as reg:
        assert reg.verify() == []
        assert reg.children("r1") == [f"t{k}" for k in range(1, workers * n_transfers + 1)]
        for r in results:  # every worker's files arrived intact under its own ids
            w = reg.get(r[0]).seed
            assert reg.path(r[0], "policy.pt").read_bytes() == bytes([w]) * 5000
            for i, t in enumerate(r[1:]):
                assert reg.get(t).seed == 100 * w + i
                assert reg.path(t, "policy.pt").read_bytes() == bytes([w]) * (1000 * (i + 1))


def _register_then_hang(root: str, ready) -> None:
    def slow_writer(path: Path) -> None:
        path.write_bytes(b"half a checkpoint")
        ready.set()
        time.sleep(60)  # killed here, mid-write

    with Registry(Path(root)) as reg:
        reg.register("policy", env="pointmass", method="bc", config={}, files={"ckpt.pt": slow_writer})


def test_crash_mid_write_leaves_nothing_visible(tmp_path: Path) -> None:
    root = tmp_path / "reg"
    Registry(root).close()
    ctx = mp.get_context("spawn")
    ready = ctx.Event()
    proc = ctx.Process(target=_register_then_hang, args=(str(root), ready))
    proc.start()
    assert ready.wait(timeout=60)
    proc.kill()  # SIGKILL: no cleanup runs
    proc.join(timeout=30)
    leftovers = [p.name for p in root.iterdir() if p.name != "registry.db"]
    assert len(leftovers) == 1 and leftovers[0].startswith(".tmp-")
    with Registry(root) as reg:
        # its owner is dead (the flock it held is gone): reported at once, however young
        assert reg.list() == [] and [p.severity for p in reg.verify()] == ["warning"]
        reg.verify(clean=True)
        assert visible(reg) == []
        assert reg.register("policy", env="pointmass", method="bc", config={}).id == "p1"
        assert reg.verify() == []


def test_damaged_file_is_reported_and_refused(reg: Registry) -> None:
    add_reward(reg)
    f = reg.root / "r1" / "reward.safetensors"
    data = bytearray(f.read_bytes())
    data[-1] ^= 0xFF
    f.write_bytes(bytes(data))
    problems = reg.verify()
    assert [(p.severity, p.id, p.file) for p in problems] == [("error", "r1", "reward.safetensors")]
    with pytest.raises(BcirlError, match=r"r1: file reward\.safetensors is damaged"):
        reg.load_reward("r1")
    with pytest.raises(BcirlError, match="reward.safetensors is damaged"):
        reg.export("r1", reg.root.parent / "out")
    assert not (reg.root.parent / "out").exists()


def test_damaged_or_missing_meta(reg: Registry) -> None:
    add_reward(reg)
    add_transfer(reg, "r1")
    meta = reg.root / "t1" / "meta.json"
    meta.write_text(meta.read_text().replace('"ppo"', '"gail"'))
    with pytest.raises(BcirlError, match=r"t1: meta\.json is damaged"):
        reg.get("t1")
    meta.unlink()
    with pytest.raises(BcirlError, match=r"t1: meta\.json is missing"):
        reg.get("t1")
    metas, problems = reg.scan()
    assert [m.id for m in metas] == ["r1"] and [p.id for p in problems] == ["t1"]
    assert [m.id for m in reg.list()] == ["r1"]


def test_missing_folder_and_unknown_ids(reg: Registry) -> None:
    add_reward(reg)
    with pytest.raises(BcirlError, match="no artefact r9 in registry"):
        reg.get("r9")
    with pytest.raises(BcirlError, match="'bogus' is not an artefact id"):
        reg.load_reward("bogus")
    with pytest.raises(BcirlError, match="has no file 'nope.pt'"):
        reg.path("r1", "nope.pt")
    os.rename(reg.root / "r1", reg.root / "elsewhere")
    with pytest.raises(BcirlError, match=r"artefact r1: folder .*r1 is missing"):
        reg.load_reward("r1")
    assert any(p.id == "r1" and "missing" in p.message for p in reg.verify())


def test_folder_without_row_and_stale_tmp(reg: Registry) -> None:
    (reg.root / "r1").mkdir()  # not an artefact: no meta.json
    (reg.root / "r1" / "x").write_text("junk")
    stale = reg.root / ".tmp-deadbeef"  # no live owner holds its flock
    stale.mkdir()
    fresh = reg.root / ".tmp-inprogress"
    fresh.mkdir()
    owner = os.open(fresh, os.O_RDONLY)  # as a registration in progress does
    fcntl.flock(owner, fcntl.LOCK_EX)
    problems = reg.verify()
    assert {(p.severity, p.id, p.file) for p in problems} == {
        ("warning", "r1", None),
        ("warning", None, ".tmp-deadbeef"),
    }
    assert "not a complete artefact" in next(p.message for p in problems if p.id == "r1")
    assert add_reward(reg).id == "r2"  # the orphan's id is never reused
    reg.verify(clean=True)
    assert not stale.exists() and fresh.exists() and not (reg.root / "r1").exists()
    os.close(owner)


def test_remove_refuses_parents_and_is_clean(reg: Registry) -> None:
    add_reward(reg)
    add_transfer(reg, "r1")
    add_transfer(reg, "r1")
    with pytest.raises(BcirlError, match="r1 has children t1, t2"):
        reg.remove("r1")
    assert reg.load_reward("r1") is not None and reg.verify() == []
    assert reg.remove("t1") == []
    with pytest.raises(BcirlError, match="no artefact t1"):
        reg.get("t1")
    assert reg.remove("r1", force=True) == ["t2"]
    assert visible(reg) == ["t2"]
    assert reg.lineage("t2") == ["t2", "r1"]
    assert [p.severity for p in reg.verify()] == ["warning"]  # t2's parent is gone
    assert add_reward(reg).id == "r2" and add_transfer(reg, None).id == "t3"  # ids never reused


def test_bad_input_never_damages(reg: Registry, monkeypatch: pytest.MonkeyPatch) -> None:
    add_reward(reg)
    before = (visible(reg), reg.verify())

    def broken_writer(path: Path) -> None:
        path.write_bytes(b"half")
        raise RuntimeError("disk on fire")

    bad = [
        (dict(parent="r42"), BcirlError, "parent r42 is not in the registry"),
        (dict(parent="../etc"), BcirlError, "not an artefact id"),
        (dict(files={"../evil": b"x"}), BcirlError, "invalid artefact file name"),
        (dict(files={"meta.json": b"x"}), BcirlError, "invalid artefact file name"),
        (dict(files={"ok.bin": 3}), BcirlError, "expected bytes"),
        (dict(files={"ok.bin": broken_writer}), RuntimeError, "disk on fire"),
        (dict(metrics={"x": "high"}), BcirlError, "metric 'x' is not a number"),
        (dict(config={"f": object()}), BcirlError, "config is not JSON"),
        (dict(env=""), BcirlError, "invalid transfer metadata"),
        (dict(demos="/no/such/demos.h5"), BcirlError, "does not exist"),
    ]
    for kw, exc, msg in bad:
        with pytest.raises(exc, match=msg):
            add_transfer(reg, **{"parent": "r1", **kw})
    with pytest.raises(BcirlError, match="cannot hold a reward"):
        reg.register("policy", env="pointmass", method="bc", config={}, reward=make_net())
    with pytest.raises(BcirlError, match="needs reward="):
        reg.register("reward", env="pointmass", method="bc", config={})
    with pytest.raises(BcirlError, match="unknown artefact kind"):
        reg.register("model", env="pointmass", method="bc", config={})  # type: ignore[arg-type]

    # a failure after the folder was renamed into place (before the commit) is rolled back too
    monkeypatch.setattr("bcirl_cli.registry.core.index_row", lambda *a: (_ for _ in ()).throw(RuntimeError("crash")))
    with pytest.raises(RuntimeError, match="crash"):
        add_transfer(reg, "r1")
    monkeypatch.undo()
    assert (visible(reg), reg.verify()) == before
    assert add_transfer(reg, "r1").id == "t1"


def test_find_export_and_bad_index(reg: Registry, tmp_path: Path) -> None:
    add_reward(reg, seed=0)
    add_reward(reg, seed=1)
    add_reward(reg, seed=0, config={"other": True})
    add_transfer(reg, "r2")
    cfg = preset("pointmass", "bcirl")
    assert [m.id for m in reg.find("reward", env="pointmass", method="bcirl", config=cfg)] == ["r1", "r2"]
    assert [m.id for m in reg.find("reward", config_hash=config_hash(cfg), seed=1)] == ["r2"]
    assert [m.id for m in reg.list(kind="transfer")] == ["t1"] and reg.list(env="fetch") == []

    dest = reg.export("r2", tmp_path)
    assert dest == tmp_path / "r2" and (dest / "meta.json").is_file()
    assert {p.name for p in dest.iterdir()} == {"meta.json", *reg.get("r2").files}
    with pytest.raises(BcirlError, match="already exists"):
        reg.export("r2", tmp_path)
    with pytest.raises(BcirlError, match="only rewards have a reward.pt2"):
        reg.export("t1", tmp_path / "t.pt2")

    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "registry.db").write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(BcirlError, match="file is not a database.*rewards reindex"):
        Registry(tmp_path / "broken")
    with pytest.raises(BcirlError, match="no registry at"):
        Registry(tmp_path / "nowhere", create=False)
    assert not (tmp_path / "nowhere").exists()


def test_reward_with_an_input_map_round_trips_and_exports(reg: Registry, tmp_path: Path) -> None:
    """A Fetch reward that sees goal - ee: the map is stored in spec.json and is part of reward.pt2."""
    net = make_net(obs_dim=16, inputs="fetch-relative", seed=2)
    add_reward(reg, net, env="fetch", config=preset("fetch", "bcirl"))
    x = torch.randn(40, 16)
    loaded = reg.load_reward("r1")
    assert loaded.spec.inputs == "fetch-relative" and torch.equal(loaded(x), net(x))
    m = torch.export.load(str(reg.export("r1", tmp_path / "reward.pt2"))).module()
    assert torch.allclose(m(x), net(x).detach(), atol=1e-6)
    spec = json.loads(reg.path("r1", "spec.json").read_text())
    reg.path("r1", "spec.json").write_text(json.dumps({**spec, "inputs": "polar"}))
    with pytest.raises(BcirlError, match="r1: file spec.json"):
        reg.load_reward("r1")


def test_every_file_of_an_artefact_has_the_same_permissions(reg: Registry) -> None:
    """Files follow the umask alike: a reward's weights are as readable as its meta.json."""
    import os

    old = os.umask(0o022)
    try:
        meta = add_reward(reg, files={"policy.pt": b"x"})
    finally:
        os.umask(old)
    modes = {p.name: p.stat().st_mode & 0o777 for p in (reg.root / meta.id).iterdir()}
    assert "reward.safetensors" in modes and set(modes.values()) == {0o644}, modes

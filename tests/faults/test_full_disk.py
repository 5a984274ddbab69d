"""Case 7 of the fault trial: a full disk (a real one: a small tmpfs, root only). A run that the
disk cannot hold refuses before training, saying how much it needs; a disk that fills during a
run (the preflight's estimate set aside) stops it with one line naming the file; either way the
registry keeps what it held and `rewards verify` stays clean."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import bcirl_here, tiny_registry
from fault_helpers import LEARN, fill, small_disk, snapshot
from run_helpers import run_learn

import bcirl_cli.runs.learn as learn
from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.checkpoints import RunCheckpoints
from bcirl_cli.registry.core import Registry

TINY = ["ppo.num_envs=16", "eval_episodes=4"]
SHIPPED = Path(__file__).resolve().parents[2] / "demos" / "pointmass.h5"


@pytest.fixture
def full(tmp_path: Path):
    """A registry of r1, t1, t2 on a 3 MiB tmpfs; the test fills it to what it leaves free."""
    with small_disk(tmp_path / "mnt", "3m") as mnt:
        yield tiny_registry(mnt / "R")


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def _intact(registry: Path, before: dict[str, bytes], capsys) -> None:
    assert snapshot(registry) == before
    (registry.parent / "fill").unlink()  # room for verify's own reading
    verify = bcirl_here(capsys, "rewards", "verify", registry=registry)
    assert verify.returncode == 0 and "0 errors, 0 warnings" in verify.stderr, verify.stderr


@pytest.mark.parametrize("leave", [150_000, 20_000, 0])
def test_a_run_the_disk_cannot_hold_refuses_before_training(full: Path, leave: int, capsys) -> None:
    before = snapshot(full)
    fill(full.parent, leave)
    run = bcirl_here(capsys, *LEARN, registry=full)
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert str(full) in run.stderr and "iteration" not in run.stderr and "Traceback" not in run.stderr
    if leave:
        assert "MB free and this run writes up to about 3.3 MB" in run.stderr
    else:  # not even the index takes its rolled-back write
        assert "database or disk is full" in run.stderr, run.stderr
    _intact(full, before, capsys)


@pytest.mark.parametrize(
    "leave, settings, where",
    [
        (150_000, ["checkpoint_every=1"], "checkpoint "),  # the first checkpoint does not fit
        (20_000, ["checkpoint_every=1000", "checkpoint_seconds=null"], "cannot write the files of a new reward"),
    ],
    ids=["at a checkpoint", "at registration"],
)
def test_a_disk_that_fills_during_a_run_stops_it_in_one_line(
    full: Path, leave: int, settings: list[str], where: str, monkeypatch, capsys
) -> None:
    monkeypatch.setattr(learn, "disk_need", lambda *a, **k: 0)  # as if the estimate were too low
    before = snapshot(full)
    fill(full.parent, leave)
    with Registry(full) as reg, pytest.raises(BcirlError) as info:
        run_learn(reg, env_id="pointmass", method="bcirl", steps=240, overrides=TINY + settings, demos_path=SHIPPED)
    message = str(info.value)
    assert where in message and "No space left on device" in message and "\n" not in message, message
    _intact(full, before, capsys)


@pytest.mark.parametrize("extra", [[], ["population=2"]], ids=["one learner", "a population of 2"])
def test_the_estimate_covers_what_a_run_writes(tmp_path: Path, extra: list[str], monkeypatch) -> None:
    """(No tmpfs needed.) The preflight's figure is at least the artefact plus two checkpoints
    (the one written beside the one it replaces), measured on a real run."""
    from bcirl_cli.runs.checks import disk_need

    sizes: list[int] = []
    write = RunCheckpoints.write
    monkeypatch.setattr(
        RunCheckpoints, "write", lambda self, snap: (write(self, snap), sizes.append(_size(self.folder)))
    )
    with Registry(tmp_path / "R") as reg:
        out = run_learn(
            reg,
            env_id="pointmass",
            method="bcirl",
            steps=240,
            overrides=TINY + ["checkpoint_every=1", *extra],
            demos_path=SHIPPED,
        )
        written = _size(reg.root / out.meta.id) + 2 * max(sizes)
    plan = learn.prepare_learn(
        env_id="pointmass", method="bcirl", steps=240, overrides=TINY + extra, demos_path=SHIPPED
    )
    need = disk_need(plan.cfg, obs_dim=2, act_dim=2)
    assert written <= need < 10 * written + (1 << 20), (written, need)  # covers it, and not wildly

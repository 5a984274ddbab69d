"""``reproduce --stack`` and ``sweep --stack``: the runs that differ only in their seed train side by
side, and the registry holds what the one-by-one serial backend registers, byte for byte."""

from __future__ import annotations

from pathlib import Path

import pytest
from demo_helpers import write_proportional_demos

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.runs.backends import SerialBackend, make_backend
from bcirl_cli.runs.reproduce import reproduce

SCALE = 5e-4  # one BC-IRL iteration and one PPO update per run


def _by_run(root: Path, kind: str) -> dict:
    """Each artefact's files' sha256, config, metrics and curve, by (config hash, seed, parent's run)."""
    with Registry(root) as reg:
        metas = reg.find(kind)
        run_of = {m.id: (m.config_hash, m.seed) for m in reg.find("reward")}
    return {(m.config_hash, m.seed, run_of.get(m.parent)): (m.files, m.config, m.metrics, m.curve) for m in metas}


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory) -> dict:
    base = tmp_path_factory.mktemp("stacking")
    demos = write_proportional_demos(base / "pm.h5")
    events: dict[str, list] = {"serial": [], "stacked": []}
    for name, backend in (("serial", SerialBackend()), ("stacked", SerialBackend(stack=True))):
        with Registry(base / name) as reg:
            reproduce(
                registry=reg,
                methods=["bcirl", "airl"],
                seeds=3,
                steps_scale=SCALE,
                demos_path=demos,
                episodes=10,
                backend=backend,
                progress=events[name].append,
            )
    return {"base": base, "events": events, "demos": demos}


def test_stacked_reproduction_registers_the_serial_runs_byte_for_byte(reproduced) -> None:
    base = reproduced["base"]
    for kind in ("reward", "transfer"):
        serial, stacked = _by_run(base / "serial", kind), _by_run(base / "stacked", kind)
        # BC-IRL and its population column, AIRL and its executed-log-pi column: 4 learners x 3 seeds,
        # each with 2 transfers
        assert serial.keys() == stacked.keys() and len(serial) == (12 if kind == "reward" else 24)
        assert serial == stacked
    with Registry(base / "stacked") as reg:
        bcirl = [m for m in reg.find("reward") if m.method == "bcirl" and "variant" not in m.info]
        alone = [m for m in reg.find("reward") if m.method == "airl" or "variant" in m.info]
        # BC-IRL's three seeds trained as one stack; AIRL has no stacked learner and a population is a
        # stack of its own: one by one
        assert [m.info.get("stacked_with") for m in bcirl] == [[0, 1, 2]] * 3
        assert len(alone) == 9 and all("stacked_with" not in m.info for m in alone)
        # every transfer's three seeds went side by side (the AIRL rewards first, one by one)
        assert all(t.info.get("stacked_with") == [0, 1, 2] for t in reg.find("transfer"))
        assert reg.verify() == []


def test_every_run_is_reported_done_once(reproduced) -> None:
    for events in reproduced["events"].values():
        done = [ev.index for ev in events if ev.event == "done"]
        assert sorted(done) == list(range(36))


def test_a_stacked_rerun_reuses_everything(reproduced) -> None:
    with Registry(reproduced["base"] / "stacked") as reg:
        outcome = reproduce(
            registry=reg,
            methods=["bcirl", "airl"],
            seeds=3,
            steps_scale=SCALE,
            demos_path=reproduced["demos"],
            episodes=10,
            backend=SerialBackend(stack=True),
        )
    assert outcome.created == [] and len(outcome.reused) == 36


def test_stack_is_a_serial_backend_option() -> None:
    with pytest.raises(BcirlError, match="serial backend") as info:
        make_backend("ray", stack=True)
    assert info.value.field == "stack"

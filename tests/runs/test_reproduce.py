"""reproduce: runs what a table needs, and resumes after an interruption by reusing the runs
already registered with the same config."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from demo_helpers import write_proportional_demos
from typer.testing import CliRunner

from bcirl_cli.errors import BcirlError
from bcirl_cli.registry.core import Registry
from bcirl_cli.report.tables import PaperTable, build_table
from bcirl_cli.runs.reproduce import ReproduceEvent, ReproduceOutcome, reproduce


def _table(reg: Registry, out: ReproduceOutcome) -> PaperTable:
    return build_table(
        reg, out.table, methods=out.methods, reward_ids=out.rewards.values(), transfer_ids=out.transfers.values()
    )


SCALE = 5e-4  # 5M env steps -> 2,500: one BC-IRL iteration and one PPO update per run


#: the learner key of BC-IRL's population column (its variant's settings on point mass)
POPULATION = "population=4,population_lifetime=390"


class Interrupt(Exception):
    pass


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory) -> dict:
    """A reproduction interrupted right after its first run, then rerun to the end."""
    torch.set_num_threads(1)
    base = tmp_path_factory.mktemp("reproduce")
    demos = write_proportional_demos(base / "pm.h5")
    root = base / "reg"
    first: list[ReproduceEvent] = []

    def stop_after_first_run(ev: ReproduceEvent) -> None:
        first.append(ev)
        if ev.event == "done":
            raise Interrupt()

    with Registry(root) as reg:
        with pytest.raises(Interrupt):
            reproduce(
                registry=reg,
                methods=["bcirl", "maxent"],
                seeds=1,
                steps_scale=SCALE,
                demos_path=demos,
                progress=stop_after_first_run,
            )
        after_interrupt = {
            "rewards": [m.id for m in reg.find("reward")],
            "transfers": [m.id for m in reg.find("transfer")],
        }
        second: list[ReproduceEvent] = []
        outcome = reproduce(
            registry=reg,
            methods=["bcirl", "maxent"],
            seeds=1,
            steps_scale=SCALE,
            demos_path=demos,
            progress=second.append,
        )
        final = {"rewards": [m.id for m in reg.find("reward")], "transfers": [m.id for m in reg.find("transfer")]}
    return {
        "root": root,
        "demos": demos,
        "first": first,
        "second": second,
        "after_interrupt": after_interrupt,
        "outcome": outcome,
        "final": final,
    }


def test_interrupt_leaves_the_finished_run_registered(interrupted):
    done = [e for e in interrupted["first"] if e.event == "done"]
    assert len(done) == 1 and done[0].artefact_id == "r1" and not done[0].reused
    assert done[0].run.kind == "reward" and done[0].run.method == "bcirl"
    assert interrupted["after_interrupt"] == {"rewards": ["r1"], "transfers": []}


def test_rerun_reuses_the_first_run_and_does_the_rest(interrupted):
    out = interrupted["outcome"]
    done = [e for e in interrupted["second"] if e.event == "done"]
    # BC-IRL's preset, then its population variant (its own column), then MaxEnt: each with 2 transfers
    assert [(e.artefact_id, e.reused) for e in done] == [
        ("r1", True),
        ("t1", False),
        ("t2", False),
        ("r2", False),
        ("t3", False),
        ("t4", False),
        ("r3", False),
        ("t5", False),
        ("t6", False),
    ]
    assert interrupted["final"] == {
        "rewards": ["r1", "r2", "r3"],
        "transfers": ["t1", "t2", "t3", "t4", "t5", "t6"],
    }  # no duplicate
    assert out.reused == ["r1"] and out.created == ["t1", "t2", "r2", "t3", "t4", "r3", "t5", "t6"]
    assert out.rewards == {("bcirl", 0): "r1", ("bcirl", 0, POPULATION): "r2", ("maxent", 0): "r3"}
    rt = ("reward", "torch")  # every point-mass transfer: a new policy on the frozen reward, torch physics
    assert out.transfers == {
        ("bcirl", 0, "train", *rt): "t1",
        ("bcirl", 0, "test", *rt): "t2",
        ("bcirl", 0, "train", *rt, POPULATION): "t3",
        ("bcirl", 0, "test", *rt, POPULATION): "t4",
        ("maxent", 0, "train", *rt): "t5",
        ("maxent", 0, "test", *rt): "t6",
    }
    # progress: overall steps rise to the total, every env step counted (the population's 4 learners
    # take 4 x 1280 in their one iteration; MaxEnt's reward learning takes none)
    steps = [e.steps_done for e in interrupted["second"] if e.event in ("progress", "done")]
    assert steps == sorted(steps) and steps[-1] == done[-1].steps_total == 1280 * 7 + 4 * 1280


def test_the_table_is_built_from_the_runs(interrupted):
    with Registry(interrupted["root"]) as reg:
        t = _table(reg, interrupted["outcome"])
        r1, t1, t2 = reg.get("r1"), reg.get("t1"), reg.get("t2")
    assert t.methods == ["bcirl", "bcirl/population", "maxent"]
    assert t.cell("Train", "bcirl").values == [r1.metrics["train_distance"]]
    assert t.cell("Eval (Train)", "bcirl").ids == ["t1"] and t1.config["dist"] == "train" and t1.parent == "r1"
    assert t.cell("Eval (Test)", "bcirl").values == [t2.metrics["distance"]] and t2.config["dist"] == "test"
    assert r1.config["total_steps"] == 2500 and t1.config["train"]["total_steps"] == 2500
    assert t.cell("Train", "maxent").n == 0  # exact MaxEnt trains no policy: the paper's NA
    assert t.cell("Eval (Train)", "maxent").ids == ["t5"] and t.cell("Eval (Test)", "maxent").ids == ["t6"]
    assert t.cell("Train", "bcirl/population").ids == ["r2"] and t.cell("Eval (Test)", "bcirl/population").ids == ["t4"]


def test_a_third_run_reuses_everything(interrupted):
    with Registry(interrupted["root"]) as reg:
        out = reproduce(registry=reg, methods=["bcirl"], seeds=1, steps_scale=SCALE, demos_path=interrupted["demos"])
        assert out.created == [] and out.reused == ["r1", "t1", "t2", "r2", "t3", "t4"]
        assert len(reg.find("reward")) == 3 and len(reg.find("transfer")) == 6  # both BC-IRL columns, maxent


def test_a_different_budget_is_a_different_run(interrupted):
    events: list[ReproduceEvent] = []

    def stop_at_first_start(ev: ReproduceEvent) -> None:
        events.append(ev)
        if ev.event == "start":
            raise Interrupt()

    with Registry(interrupted["root"]) as reg:
        with pytest.raises(Interrupt):
            reproduce(
                registry=reg,
                methods=["bcirl"],
                seeds=1,
                steps_scale=2 * SCALE,
                demos_path=interrupted["demos"],
                progress=stop_at_first_start,
            )
    assert [e.event for e in events] == ["start"] and events[0].run.kind == "reward"


def test_cli_reproduce_prints_the_table(interrupted):
    from bcirl_cli.cli.app import app

    res = CliRunner().invoke(
        app,
        [
            "--registry",
            str(interrupted["root"]),
            "reproduce",
            "--methods",
            "bcirl,maxent",
            "--seeds",
            "1",
            "--steps-scale",
            str(SCALE),
            "--demos",
            str(interrupted["demos"]),
            "--format",
            "markdown",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "| Train | " in res.stdout and "| NA (paper NA)" in res.stdout
    with Registry(interrupted["root"]) as reg:
        train = reg.get("r1").metrics["train_distance"]
    assert f"{train:.3f} (n=1; paper 0.03)" in res.stdout


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"table": "fetch"}, "unknown table"),
        ({"seeds": 0}, "^seeds: must be at least 1"),
        ({"steps_scale": 0.0}, r"^steps_scale: must be a number in \(0, 1000\]"),
        ({"methods": ["bcril"]}, "unknown method"),
        ({"methods": ["bc"]}, "unknown method"),  # a policy, no reward: not a column of these tables
    ],
)
def test_bad_arguments(tmp_path, kwargs, needle):
    with Registry(tmp_path / "reg") as reg:
        with pytest.raises(BcirlError, match=needle):
            reproduce(registry=reg, **kwargs)


FETCH_DEMOS = Path(__file__).resolve().parents[2] / "demos" / "fetch.h5"


def test_reach_table_runs_the_policy_columns_and_reuses_them(tmp_path):
    """BC and GAIL fill only (Policy) columns: one learning run each and a zero-shot transfer per
    test distribution (the Train cell is the learning run's own); a rerun makes nothing new."""
    torch.set_num_threads(1)
    with Registry(tmp_path / "reg") as reg:
        out = reproduce(
            registry=reg, table="reach", methods=["bc", "gail"], seeds=1, steps_scale=1e-3, demos_path=FETCH_DEMOS
        )
        assert sorted(out.rewards) == [("bc", 0), ("gail", 0)]
        assert out.rewards[("bc", 0)].startswith("p") and out.rewards[("gail", 0)].startswith("r")
        modes = {(k[0], k[3], k[4]) for k in out.transfers}
        assert modes == {("bc", "policy", "torch"), ("gail", "policy", "torch")} and len(out.transfers) == 12
        t = _table(reg, out)
        assert t.methods == ["bc-policy", "gail-policy"]
        assert all(t.cell(row, col).n == 1 for row in t.rows for col in t.methods)
        assert t.cell("Train", "bc-policy").ids == [out.rewards[("bc", 0)]]
        again = reproduce(
            registry=reg, table="reach", methods=["bc", "gail"], seeds=1, steps_scale=1e-3, demos_path=FETCH_DEMOS
        )
        assert again.created == [] and len(again.reused) == 14
    with Registry(tmp_path / "reg2") as reg, pytest.raises(BcirlError, match="unknown method.*choose from airl, bc"):
        reproduce(registry=reg, table="reach", methods=["gcl"])

"""The outer loop every method runs (``rl/loop.py``): its curve points, the probe's, the final
evaluation, progress reports and snapshots, on a loop whose step and evaluation are counters."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import torch

from bcirl_cli.rl.loop import run_loop
from bcirl_cli.rl.resume import Checkpoint
from bcirl_cli.rl.seeds import Seeds


@dataclass
class Ev:
    mean: float
    success_rate: float


class Probe:
    def __init__(self, every: int) -> None:
        self.every, self.runs = every, 0

    def due(self, it: int) -> bool:
        return (it + 1) % self.every == 0

    def run(self) -> Ev:
        self.runs += 1
        return Ev(mean=-self.runs, success_rate=0.5)


def _loop(
    iterations: int,
    *,
    eval_every: int,
    probe: Probe | None = None,
    checkpoint: Checkpoint | None = None,
    log: list | None = None,
):
    seen = [] if log is None else log
    counter = torch.zeros(())  # a part whose state a snapshot holds

    def step(it: int) -> dict[str, float]:
        seen.append(it)
        counter.add_(1)
        return {"loss": float(it)}

    def evaluate(seed: int) -> Ev:
        return Ev(mean=float(counter), success_rate=seed / 100_000)

    progress: list[tuple] = []
    result = run_loop(
        iterations=iterations,
        step=step,
        parts={"generator": torch.Generator().manual_seed(0)},
        seeds=Seeds(0),
        eval_every=eval_every,
        evaluate=evaluate,
        steps_per_iteration=10,
        curve_stats=("loss",),
        progress=lambda *a: progress.append(a),
        checkpoint=checkpoint,
        probe=probe,
    )
    return result, progress


def test_curve_points_every_eval_every_iterations_and_after_the_last() -> None:
    result, progress = _loop(7, eval_every=3)
    assert [p["step"] for p in result.curve] == [30, 60, 70]
    assert [p["distance"] for p in result.curve] == [3.0, 6.0, 7.0] and [p["loss"] for p in result.curve] == [2, 5, 6]
    assert result.curve[0]["success"] == Seeds(0).curve_eval / 100_000  # evaluated on the curve's own starts
    assert result.final.success_rate == Seeds(0).final_eval / 100_000 and result.steps == 70
    assert [p[:3] for p in progress] == [(i, 7, 10 * (i + 1)) for i in range(7)]


def test_probe_points_sit_beside_evaluations_or_alone() -> None:
    probe = Probe(every=2)
    result, _ = _loop(5, eval_every=3, probe=probe)
    assert probe.runs == 2
    assert [(p["step"], "distance" in p, p.get("probe_distance")) for p in result.curve] == [
        (20, False, -1),
        (30, True, None),
        (40, False, -2),
        (50, True, None),
    ]
    assert all(p["probe_success"] == 0.5 for p in result.curve if "probe_distance" in p)


def test_a_loop_resumed_from_its_snapshot_runs_only_the_iterations_left() -> None:
    snaps: list[dict] = []
    _loop(6, eval_every=2, checkpoint=Checkpoint(every=4, sink=snaps.append))
    assert [s["iteration"] for s in snaps] == [4]  # none after the last iteration: the run registers then
    seen: list[int] = []
    ck = Checkpoint(every=4, state=snaps[0])
    result, _ = _loop(6, eval_every=2, checkpoint=ck, log=seen)
    assert seen == [4, 5] and ck.resumed_from == 4
    assert [p["step"] for p in result.curve] == [20, 40, 60] and result.steps == 60


def test_a_snapshot_of_another_loop_is_refused() -> None:
    snaps: list[dict] = []
    _loop(3, eval_every=1, checkpoint=Checkpoint(every=1, sink=snaps.append))
    other = {**snaps[0], "counters": {"updates": 1}}
    with pytest.raises(ValueError, match="does not hold this loop's state"):
        _loop(3, eval_every=1, checkpoint=Checkpoint(every=1, state=other))


def test_a_stack_of_seeds_takes_one_curve_each_and_one_probe_each() -> None:
    seeds = [Seeds(0), Seeds(1)]

    def evaluate(seed: list[int]) -> list[Ev]:
        return [Ev(mean=float(s), success_rate=0.0) for s in seed]

    result = run_loop(
        iterations=2,
        step=lambda it: {"loss": [1.0, 2.0]},
        parts={},
        seeds=seeds,
        eval_every=1,
        evaluate=evaluate,
        curve_stats=("loss",),
    )
    assert [[p["loss"] for p in c] for c in result.curves] == [[1.0, 1.0], [2.0, 2.0]]
    assert [c[0]["distance"] for c in result.curves] == [s.curve_eval for s in seeds]

    class StackProbe:  # one probe per member, as rl.probe.StackProbe
        def __init__(self) -> None:
            self.members = [Probe(every=2), Probe(every=2)]

        def due(self, it: int) -> bool:
            return self.members[0].due(it)

        def run(self) -> list[Ev]:
            return [Ev(mean=10.0 * (i + 1) + m.run().mean, success_rate=0.5) for i, m in enumerate(self.members)]

    probed = run_loop(
        iterations=4, step=lambda it: {}, parts={}, seeds=seeds, eval_every=4, evaluate=evaluate, probe=StackProbe()
    )
    assert [[p.get("probe_distance") for p in c] for c in probed.curves] == [[9.0, 8.0], [19.0, 18.0]]
    assert [[p["step"] for p in c] for c in probed.curves] == [[2, 4], [2, 4]]

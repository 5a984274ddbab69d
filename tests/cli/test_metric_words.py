"""Printed metrics a newcomer can check: counts as integers, and a line per metric saying what it
measures and the env's success threshold (``cli.metrics``)."""

from __future__ import annotations

from bcirl_cli.cli.common import metrics_table
from bcirl_cli.cli.metrics import explanations, value_text
from bcirl_cli.cli.plain import table_lines


def test_counts_print_as_integers_and_measures_to_four_decimals() -> None:
    assert value_text("episodes", 100.0) == "100"
    assert value_text("env_steps", 100000.0) == "100,000"
    assert value_text("train_success", 0.0) == "0.0000" and value_text("distance", 0.01234) == "0.0123"
    assert value_text("loss", None) == "-"
    lines = table_lines(metrics_table("registered t1", {"id": "t1", "episodes": 100.0, "env_steps": 100000.0}))
    assert "| episodes | 100 |" in lines and "| env_steps | 100,000 |" in lines


def test_each_metric_gets_a_line_with_its_env_s_threshold() -> None:
    learn = {"train_distance": 0.01, "train_distance_se": 0.0, "train_success": 0.0, "bc_loss": 0.1}
    lines = explanations("trifinger", learn, episodes=100)
    assert [ln.split(":")[0] for ln in lines] == list(learn)
    assert "within 0.01 m of the goal" in lines[2] and "(m)" in lines[0] and "100 deterministic train" in lines[0]
    assert "one start" in lines[1]  # why a train s.e. of 0 is no bug (TriFinger has one train start)
    transfer = {"distance": 0.1, "distance_se": 0.01, "success_rate": 0.5, "episodes": 100.0, "env_steps": 1e5}
    lines = explanations("pointmass", transfer, dist="test", episodes=100)
    assert len(lines) == 5 and "within 0.05 of the goal" in lines[2] and "test-distribution" in lines[0]
    assert "episode return" in explanations("gym:Pendulum-v1", {"train_distance": 1.0})[0]

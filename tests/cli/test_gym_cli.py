"""gym:ID on the command line: bad input is one line and exit 2 with the registry untouched, and a
tiny end-to-end run (demos -> reward -> transfer to another gravity) records its lineage."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from cli_helpers import cli, one_line, tiny_registry
from gym_helpers import write_pendulum_demos

from bcirl_cli.registry.core import Registry


def _snapshot(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture
def registry(tmp_path: Path) -> Path:
    return tiny_registry(tmp_path / "reg", transfers=0)


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    return write_pendulum_demos(tmp_path_factory.mktemp("demos") / "pendulum.h5", num=2)


BAD = {
    "unknown id": (["learn-reward", "--env", "gym:NoSuchEnv-v0"], "NoSuchEnv-v0"),
    "discrete actions": (["learn-reward", "--env", "gym:CartPole-v1"], "action space is Discrete"),
    "rejected kwarg": (
        ["learn-reward", "--env", "gym:Pendulum-v1", "--env-kwargs", "gravity=15"],
        "rejects kwargs gravity=15",
    ),
    "kwargs on a built-in env": (
        ["learn-reward", "--env", "pointmass", "--env-kwargs", "g=15"],
        "--env-kwargs: applies to gym:ID envs only, not env",
    ),
    "demos: unknown id": (["collect-demos", "--env", "gym:NoSuchEnv-v0"], "NoSuchEnv-v0"),
    "demos: discrete actions": (["collect-demos", "--env", "gym:CartPole-v1"], "Discrete"),
    "maxent": (["learn-reward", "--env", "gym:Pendulum-v1", "--method", "maxent"], "2-D grid"),
    "bcirl-mpc": (
        ["learn-reward", "--env", "gym:Pendulum-v1", "--method", "bcirl-mpc"],
        "known differentiable dynamics",
    ),
    "transfer: rejected kwarg": (
        ["transfer", "--reward", "gt-dense", "--env", "gym:Pendulum-v1", "--env-kwargs", "gravity=15"],
        "rejects kwargs gravity=15",
    ),
    "transfer: gt-sparse": (
        ["transfer", "--reward", "gt-sparse", "--env", "gym:Pendulum-v1", "--dist", "train"],
        "no sparse reward",
    ),
    "transfer: both": (
        ["transfer", "--reward", "r1", "--dist", "train", "--env-kwargs", "g=15"],
        "--dist: give a distribution or env kwargs",
    ),
    "reproduce: rejected kwarg": (
        ["reproduce", "--env", "gym:Pendulum-v1", "--transfer-kwargs", "gravity=15"],
        "rejects kwargs gravity=15",
    ),
    "minari: not installed": (
        ["learn-reward", "--env", "gym:Pendulum-v1", "--demos", "minari:nobody/nothing-v0"],
        "no such dataset installed locally",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_and_leaves_the_registry(
    case: str, registry: Path, tmp_path: Path, capsys, monkeypatch
) -> None:
    if case.startswith("minari"):
        pytest.importorskip("minari")
        monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    args, needle = BAD[case]
    before = _snapshot(registry)
    code, _, err = cli(capsys, "--registry", str(registry), *args)
    line = one_line(err)
    assert code == 2 and needle in line, err
    assert _snapshot(registry) == before


def test_pendulum_end_to_end_records_the_distribution(demos: Path, tmp_path: Path, capsys) -> None:
    """demos -> BC-IRL reward (2 iterations) -> a policy trained on it under g=15: the transfer's
    config and info name the distribution, and its parent is the reward."""
    reg = str(tmp_path / "reg")
    small = ["--set", "ppo.num_envs=4"]
    code, out, err = cli(
        capsys,
        "--registry",
        reg,
        "learn-reward",
        "--env",
        "gym:Pendulum-v1",
        "--demos",
        str(demos),
        "--steps",
        "1600",
        *small,
        "--json",
    )
    assert code == 0, err
    rid = json.loads(out)["id"]
    code, out, err = cli(
        capsys,
        "--registry",
        reg,
        "transfer",
        "--reward",
        rid,
        "--env-kwargs",
        "g=15",
        "--steps",
        "800",
        "--episodes",
        "2",
        "--json",
    )
    assert code == 0, err
    payload = json.loads(out)
    assert payload["dist"] == "g=15" and payload["parent"] == rid
    with Registry(Path(reg)) as r:
        meta = r.get(payload["id"])
    assert meta.config["dist"] == "g=15" and meta.info["dist"] == "g=15" and meta.env == "gym:Pendulum-v1"
    assert meta.info["metric_name"] == "episode return"
    assert meta.metrics["distance"] < 0  # an episode return of Pendulum's own (negative) reward


def test_reproduce_a_gym_table_and_resume(demos: Path, tmp_path: Path, capsys) -> None:
    """reproduce --env gym:ID: a reward per method, transfers to train and to g=15, one table; a
    second call reuses every run."""
    reg = str(tmp_path / "reg")
    args = [
        "--registry",
        reg,
        "reproduce",
        "--env",
        "gym:Pendulum-v1",
        "--transfer-kwargs",
        "g=15",
        "--methods",
        "bcirl,airl",
        "--seeds",
        "1",
        "--steps-scale",
        "0.0008",
        "--demos",
        str(demos),
        "--episodes",
        "2",
        "--format",
        "json",
    ]
    code, out, err = cli(capsys, *args)
    assert code == 0, err
    assert "6 runs made, 0 reused" in err
    table = json.loads(out)
    text = json.dumps(table)
    assert "Eval (g=15)" in text and "Eval (train)" in text
    code, out2, err = cli(capsys, *args)
    assert code == 0 and "0 runs made, 6 reused" in err, err
    assert out2 == out


def test_same_seed_same_reward_bytes_on_a_gym_env(demos: Path, tmp_path: Path, capsys) -> None:
    files = []
    for name in ("a", "b"):
        reg = tmp_path / name
        code, out, err = cli(
            capsys,
            "--registry",
            str(reg),
            "learn-reward",
            "--env",
            "gym:Pendulum-v1",
            "--method",
            "airl",
            "--demos",
            str(demos),
            "--steps",
            "1600",
            "--set",
            "ppo.num_envs=4",
            "--json",
        )
        assert code == 0, err
        with Registry(reg) as r:
            meta = r.get(json.loads(out)["id"])
        files.append({k: v for k, v in meta.files.items()})
    assert files[0] == files[1] and files[0]

"""The Ray backend on a local 2-CPU Ray (one session for the module): a sweep and a reproduction
register the same artefacts, byte for byte, as the serial backend; a rerun reuses every run; a
failing run leaves the others registered."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="ray is not installed (pip install -e '.[ray]')")

from demo_helpers import write_proportional_demos  # noqa: E402

from bcirl_cli.registry.artefacts import REWARD_WEIGHTS  # noqa: E402
from bcirl_cli.registry.core import Registry  # noqa: E402
from bcirl_cli.runs.jobs import LearnJob, RunsFailed, Step, TransferJob  # noqa: E402
from bcirl_cli.runs.ray_backend import RayBackend  # noqa: E402
from bcirl_cli.runs.reproduce import reproduce  # noqa: E402
from bcirl_cli.runs.sweep import plan_sweep, sweep  # noqa: E402

#: 2 x 2 grid of tiny BC-IRL runs: 32 envs x 5 steps x 4 inner updates, 2 iterations each
SWEEP = [
    "sweep",
    "--env",
    "pointmass",
    "--method",
    "bcirl",
    "--grid",
    "ppo.lr=1e-4,1e-3",
    "--grid",
    "reward_lr=1e-4,1e-3",
    "--seeds",
    "0",
    "--steps",
    "1280",
    "--set",
    "ppo.num_envs=32",
]
SCALE = 5e-4  # reproduce: one BC-IRL iteration and one PPO update per run


@pytest.fixture(scope="module", autouse=True)
def ray_session():
    from bcirl_cli.runs.checks import set_determinism

    set_determinism()  # the serial runs here in-process, with the one thread the CLI and the workers use
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    return write_proportional_demos(tmp_path_factory.mktemp("demos") / "pm.h5")


def _main(*args: str) -> tuple[int, str, str]:
    """The CLI in this process (so it uses the module's Ray session)."""
    from bcirl_cli import cli

    saved, out, err = sys.argv, sys.stdout, sys.stderr
    import io

    sys.argv, sys.stdout, sys.stderr = ["bcirl", *args], io.StringIO(), io.StringIO()
    try:
        with pytest.raises(SystemExit) as exit_info:
            cli.main()
        return exit_info.value.code, sys.stdout.getvalue(), sys.stderr.getvalue()
    finally:
        sys.argv, sys.stdout, sys.stderr = saved, out, err


def _by_run(root: Path, kind: str = "reward") -> dict:
    """Each artefact's meta, by what identifies its run (config, seed, parent's config)."""
    with Registry(root) as reg:
        metas = reg.find(kind)
        parent_hash = {m.id: m.config_hash for m in reg.find("reward")}
    return {(m.config_hash, m.seed, parent_hash.get(m.parent)): m for m in metas}


def _same_runs(a: dict, b: dict) -> None:
    assert a.keys() == b.keys() and a
    for k in a:
        # everything but the ids, the time, the wall time and the git revision (read once per process:
        # a commit during the test run changes it): files (sha256 of each), config, metrics, lineage.
        # Runs finish in another order on Ray, so a transfer's parent may have another id there.
        x, y = (m.model_dump(exclude={"id", "created_at", "parent", "git_revision"}) for m in (a[k], b[k]))
        for m in (x, y):
            m["info"].pop("wall_seconds")
            m["info"].pop("reward", None)
        assert x == y


@pytest.fixture(scope="module")
def swept(tmp_path_factory, demos) -> dict:
    """The 2 x 2 sweep on the serial backend (library) and on Ray (the CLI), then the Ray one again."""
    base = tmp_path_factory.mktemp("sweep")
    plan = plan_sweep(
        env_id="pointmass",
        method="bcirl",
        grid=["ppo.lr=1e-4,1e-3", "reward_lr=1e-4,1e-3"],
        seeds=[0],
        steps=1280,
        overrides=["ppo.num_envs=32"],
        demos_path=demos,
    )
    with Registry(base / "serial") as reg:
        sweep(plan, registry=reg)
    first = _main("--registry", str(base / "ray"), *SWEEP, "--demos", str(demos), "--backend", "ray", "--json")
    files = sorted(p.relative_to(base / "ray") for p in (base / "ray").rglob("*") if p.is_file())
    again = _main("--registry", str(base / "ray"), *SWEEP, "--demos", str(demos), "--backend", "ray", "--json")
    on_serial = _main("--registry", str(base / "serial"), *SWEEP, "--demos", str(demos), "--backend", "ray", "--json")
    return {"base": base, "first": first, "files": files, "again": again, "on_serial": on_serial}


def test_ray_sweep_registers_the_serial_sweeps_rewards_byte_for_byte(swept):
    code, out, err = swept["first"]
    assert code == 0, err
    payload = json.loads(out)
    assert payload["made"] == 4 and sorted(r["id"] for r in payload["runs"]) == ["r1", "r2", "r3", "r4"]
    serial, on_ray = _by_run(swept["base"] / "serial"), _by_run(swept["base"] / "ray")
    assert len(serial) == 4
    _same_runs(serial, on_ray)  # the same configs, metrics, curves and file hashes
    for k in serial:
        assert serial[k].files[REWARD_WEIGHTS] == on_ray[k].files[REWARD_WEIGHTS]
    with Registry(swept["base"] / "ray") as reg:
        assert reg.verify() == []  # the files on disk are the ones the hashes name


def test_a_rerun_reruns_nothing_on_either_registry(swept):
    for name in ("again", "on_serial"):
        code, out, err = swept[name]
        assert code == 0, err
        payload = json.loads(out)
        assert payload["made"] == 0 and payload["reused"] == 4 and all(r["reused"] for r in payload["runs"])
    base = swept["base"]
    assert sorted(p.relative_to(base / "ray") for p in (base / "ray").rglob("*") if p.is_file()) == swept["files"]


def test_a_failing_run_leaves_the_others_registered(tmp_path, demos):
    plan = plan_sweep(
        env_id="pointmass",
        method="bcirl",
        grid=["reward_lr=3e-3"],
        seeds=[5],
        steps=640,
        overrides=["ppo.num_envs=32"],
        demos_path=demos,
    )
    good = plan.points[0].job
    bad = LearnJob(
        env_id=good.env_id, method=good.method, cfg=good.cfg, seed=6, demos_path=good.demos_path, demos_sha256="0" * 64
    )  # the worker finds other demos than were planned
    steps = [
        Step("good", "good", 640, make=lambda _ids: good),
        Step("bad", "bad", 640, make=lambda _ids: bad),
        Step(
            "after-bad",
            "after bad",
            0,
            after=("bad",),
            make=lambda ids: TransferJob(
                reward_id=ids["bad"], dist="train", mode="reward", steps=None, episodes=10, eval_backend="torch", seed=0
            ),
        ),
    ]
    events: list = []
    with Registry(tmp_path / "reg") as reg:
        with pytest.raises(RunsFailed) as e:
            RayBackend().run(steps, registry=reg, emit=events.append)
        assert [m.seed for m in reg.find("reward")] == [5] and reg.find("transfer") == []
    assert e.value.exit_code == 1 and "2 run(s) failed" in str(e.value) and "changed since" in str(e.value)
    assert {(ev.key, ev.event) for ev in events if ev.event in ("done", "failed")} == {
        ("good", "done"),
        ("bad", "failed"),
        ("after-bad", "failed"),
    }


def test_reproduce_on_ray_registers_what_the_serial_backend_does(tmp_path, demos):
    """Transfers run on workers too: each gets its reward shipped, and its lineage names the driver's id."""
    with Registry(tmp_path / "serial") as reg:
        reproduce(registry=reg, methods=["bcirl"], seeds=1, steps_scale=SCALE, demos_path=demos, episodes=10)
    code, out, err = _main(
        "--registry",
        str(tmp_path / "ray"),
        "reproduce",
        "--table",
        "pointmass",
        "--methods",
        "bcirl",
        "--seeds",
        "1",
        "--steps-scale",
        str(SCALE),
        "--demos",
        str(demos),
        "--episodes",
        "10",
        "--format",
        "csv",
        "--backend",
        "ray",
    )
    assert code == 0, err
    # BC-IRL and its population column, each a learning run and 2 transfers
    assert "6 runs made, 0 reused" in err and out.count("pointmass,") == 6  # 3 rows x 2 columns
    for kind in ("reward", "transfer"):
        _same_runs(_by_run(tmp_path / "serial", kind), _by_run(tmp_path / "ray", kind))
    with Registry(tmp_path / "ray") as reg:
        rewards = reg.find("reward")  # the preset's and the population's: each the parent of its 2 transfers
        assert len(rewards) == 2 and reg.verify() == []
        assert sorted(t.parent for t in reg.find("transfer")) == sorted([r.id for r in rewards] * 2)


def test_an_address_no_cluster_answers_is_one_line_exit_2(tmp_path, demos):
    code, _, err = _main(
        "--registry",
        str(tmp_path / "reg"),
        *SWEEP,
        "--demos",
        str(demos),
        "--backend",
        "ray",
        "--address",
        "127.0.0.1:1",
    )
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: --address: no Ray cluster answers"), err
    assert not (tmp_path / "reg").exists()

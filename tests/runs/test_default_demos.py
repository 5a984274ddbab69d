"""The demos a run reads when none are named: the package's shipped ones from any working folder,
your own ``demos/ENV.h5`` there before them, the choice printed; collect-demos writes to the
working folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from cli_helpers import bcirl
from demo_helpers import write_proportional_demos

from bcirl_cli.registry.core import Registry
from bcirl_cli.runs import collect
from bcirl_cli.util import sha256_file, shipped_data


@pytest.fixture
def elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty working folder outside the repository."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return work


def test_every_shipped_env_has_its_demos_in_the_package() -> None:
    for env in ("pointmass", "pointmass-obstacle", "fetch", "trifinger"):
        path = collect.shipped_demos(env)
        assert path is not None and path.parent == shipped_data("demos") and path.name == f"{env}.h5"
    assert collect.shipped_demos("gym:Pendulum-v1") is None


def test_the_working_folder_comes_first_then_the_shipped_file(elsewhere: Path) -> None:
    shipped = collect.shipped_demos("pointmass")
    assert collect.default_demos("pointmass") == shipped
    assert collect.demos_choice("pointmass", shipped) == f"demos: the shipped pointmass.h5 ({shipped})"
    own = write_proportional_demos(elsewhere / "demos" / "pointmass.h5")
    assert collect.default_demos("pointmass") == Path("demos/pointmass.h5") and own.is_file()
    assert collect.demos_choice("pointmass", Path("demos/pointmass.h5")) == (
        "demos: demos/pointmass.h5 from the working folder, used before the shipped pointmass.h5"
    )
    # an env with no shipped demos: the working folder's path, whose absence is the error
    assert collect.default_demos("gym:Pendulum-v1") == Path("demos/gym-Pendulum-v1.h5")


def test_collect_demos_writes_to_the_working_folder_by_default(elsewhere: Path) -> None:
    assert collect.prepare_collect("pointmass", num=1, seed=0).out == Path("demos/pointmass.h5")
    assert collect.prepare_collect("pointmass", num=1, seed=0, out=elsewhere / "x.h5").out == elsewhere / "x.h5"


def _learn(work: Path) -> tuple[dict, str]:
    res = bcirl("learn-reward", "--env", "pointmass", "--steps", "1280", "--json", registry=work / "reg", cwd=work)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    with Registry(work / "reg", create=False) as reg:
        return reg.get(out["id"]).model_dump(), res.stderr


def test_learn_reward_from_an_empty_folder_reads_the_shipped_demos(elsewhere: Path) -> None:
    meta, log = _learn(elsewhere)
    shipped = collect.shipped_demos("pointmass")
    assert f"demos: the shipped pointmass.h5 ({shipped})" in log
    assert meta["demos_sha256"] == sha256_file(shipped)


def test_your_own_demos_come_before_the_shipped_ones(elsewhere: Path) -> None:
    own = write_proportional_demos(elsewhere / "demos" / "pointmass.h5")
    assert sha256_file(own) != sha256_file(collect.shipped_demos("pointmass"))
    meta, log = _learn(elsewhere)
    assert "demos: demos/pointmass.h5 from the working folder, used before the shipped pointmass.h5" in log
    assert meta["demos_sha256"] == sha256_file(own)

"""Case 12 and part of 13 of the fault trial: demo files off the documented layout (other float or
bool types, an observation outside the env, an attribute of megabytes, more episodes than the bound)
are refused in one line naming the file, before any dataset is parsed into a demo set, and a CLI
run given one exits 2 with the registry untouched."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from cli_helpers import bcirl_here, tiny_registry
from fault_helpers import LEARN, SHIPPED, snapshot

import bcirl_cli.demos.hdf5 as hdf5
from bcirl_cli.demos.hdf5 import read_demos
from bcirl_cli.demos.layout import MAX_ATTR_BYTES
from bcirl_cli.errors import BcirlError


@pytest.fixture
def demos(tmp_path: Path) -> Path:
    path = tmp_path / "pointmass.h5"
    shutil.copy(SHIPPED, path)
    return path


def _refused(path: Path, *words: str) -> str:
    with pytest.raises(BcirlError) as info:
        read_demos(path, env="pointmass")
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for word in words:
        assert word in message, message
    return message


def _retype(path: Path, dataset: str, dtype: str) -> None:
    with h5py.File(path, "r+") as f:
        g = f["episodes/000001"]
        data = g[dataset][()]
        del g[dataset]
        g.create_dataset(dataset, data=data.astype(dtype))


@pytest.mark.parametrize(
    "dataset, dtype",
    [("observations", "float64"), ("actions", "float16"), ("rewards", "float64"), ("terminals", "int8")],
)
def test_a_dataset_of_another_type_is_refused(demos: Path, dataset: str, dtype: str) -> None:
    _retype(demos, dataset, dtype)
    want = "bool" if dataset == "terminals" else "float32"
    _refused(demos, f"episode 000001 {dataset} has type {dtype}, expected {want}")


def test_the_layouts_types_in_either_byte_order_read(demos: Path) -> None:
    _retype(demos, "observations", ">f4")  # big-endian float32 is still float32
    assert read_demos(demos, env="pointmass").episodes[1].observations.dtype.is_floating_point


def test_an_observation_outside_the_env_is_refused(demos: Path) -> None:
    with h5py.File(demos, "r+") as f:
        ds = f["episodes/000002/next_observations"]
        data = ds[()]
        data[3, 0] = 1e5  # the point mass lives in [-1.5, 1.5]^2
        ds[...] = data
    _refused(demos, "episode 000002 next_observations holds 1e+05", "outside the env's observations (+-1.5)")


@pytest.mark.parametrize("kind", ["string", "array"])
def test_an_attribute_of_megabytes_is_refused_before_it_is_parsed(demos: Path, kind: str) -> None:
    if kind == "string":  # variable-length: its size is known once read, and checked before parsing
        with h5py.File(demos, "r+") as f:
            f.attrs["expert"] = "x" * (MAX_ATTR_BYTES + 1)
    else:  # fixed-size: checked by its stored size before it is read (dense attribute storage)
        with h5py.File(SHIPPED, "r") as src, h5py.File(demos, "w", libver="latest") as f:
            f.attrs.update(src.attrs)
            src.copy("episodes", f)
            f.attrs["expert"] = np.zeros(MAX_ATTR_BYTES, dtype=np.float64)
    _refused(demos, "attribute 'expert' holds", f"more than the {MAX_ATTR_BYTES:,} allowed")


def test_more_episodes_than_the_bound_are_refused_from_the_count(demos: Path, monkeypatch) -> None:
    monkeypatch.setattr(hdf5, "MAX_EPISODES", 3)  # the shipped file holds 4
    _refused(demos, "4 episodes, more than the 3 allowed")


def test_an_action_just_outside_the_box_is_worded_with_its_digits(demos: Path) -> None:
    with h5py.File(demos, "r+") as f:
        ds = f["episodes/000000/actions"]
        data = ds[()]
        data[0, 0] = -1.0001
        ds[...] = data
    _refused(demos, "found -1.0001 ..")


def test_a_symlink_loop_and_a_dangling_link_say_so(tmp_path: Path) -> None:
    loop, dangling = tmp_path / "loop.h5", tmp_path / "dangling.h5"
    os.symlink(loop, loop)
    os.symlink(tmp_path / "gone.h5", dangling)
    _refused(loop, "is a loop of symbolic links")
    _refused(dangling, f"is a symbolic link to {tmp_path / 'gone.h5'}, which does not exist")


def test_learn_reward_on_such_a_file_exits_2_and_leaves_the_registry_as_it_was(
    demos: Path, tmp_path: Path, capsys
) -> None:
    registry = tiny_registry(tmp_path / "R")
    before = snapshot(registry)
    _retype(demos, "observations", "float64")
    args = [str(demos) if a == str(SHIPPED) else a for a in LEARN]
    run = bcirl_here(capsys, *args, registry=registry)
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert "has type float64, expected float32" in run.stderr and "iteration" not in run.stderr
    assert snapshot(registry) == before


def test_collect_demos_refuses_more_episodes_than_a_file_may_hold(tmp_path: Path, capsys) -> None:
    out = tmp_path / "d.h5"
    run = bcirl_here(
        capsys, "collect-demos", "--env", "pointmass", "--num", "20001", "--out", str(out), registry=tmp_path / "R"
    )
    assert run.returncode == 2 and "--num" in run.stderr and "20,000" in run.stderr, run.stderr
    assert not out.exists()

"""Minari <-> the HDF5 layout: a locally made dataset round-trips exactly, bad ones are refused."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from cli_helpers import cli, one_line
from gym_helpers import pendulum_expert

from bcirl_cli.demos.hdf5 import read_demos

minari = pytest.importorskip("minari")


@pytest.fixture(autouse=True)
def _local_minari(tmp_path: Path, monkeypatch) -> Path:
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def _collect(did: str, episodes: int = 3):
    """A dataset of gymnasium's own Pendulum (torques in N m), written by minari itself."""
    from minari.data_collector import EpisodeBuffer

    env = gym.make("Pendulum-v1")
    buffers = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=ep)
        cols: dict[str, list] = {"obs": [obs], "act": [], "rew": [], "term": [], "trunc": []}
        done = False
        while not done:
            u = 2.0 * pendulum_expert(torch.as_tensor(obs)[None])[0].numpy().astype(np.float32)
            obs, r, term, trunc, _ = env.step(u)
            for k, v in zip(("obs", "act", "rew", "term", "trunc"), (obs, u, r, term, trunc)):
                cols[k].append(v)
            done = term or trunc
        buffers.append(
            EpisodeBuffer(
                id=ep,
                seed=ep,
                observations=np.stack(cols["obs"]),
                actions=np.stack(cols["act"]),
                rewards=cols["rew"],
                terminations=cols["term"],
                truncations=cols["trunc"],
            )
        )
    with warnings.catch_warnings():  # minari asks for an author, a permalink, ...
        warnings.simplefilter("ignore")
        return minari.create_dataset_from_buffers(did, buffers, env=env, algorithm_name="energy pump + PD")


def _buffers(did: str, *, actions_scale: float = 1.0, nan: bool = False):
    from minari.data_collector import EpisodeBuffer

    obs = np.zeros((6, 3), np.float32)
    obs[:, 0] = 1.0
    if nan:
        obs[2, 1] = np.nan
    act = np.full((5, 1), 1.5 * actions_scale, np.float32)
    buf = EpisodeBuffer(
        id=0,
        observations=obs,
        actions=act,
        rewards=[-1.0] * 5,
        terminations=[False] * 5,
        truncations=[False] * 4 + [True],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return minari.create_dataset_from_buffers(did, [buf], env=gym.make("Pendulum-v1"))


def test_import_export_round_trip(tmp_path: Path, capsys) -> None:
    original = _collect("test/pendulum-v0")
    out = tmp_path / "demos.h5"
    code, stdout, err = cli(capsys, "demos", "import", "minari:test/pendulum-v0", "--out", str(out))
    assert code == 0, err
    report = json.loads(stdout)
    assert report["env"] == "gym:Pendulum-v1" and report["episodes"] == 3 and report["action_roundtrip_max_error"] == 0
    assert 0 < report["float32_rounding_max_error"] < 1e-6  # the float64 rewards, rounded
    demos = read_demos(out, env="gym:Pendulum-v1")
    for ep, src in zip(demos.episodes, original.iterate_episodes()):
        np.testing.assert_array_equal(ep.observations.numpy(), src.observations[:-1])
        np.testing.assert_array_equal(ep.next_observations.numpy(), src.observations[1:])
        np.testing.assert_array_equal(ep.actions.numpy() * 2.0, src.actions)  # [-1, 1] <- [-2, 2]
        np.testing.assert_array_equal(ep.rewards.numpy(), src.rewards.astype(np.float32))
        assert not ep.terminals.any()  # Pendulum never terminates; its episodes are truncated at 200
    assert demos.attrs.expert_metric == pytest.approx(np.mean([e.rewards.sum() for e in original.iterate_episodes()]))

    code, stdout, err = cli(capsys, "demos", "export", str(out), "--format", "minari", "--id", "test/roundtrip-v0")
    assert code == 0, err
    assert json.loads(stdout)["episodes"] == 3
    back = minari.load_dataset("test/roundtrip-v0")
    assert back.env_spec.id == "Pendulum-v1"
    for a, b in zip(back.iterate_episodes(), original.iterate_episodes()):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.actions, b.actions)
        # Minari keeps rewards in float64; the layout's float32 rounds them (the import reports by how much)
        np.testing.assert_array_equal(a.rewards, b.rewards.astype(np.float32))
        np.testing.assert_array_equal(a.terminations, b.terminations)
        np.testing.assert_array_equal(a.truncations, b.truncations)

    # and the dataset feeds a learning run directly (converted once into the registry's demos/)
    reg = tmp_path / "reg"
    code, stdout, err = cli(
        capsys,
        "--registry",
        str(reg),
        "learn-reward",
        "--env",
        "gym:Pendulum-v1",
        "--demos",
        "minari:test/pendulum-v0",
        "--method",
        "bc",
        "--set",
        "iterations=5",
        "--json",
    )
    assert code == 0, err
    from bcirl_cli.registry.core import Registry

    with Registry(reg) as r:
        meta = r.get(json.loads(stdout)["id"])
    assert meta.demos.endswith("minari-test-pendulum-v0.h5") and meta.demos_sha256 == read_demos(meta.demos).sha256


@pytest.mark.parametrize("kind, needle", [("action", "outside the env's action box"), ("nan", "contain NaN")])
def test_import_applies_the_layout_checks(kind: str, needle: str, tmp_path: Path, capsys) -> None:
    _buffers("test/bad-v0", actions_scale=2.0 if kind == "action" else 1.0, nan=kind == "nan")
    out = tmp_path / "x.h5"
    code, _, err = cli(capsys, "demos", "import", "minari:test/bad-v0", "--out", str(out))
    assert code == 2 and needle in one_line(err), err
    assert not out.exists()


def test_dataset_not_installed(tmp_path: Path, capsys) -> None:
    code, _, err = cli(capsys, "demos", "import", "minari:nobody/nothing-v0", "--out", str(tmp_path / "x.h5"))
    assert code == 2 and "no such dataset installed locally" in one_line(err)


def test_export_refuses_an_existing_id(tmp_path: Path, capsys) -> None:
    _collect("test/pendulum-v0", episodes=1)
    out = tmp_path / "demos.h5"
    assert cli(capsys, "demos", "import", "minari:test/pendulum-v0", "--out", str(out))[0] == 0
    code, _, err = cli(capsys, "demos", "export", str(out), "--id", "test/pendulum-v0")
    assert code == 2 and "exists already" in one_line(err)

"""Demo files: round trip, and a one-line BcirlError naming the file for every kind of bad input."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from bcirl_cli.demos.hdf5 import ACTION_HANDLING, DemoAttrs, DemoSet, Episode, read_demos, sha256_file, write_demos
from bcirl_cli.envs import make_env
from bcirl_cli.errors import BcirlError

GAIN = 3.0  # proportional expert: mean = -GAIN * position, so early means exceed the action box


def expert_demos(num_episodes: int = 4, seed: int = 0) -> DemoSet:
    """Roll a simple proportional controller through the real point-mass env."""
    env = make_env("pointmass", num_envs=num_episodes, dist="train", seed=seed)
    obs = env.reset_torch(seed)
    rows: list[dict[str, torch.Tensor]] = []
    done = False
    while not done:
        mean = -GAIN * obs
        action = mean.clamp(-1.0, 1.0)
        res = env.step_torch(action)
        done = res.done
        rows.append({"obs": obs, "act": action, "next": res.obs, "rew": res.reward, "mean": mean, "done": res.done})
        obs = res.obs
    episodes = []
    for i in range(num_episodes):
        episodes.append(
            Episode(
                observations=torch.stack([r["obs"][i] for r in rows]),
                actions=torch.stack([r["act"][i] for r in rows]),
                next_observations=torch.stack([r["next"][i] for r in rows]),
                rewards=torch.stack([r["rew"][i] for r in rows]),
                terminals=torch.tensor([r["done"] for r in rows]),
                policy_means=torch.stack([r["mean"][i] for r in rows]),
            )
        )
    final = torch.stack([ep.next_observations[-1] for ep in episodes]).norm(dim=-1).mean()
    return DemoSet.build(
        episodes,
        env_id="pointmass",
        dist="train",
        seed=seed,
        expert_metric=float(final),
        expert={"method": "proportional", "gain": GAIN},
    )


@pytest.fixture
def demo_file(tmp_path: Path) -> Path:
    path = tmp_path / "pointmass-train.h5"
    write_demos(path, expert_demos())
    return path


def assert_rejected(path: Path, *needles: str, env: str | None = None) -> str:
    with pytest.raises(BcirlError) as info:
        read_demos(path, env=env)
    message = str(info.value)
    assert path.name in message
    assert "\n" not in message
    for needle in needles:
        assert needle in message, message
    return message


# -- round trip -----------------------------------------------------------------------------------
def test_round_trip_keeps_arrays_and_attributes(tmp_path: Path) -> None:
    demos = expert_demos()
    path = tmp_path / "nested" / "dir" / "pm.h5"  # parents are created
    write_demos(path, demos)
    back = read_demos(path, env="pointmass")

    assert back.attrs == demos.attrs
    assert back.attrs.expert == {"method": "proportional", "gain": GAIN}
    assert back.attrs.action_handling == ACTION_HANDLING
    assert back.attrs.num_episodes == 4 and back.attrs.obs_dim == 2 and back.attrs.act_dim == 2
    assert back.attrs.format == "bcirl-demos" and back.attrs.format_version == 1
    assert back.attrs.created_at.endswith("+00:00")
    assert len(back.episodes) == 4
    for a, b in zip(demos.episodes, back.episodes):
        for name in ("observations", "actions", "next_observations", "rewards", "policy_means"):
            assert getattr(b, name).dtype == torch.float32
            assert torch.equal(getattr(a, name), getattr(b, name)), name
        assert b.terminals.dtype == torch.bool
        assert torch.equal(a.terminals, b.terminals)
        assert b.terminals.tolist() == [False] * 4 + [True]
    # the expert's means went past the box; what is stored as actions is what the env executed
    means = torch.cat([ep.policy_means for ep in back.episodes])
    actions = torch.cat([ep.actions for ep in back.episodes])
    assert means.abs().max() > 1.5
    assert actions.abs().max() <= 1.0
    assert torch.equal(actions, means.clamp(-1, 1))

    assert back.path == path
    assert back.sha256 == hashlib.sha256(path.read_bytes()).hexdigest() == sha256_file(path)
    # nothing but the file itself is left in the folder (the temp file was renamed)
    assert sorted(p.name for p in path.parent.iterdir()) == ["pm.h5"]


def test_file_layout_and_attributes_on_disk(demo_file: Path) -> None:
    with h5py.File(demo_file, "r") as f:
        assert f.attrs["format"] == "bcirl-demos"
        assert int(f.attrs["format_version"]) == 1
        assert f.attrs["env_id"] == "pointmass"
        assert f.attrs["dist"] == "train"
        assert f.attrs["expert_metric_name"] == "final distance"
        assert f.attrs["action_handling"] == "clipped-to-action-space"
        assert json.loads(f.attrs["expert"])["gain"] == GAIN
        assert sorted(f["episodes"].keys()) == ["000000", "000001", "000002", "000003"]
        ep = f["episodes/000002"]
        assert ep["observations"].shape == (5, 2) and ep["observations"].dtype == np.float32
        assert ep["actions"].dtype == np.float32 and ep["policy_means"].shape == (5, 2)
        assert ep["rewards"].shape == (5,) and ep["terminals"].dtype == np.bool_


def test_transitions_concatenate_in_episode_order(demo_file: Path) -> None:
    demos = read_demos(demo_file)
    tr = demos.transitions()
    assert set(tr) == {"obs", "actions", "next_obs", "rewards", "terminals"}
    assert tr["obs"].shape == (20, 2) and tr["actions"].shape == (20, 2)
    assert tr["next_obs"].shape == (20, 2) and tr["rewards"].shape == (20,)
    assert int(tr["terminals"].sum()) == 4
    assert torch.equal(tr["obs"][5:10], demos.episodes[1].observations)
    assert demos.num_transitions == 20
    # the rewards stored are the env's dense reward of the next state
    assert torch.allclose(tr["rewards"], -tr["next_obs"].norm(dim=-1))
    # and the recorded expert metric is the mean final distance
    final = torch.stack([ep.next_observations[-1] for ep in demos.episodes]).norm(dim=-1).mean()
    assert demos.attrs.expert_metric == pytest.approx(float(final))


def test_overwrite_replaces_existing_file(demo_file: Path) -> None:
    write_demos(demo_file, expert_demos(num_episodes=2, seed=7))
    back = read_demos(demo_file)
    assert back.attrs.num_episodes == 2 and back.attrs.seed == 7


def test_episode_accepts_numpy_arrays() -> None:
    ep = Episode(
        observations=np.zeros((3, 2), dtype=np.float64),
        actions=np.zeros((3, 2)),
        next_observations=np.zeros((3, 2)),
        rewards=np.zeros(3),
        terminals=np.array([0, 0, 1]),
        policy_means=np.zeros((3, 2)),
    )
    assert ep.observations.dtype == torch.float32 and ep.terminals.dtype == torch.bool
    assert len(ep) == 3


def test_demo_set_refuses_actions_outside_the_box() -> None:
    demos = expert_demos()
    ep = demos.episodes[0]
    raw = Episode(
        observations=ep.observations,
        actions=ep.policy_means,  # the mistake the authors' release made
        next_observations=ep.next_observations,
        rewards=ep.rewards,
        terminals=ep.terminals,
        policy_means=ep.policy_means,
    )
    with pytest.raises(ValueError, match="action space"):
        DemoSet(episodes=(raw,), attrs=demos.attrs.model_copy(update={"num_episodes": 1}))


# -- bad inputs --------------------------------------------------------------------------------------
def test_missing_file(tmp_path: Path) -> None:
    assert_rejected(tmp_path / "nope.h5", "does not exist")


def test_not_an_hdf5_file(tmp_path: Path) -> None:
    path = tmp_path / "demos.h5"
    path.write_text("observations,actions\n0,1\n")
    assert_rejected(path, "not an HDF5 file")


def test_directory_instead_of_file(tmp_path: Path) -> None:
    path = tmp_path / "dir.h5"
    path.mkdir()
    assert_rejected(path, "not a file")


def test_wrong_format_attribute(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["format"] = "d4rl"
    assert_rejected(demo_file, "not a bcirl demos file", "d4rl")


def test_hdf5_without_any_attributes(tmp_path: Path) -> None:
    path = tmp_path / "bare.h5"
    with h5py.File(path, "w") as f:
        f.create_dataset("observations", data=np.zeros((5, 2), np.float32))
    assert_rejected(path, "not a bcirl demos file")


def test_unsupported_format_version(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["format_version"] = 2
    assert_rejected(demo_file, "format_version", "2")


@pytest.mark.parametrize("attr", ["env_id", "seed", "expert_metric", "num_episodes", "act_dim"])
def test_missing_attribute(demo_file: Path, attr: str) -> None:
    with h5py.File(demo_file, "r+") as f:
        del f.attrs[attr]
    assert_rejected(demo_file, "missing attribute", attr)


def test_attribute_of_wrong_type(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["seed"] = "not-a-number"
    assert_rejected(demo_file, "seed")


def test_expert_attribute_not_json(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["expert"] = "{not json"
    assert_rejected(demo_file, "expert", "JSON")


def test_missing_episodes_group(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        del f["episodes"]
    assert_rejected(demo_file, "no 'episodes' group")


@pytest.mark.parametrize(
    "dataset", ["observations", "actions", "next_observations", "rewards", "terminals", "policy_means"]
)
def test_missing_episode_dataset(demo_file: Path, dataset: str) -> None:
    with h5py.File(demo_file, "r+") as f:
        del f[f"episodes/000001/{dataset}"]
    assert_rejected(demo_file, "000001", dataset)


@pytest.mark.parametrize("dataset", ["actions", "next_observations", "rewards", "terminals", "policy_means"])
def test_inconsistent_lengths(demo_file: Path, dataset: str) -> None:
    with h5py.File(demo_file, "r+") as f:
        data = f[f"episodes/000002/{dataset}"][()]
        del f[f"episodes/000002/{dataset}"]
        f[f"episodes/000002/{dataset}"] = data[:-1]
    assert_rejected(demo_file, "000002", dataset, "inconsistent lengths")


def test_empty_episode(tmp_path: Path) -> None:
    path = tmp_path / "empty-episode.h5"
    write_demos(path, expert_demos(num_episodes=1))
    with h5py.File(path, "r+") as f:
        g = f["episodes/000000"]
        for name in list(g.keys()):
            shape = (0,) + g[name].shape[1:]
            dtype = g[name].dtype
            del g[name]
            g.create_dataset(name, shape=shape, dtype=dtype)
    assert_rejected(path, "0 steps", "expected 5")


def test_badly_named_episode_group(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.move("episodes/000003", "episodes/ep3")
    assert_rejected(demo_file, "ep3")


def test_num_episodes_attribute_disagrees(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["num_episodes"] = 7
    assert_rejected(demo_file, "num_episodes", "7")


@pytest.mark.parametrize(
    ("dataset", "bad", "word"),
    [
        ("observations", float("nan"), "NaN"),
        ("next_observations", float("inf"), "inf"),
        ("actions", float("nan"), "NaN"),
        ("rewards", float("-inf"), "inf"),
        ("policy_means", float("nan"), "NaN"),
    ],
)
def test_non_finite_values(demo_file: Path, dataset: str, bad: float, word: str) -> None:
    with h5py.File(demo_file, "r+") as f:
        ds = f[f"episodes/000001/{dataset}"]
        data = ds[()]
        data.flat[3 if data.size > 3 else 0] = bad
        ds[...] = data
    assert_rejected(demo_file, dataset, word)


def test_non_finite_expert_metric(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["expert_metric"] = float("nan")
    assert_rejected(demo_file, "expert_metric")


def test_actions_outside_the_action_space(demo_file: Path) -> None:
    # what the authors' release stored: raw Gaussian means of up to 2.7
    with h5py.File(demo_file, "r+") as f:
        ds = f["episodes/000000/actions"]
        data = ds[()]
        data[0, 0] = 2.7
        ds[...] = data
    message = assert_rejected(demo_file, "actions must lie in the action space", "2.7")
    assert "000000" in message


def _resize_last_dim(path: Path, names: tuple[str, ...], size: int, attr: str) -> None:
    with h5py.File(path, "r+") as f:
        f.attrs[attr] = size
        for ep in f["episodes"].values():
            for name in names:
                data = ep[name][()]
                del ep[name]
                ep[name] = np.zeros((data.shape[0], size), np.float32)


def test_observation_size_not_matching_env(demo_file: Path) -> None:
    _resize_last_dim(demo_file, ("observations", "next_observations"), 3, "obs_dim")
    assert_rejected(demo_file, "observations have size 3", "expected 2", env="pointmass")
    # self-consistent, but the file says it is pointmass: the env's layout bounds it without env= too
    assert_rejected(demo_file, "observations have size 3", "expected 2")


def test_action_size_not_matching_env(demo_file: Path) -> None:
    _resize_last_dim(demo_file, ("actions", "policy_means"), 4, "act_dim")
    assert_rejected(demo_file, "actions have size 4", "expected 2", env="pointmass")


def test_datasets_not_matching_file_attributes(demo_file: Path) -> None:
    with h5py.File(demo_file, "r+") as f:
        f.attrs["obs_dim"] = 3
    assert_rejected(demo_file, "observations have size 3", "expected 2")


def test_env_id_not_the_requested_env(demo_file: Path) -> None:
    assert_rejected(demo_file, "'pointmass'", "'pointmass-obstacle'", env="pointmass-obstacle")


def test_unknown_env_name(demo_file: Path) -> None:
    with pytest.raises(BcirlError, match="unknown env"):
        read_demos(demo_file, env="no-such-env")


def test_zero_episodes(tmp_path: Path) -> None:
    path = tmp_path / "zero.h5"
    attrs = DemoAttrs(env_id="pointmass", dist="train", seed=0, expert_metric=0.0, num_episodes=0, obs_dim=2, act_dim=2)
    with h5py.File(path, "w") as f:
        for key, value in attrs.model_dump(exclude={"expert"}).items():
            f.attrs[key] = value
        f.create_group("episodes")
    assert_rejected(path, "no episodes", env="pointmass")

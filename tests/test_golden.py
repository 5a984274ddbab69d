"""Seeded runs give the same bytes release after release: a fixed small-budget run per method
(and per reach task, and a transfer in each mode), whose artefact files' sha256 are recorded here.

A refactoring must not change these. A deliberate change of numerics (a new default, a fix)
updates the tables in the same commit and says why; then the shipped registry is rerun too.

The bytes are those of one kind of CPU: MKL's and ATen's kernels differ between CPUs, so every
file's sha256 differs between the earlier CI machines and the AMD EPYC (AVX-512) machines with
the same code and the same torch. Each kind's hashes are recorded (``GOLDEN``, the earlier ones;
``golden/*.json``, one file per later kind), and a run must give one kind's bytes exactly; on a
new kind of CPU the failure prints the hashes to record.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bcirl_cli.cli import app

ROOT = Path(__file__).resolve().parents[1]
TINY = ["ppo.num_envs=16", "eval_episodes=4"]

#: (env, method, --steps, --set ...) per learning run
RUNS = {
    "bcirl": ("pointmass", "bcirl", 240, TINY),
    # airl and gcl keep the settings they were recorded with (the presets until the named variants;
    # the presets are now the paper's logprob=raw and proposal=policy: see airl-raw)
    "airl": ("pointmass", "airl", 240, TINY + ["logprob=executed"]),
    "airl-raw": ("pointmass", "airl", 240, TINY + ["logprob=raw"]),
    "gail": ("pointmass", "gail", 240, TINY),
    "gcl": ("pointmass", "gcl", 240, TINY + ["demo_density_steps=5", "proposal=mixture"]),
    "firl": ("pointmass", "firl", 240, TINY + ["disc_updates=2"]),
    "maxent": ("pointmass", "maxent", None, ["iterations=3", "grid=16", "eval_every=2"]),
    "bc": ("pointmass", "bc", None, ["ppo.num_envs=16", "eval_episodes=4", "iterations=3", "eval_every=2"]),
    "bcirl-mpc": ("pointmass", "bcirl-mpc", None, ["iterations=3", "eval_episodes=4", "eval_every=2", "plan_steps=2"]),
    "obstacle-bcirl": ("pointmass-obstacle", "bcirl", 1000, ["ppo.num_envs=4", "eval_episodes=4", "reward_batch=8"]),
    "fetch-bcirl": ("fetch", "bcirl", 160, ["ppo.num_envs=4", "eval_episodes=4"]),
    "fetch-airl": ("fetch", "airl", 160, ["ppo.num_envs=4", "eval_episodes=4"]),
    "trifinger-bcirl": ("trifinger", "bcirl", 120, ["eval_episodes=4"]),
    "trifinger-airl": ("trifinger", "airl", 120, ["eval_episodes=4"]),
    # the presets as they are, at 10 iterations of the 5M-step budget
    "bcirl-preset": ("pointmass", "bcirl", 12800, []),
    "airl-preset": ("pointmass", "airl", 12800, ["logprob=executed"]),  # the variant executed-logprob
}

#: sha256 of each artefact file, per run
GOLDEN: dict[str, dict[str, str]] = {
    "bcirl": {
        "policy.pt": "dd2ab14bcf1dd9f9b40c3d85fb11b219037a10d7f150de1f95f8cad9f6a901b7",
        "reward.safetensors": "e36957337d4aaed31699309c25a317065a5e75625e3c31737fb96a5c2d114eb4",
    },
    "airl": {
        "policy.pt": "0c2fbfb31cd1695178eac91e5bd691a06716622c2748fee66ac02cbd8b7ffb5f",
        "reward.safetensors": "35aa744a5365843ba60b4313b3ba9c86e5f050707687a73fb380a5d969094af7",
    },
    "airl-raw": {
        "policy.pt": "b2c726974597110afee4191ea6c30f08f41ad6e621e178fb10c4084df974cc4a",
        "reward.safetensors": "1cf04db27d5e47d0458f5890805f81db36c9c1adb84d8de06dcd635a58b26579",
    },
    "gail": {
        "policy.pt": "4423eedecb46293df94d47c5f5feaa7e2e5de6eef00677fd41d3090497d7f873",
        "reward.safetensors": "fbc86d46c19d7432419e04e963b183fa4cb139d8dd14a9f3e980ef32bc19be32",
    },
    "gcl": {
        "policy.pt": "735fa92d33e39b368c87b8442feab0c798f6f37ddc8e92d3cc8373379119fcf9",
        "reward.safetensors": "74ede108b61b69f47d8ead0f52f4507e746969e5cd8e8e645cb417dc00590cc4",
    },
    "firl": {
        "policy.pt": "da8a18afa6e988f18ea269cd35aa1c7c48211bd265f219a925789b1397f877d1",
        "reward.safetensors": "d932b553f7710b25a2f7a9de5d5327281177ccd04f0469e1e012e3bdc541bab6",
    },
    "maxent": {"reward.safetensors": "2e7b298363ce3910b8ecf958ea9613b8765db3cb318dbdbfd863f93367ec306a"},
    "bc": {"policy.pt": "054664bb065bb0aca921c1c62ad5784c9267cd6401b2fa24f2dff4d40a55b2e4"},
    "bcirl-mpc": {"reward.safetensors": "27b5802b3f064b00212d691f17739719527216fa0e2619901672d3e482324dbe"},
    "obstacle-bcirl": {
        "policy.pt": "45667c312dc3aba7a301a209ffa517127581de4c9bdea9f2661c018e2f2308ff",
        "reward.safetensors": "511fc813d99634a901b4cddc199344e394e51537cacea456822250e9a7e8f17e",
    },
    "fetch-bcirl": {
        "policy.pt": "8d562c09dbeeaf655e30c82010c5595e393aa62715ab2193e1dd75e0cab1ab81",
        "reward.safetensors": "f2512d1fe4539f730d7c4e7a990ca6ec515b04be4603152d54777f59cd522c12",
    },
    "fetch-airl": {
        "policy.pt": "0d2920ae138e6d6acc8ddead622a0774ca36b73ec4eaa565e9399d8116435ca0",
        "reward.safetensors": "b665c0f934423ae3d0163ab6ed6e05d18523a4c1b9c721166c8c69eb4eead172",
    },
    "trifinger-bcirl": {
        "policy.pt": "21963521c712039472f776b6b835a8a765d762d42e2ed1f1ac7064b8c047b6a3",
        "reward.safetensors": "2d2ba876ece746041e3e05500b1069d38376e25dfd1e5b16abc45673e7c0254f",
    },
    # the TriFinger AIRL preset's reward_feature_gain 1 -> 4 (issue 14, docs/trifinger.md)
    "trifinger-airl": {
        "policy.pt": "eff4cb01c15b6cd553ae24a4e04734a785d9f3cd2ee626936affc44217f23d53",
        "reward.safetensors": "e5c9e7c1c09895ac6d7d0b1de7960b9e666de826ec817ec379f164aaaed4cca5",
    },
    "bcirl-preset": {
        "policy.pt": "8c9ace51eab2af26fc75ac5f02926e2dc1d4a984a120c5b4f4d53c2f128b4b13",
        "reward.safetensors": "779608fdaaf69cf48ad99e7a969f096145e3c0f110a02e4d155077c04957922b",
    },
    "airl-preset": {
        "policy.pt": "13c99de2729456543e7dcadc373d363c0e2deec9ffb161f466549196ab083212",
        "reward.safetensors": "4249f9f785ed9e619727c2cc6854019f677827ee49eaaa4615b8c4fe50b76f58",
    },
    "transfers": {
        "reward": {"policy.pt": "20532243fd1abdd33d0f3463293f736218c50d972d96785920460eb8933f07df"},
        "policy+reward": {"policy.pt": "1856501797d048aedb246359f9f8196ba8f9f9caff9a031a4473ddb6c372b2f7"},
        "policy": {"distance": "0.969216764"},
    },
}


def _invoke(registry: Path, *args: str) -> dict:
    result = CliRunner().invoke(app, ["--registry", str(registry), *args, "--json"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout.strip().splitlines()[-1])


def _hashes(registry: Path, aid: str) -> dict[str, str]:
    folder = registry / aid
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.iterdir())
        if p.name in ("reward.safetensors", "policy.pt")
    }


def _learn(registry: Path, name: str) -> str:
    env, method, steps, sets = RUNS[name]
    args = [
        "learn-reward",
        "--env",
        env,
        "--method",
        method,
        "--seed",
        "3",
        "--demos",
        str(ROOT / "demos" / f"{env}.h5"),
    ]
    if steps is not None:
        args += ["--steps", str(steps)]
    for s in sets:
        args += ["--set", s]
    return _invoke(registry, *args)["id"]


#: every recorded kind of CPU: its name -> its hashes, per run
KINDS = {
    "earlier CI machines": GOLDEN,
    **{p.stem: json.loads(p.read_text()) for p in sorted((ROOT / "tests" / "golden").glob("*.json"))},
}


def _check(name: str, got: dict) -> None:
    recorded = {kind: hashes[name] for kind, hashes in KINDS.items()}
    assert got in recorded.values(), f"{name}: {json.dumps(got)} is no recorded kind's bytes ({', '.join(recorded)})"


@pytest.mark.parametrize("name", list(RUNS))
def test_seeded_learning_run_gives_the_recorded_bytes(name: str, tmp_path: Path) -> None:
    aid = _learn(tmp_path, name)
    got = _hashes(tmp_path, aid)
    assert got, f"{aid} has no artefact files"
    _check(name, got)


def test_seeded_transfers_give_the_recorded_bytes(tmp_path: Path) -> None:
    rid = _learn(tmp_path, "bcirl")
    got = {}
    for mode in ("reward", "policy+reward"):
        tid = _invoke(
            tmp_path,
            "transfer",
            "--reward",
            rid,
            "--dist",
            "test",
            "--mode",
            mode,
            "--steps",
            "320",
            "--episodes",
            "4",
            "--seed",
            "3",
        )["id"]
        got[mode] = _hashes(tmp_path, tid)
    zero = _invoke(
        tmp_path, "transfer", "--reward", rid, "--dist", "test", "--mode", "policy", "--episodes", "4", "--seed", "3"
    )
    got["policy"] = {"distance": f"{zero['metrics']['distance']:.9g}"}
    _check("transfers", got)

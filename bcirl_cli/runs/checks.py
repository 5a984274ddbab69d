"""Checks every run makes before it starts, and the process settings it runs under: one torch
thread and deterministic algorithms (the same seed gives the same bytes), the critic thread,
seeds and backends named correctly."""

from __future__ import annotations

import os

import torch
from pydantic import BaseModel

from bcirl_cli.envs import env_class
from bcirl_cli.errors import BcirlError

#: float32 copies of every parameter a run writes: the artefact's weights and exported program,
#: the policy, and a checkpoint's weights with Adam's two moments beside the one it replaces
_COPIES = 16
_OTHER_BYTES = 1 << 20  # meta.json with the curve, the program's code, the index's growth


def set_determinism(threads: int = 1) -> None:
    """One intra-op thread: the small matrices here gain nothing from more, and results repeat."""
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True, warn_only=True)
    from bcirl_cli.rl.ppo import CRITIC_THREAD_MODES, set_critic_thread

    mode = os.environ.get("BCIRL_CRITIC_THREAD", "auto")  # read here once, for every PPO update after
    if mode not in CRITIC_THREAD_MODES:
        raise BcirlError(
            f"environment variable BCIRL_CRITIC_THREAD is {mode!r}; choose one of {', '.join(CRITIC_THREAD_MODES)}"
        )
    set_critic_thread(mode)


#: seeds are stored as SQLite INTEGERs and seed torch generators: 0 <= seed < 2^63
SEED_LIMIT = 2**63


def check_seed(seed: int, field: str = "seed") -> int:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT:
        raise BcirlError(f"must be an integer with 0 <= seed < 2^63, got {seed!r}", field=field)
    return seed


def parse_seeds(text: str, field: str = "seeds") -> list[int]:
    """``"0,1,2"`` -> [0, 1, 2]: distinct seeds, each as ``check_seed`` wants it."""
    try:
        seeds = [int(part) for part in text.split(",")]
    except ValueError:
        raise BcirlError(f"wants comma-separated integer seeds such as 0,1,2, got {text!r}", field=field) from None
    if len(set(seeds)) != len(seeds):
        raise BcirlError(f"lists a seed twice: {text!r}", field=field)
    return [check_seed(s, field) for s in seeds]


def check_backend(env_id: str, backend: str, field: str = "backend") -> None:
    env_class(env_id).check_backend(backend, field)  # and the env: a clear error before any work


def _mlp(sizes: list[int]) -> int:
    return sum(a * b + b for a, b in zip(sizes, sizes[1:]))


def _params(cfg: BaseModel, *, obs_dim: int, act_dim: int, members: int = 1) -> int:
    params = 0
    for name in type(cfg).model_fields:
        value = getattr(cfg, name)
        if isinstance(value, BaseModel):  # a sub-config: ppo's policies, one per learner
            params += _params(value, obs_dim=obs_dim, act_dim=act_dim, members=members)
        elif name == "hidden" and isinstance(value, tuple):
            params += members * (_mlp([obs_dim, *value, act_dim]) + _mlp([obs_dim, *value, 1]) + act_dim)
        elif name.endswith("hidden") and isinstance(value, tuple):
            params += _mlp([obs_dim + act_dim, *value, 1])
    return params


def disk_need(cfg: BaseModel, *, obs_dim: int, act_dim: int) -> int:
    """About the bytes a run writes (``_COPIES`` float32 copies of its parameters, plus
    ``_OTHER_BYTES``), so that a disk too full for them refuses before training, not after. The
    networks are read off the config: each ``*hidden`` field an MLP from the observation (and
    action) to one output, PPO's ``hidden`` an actor and a critic for each of a population's learners."""
    members = int(getattr(cfg, "population", 1) or 1)
    return 4 * _COPIES * _params(cfg, obs_dim=obs_dim, act_dim=act_dim, members=members) + _OTHER_BYTES

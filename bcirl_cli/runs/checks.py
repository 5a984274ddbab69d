"""Checks every run makes before it starts, and the process settings it runs under: one torch
thread and deterministic algorithms (the same seed gives the same bytes), the critic thread,
seeds and backends named correctly."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import torch

from bcirl_cli.envs import env_class
from bcirl_cli.errors import BcirlError

if TYPE_CHECKING:
    pass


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

"""Shared fixtures: one torch thread everywhere, and hand-made point-mass demos."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import pytest
import torch
from demo_helpers import write_proportional_demos

# the shipped registries (rewards/study/) stay out of every test's registry, subprocesses included;
# tests/test_layers.py points BCIRL_SHIPPED at its own
os.environ["BCIRL_SHIPPED"] = "none"


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """Small batched ops gain nothing from a second thread and crawl when the cores are busy."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="session")
def proportional_demos() -> Callable[..., Path]:
    return write_proportional_demos

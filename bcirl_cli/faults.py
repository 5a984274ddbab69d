"""Deterministic fault injection for the crash tests (tests/test_faults.py), off unless asked.

``BCIRL_FAULT=NAME`` (or ``NAME:N``) makes the process SIGKILL itself the first (N-th) time it
reaches ``fault_point(NAME)``: a real kill at a chosen step, with no cleanup handlers run. The
registry marks each step of a registration with one; nothing else reads the variable.
"""

from __future__ import annotations

import os
import signal

ENV_VAR = "BCIRL_FAULT"
_hits: dict[str, int] = {}


def fault_point(name: str) -> None:
    spec = os.environ.get(ENV_VAR)
    if not spec:
        return
    want, _, nth = spec.partition(":")
    if want != name:
        return
    _hits[name] = _hits.get(name, 0) + 1
    if _hits[name] == (int(nth) if nth else 1):
        os.kill(os.getpid(), signal.SIGKILL)

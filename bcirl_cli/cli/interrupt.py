"""What an interrupted learning run tells its user: what it left on disk and the exact command
that continues it (or starts it again, and how long until its first checkpoint).

Ctrl-C (SIGINT) and ``kill`` (SIGTERM) both end a run as a ``KeyboardInterrupt``, so the runs
layer releases its checkpoint folder the same way and the message reads the disk after it."""

from __future__ import annotations

import math
import shlex
import signal
import sys
import time
from contextlib import contextmanager
from typing import Any, Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM, taken as an interrupt: the same clean-up and account as Ctrl-C (exit 143)."""


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside: SIGTERM raises ``Terminated`` (outside the main thread: left as it is)."""

    def handler(_signum: int, _frame: Any) -> None:
        raise Terminated

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: signals are not ours to take
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def command_line(*, add: str | None = None) -> str:
    """The command this process runs, as ``bcirl ...`` to paste (with ``add`` if it lacks it)."""
    args = sys.argv[1:]
    if add is not None and add not in args:
        args = [*args, add]
    return shlex.join(["bcirl", *args])


class Pace:
    """How far this process's run got and how fast, fed from its progress callback."""

    def __init__(self) -> None:
        self.start = self.at = time.perf_counter()
        self.first: int | None = None  # the first iteration this process ran (after a resume: not 0)
        self.iteration = 0  # iterations done, counting those a resumed checkpoint held

    def __call__(self, it: int) -> None:
        if self.first is None:
            self.first = it
        self.iteration, self.at = it + 1, time.perf_counter()

    def feeding(self, progress: Any) -> Any:
        """``progress`` (a loop's callback), telling this pace each iteration first."""

        def both(it: int, n: int, steps: int, stats: dict[str, float]) -> None:
            self(it)
            progress(it, n, steps, stats)

        return both

    @property
    def seconds_per_iteration(self) -> float | None:
        done = 0 if self.first is None else self.iteration - self.first
        return (self.at - self.start) / done if done else None


def _seconds(s: float) -> str:
    return f"{s:,.0f} s" if s < 120 else f"{s / 60:,.1f} min"


def first_checkpoint_words(cfg: Any, pace: Pace) -> str:
    """When a run of ``cfg`` takes its first checkpoint, at the pace seen so far."""
    every, seconds = cfg.checkpoint_interval, getattr(cfg, "checkpoint_seconds", None)
    rule = f"every {every:,} iterations" + (f" and every {seconds:g} s" if seconds is not None else "")
    per = pace.seconds_per_iteration
    if per is None:
        return f"checkpoints come {rule}; no iteration had ended yet"
    first = every if seconds is None else min(every, max(1, math.ceil(seconds / per)))
    return f"checkpoints come {rule}: at this pace the first is after iteration {first:,}, {_seconds(first * per)} in"


def learn_words(registry: Any, plan: Any, pace: Pace) -> str:
    """The account of an interrupted ``learn-reward`` (after the verb): how far it got, what is on
    disk, and the command that goes on from there."""
    from bcirl_cli.runs.learn import checkpoint_on_disk

    got = f"at iteration {pace.iteration:,} of {plan.iterations:,}" if pace.first is not None else "in iteration 1"
    head = f"{got}, {_seconds(time.perf_counter() - pace.start)} in: nothing was registered"
    found = checkpoint_on_disk(registry, plan)
    if found is not None:
        it, path = found
        return (
            f"{head}; the checkpoint of iteration {it:,} is on disk ({path}); "
            f"to continue from it, run:\n  {command_line(add='--resume')}"
        )
    return (
        f"{head}, and no checkpoint is on disk ({first_checkpoint_words(plan.cfg, pace)}); "
        f"to start again, run:\n  {command_line()}"
    )


def learn_start_note(registry: Any, plan: Any, *, resume: bool) -> str | None:
    """Said before a run starts: a checkpoint a killed run left (and how to continue it), or,
    with ``--resume``, the one it continues or that there is none."""
    from bcirl_cli.runs.learn import checkpoint_on_disk

    found = checkpoint_on_disk(registry, plan)
    if resume:
        if found is None:
            return "no checkpoint to resume: running from the start"
        return f"resuming from the checkpoint of iteration {found[0]:,} ({found[1]})"
    if found is None:
        return None
    return (
        f"note: a killed run of this same run left a checkpoint at iteration {found[0]:,}; "
        f"to continue it instead, run: {command_line(add='--resume')}"
    )

"""What the CLI's commands share: the consoles, the common options, and how a result, a
progress bar and an interruption are shown. Every command module imports these; none imports
another command module, so there is no import circle."""

from __future__ import annotations

import json
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

out = Console()
err = Console(stderr=True)

EnvOpt = typer.Option(
    ..., "--env", help="pointmass | pointmass-obstacle | fetch | trifinger | gym:ID (any gymnasium env)"
)
EnvKwargsOpt = typer.Option(
    None,
    "--env-kwargs",
    help="KEY=VALUE passed to gymnasium.make for a gym:ID env; repeatable or comma-separated (g=15,m=1.5)",
)
SeedOpt = typer.Option(0, "--seed", help="random seed (same seed, same result on CPU)")
JsonOpt = typer.Option(False, "--json", metavar="", help="print one JSON object on stdout")


def env_name(env: str, env_kwargs: Optional[list[str]]) -> str:
    from bcirl_cli.envs.gym_env import canonical_env

    return canonical_env(env, env_kwargs or ())


def registry_root(ctx: typer.Context) -> Path:
    return ctx.obj["registry"]


def emit(as_json: bool, payload: dict[str, Any], table: Table | None = None) -> None:
    if as_json:
        sys.stdout.write(json.dumps(payload, default=str) + "\n")
    elif table is not None:
        from bcirl_cli.cli.plain import print_table

        print_table(out, table)


@contextmanager
def progress_bar(description: str, total: int, *, quiet: bool = False) -> Iterator[Any]:
    """A rich progress bar on stderr (off a terminal: log lines, ``cli.plain``); yields a
    callback(completed, fields, steps)."""
    from bcirl_cli.cli.plain import LogProgress, plain

    progress: Any = (
        LogProgress(err)
        if plain(err) and not quiet
        else Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total}"),
            TextColumn("{task.fields[info]}"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=err,
            disable=quiet,
            transient=False,
        )
    )
    with progress:
        task = progress.add_task(description, total=total, info="")
        start = time.perf_counter()
        first: list[tuple[float, int]] = []  # (time, steps) of the first update: a resume's count starts there
        last: dict[str, float] = {}  # an evaluation's number stays shown until the next one

        def update(completed: int, info: dict[str, float], steps: int) -> None:
            now = time.perf_counter()
            if not first:
                first.append((start, 0) if completed <= 1 else (now, steps))
            t0, s0 = first[0]
            last.update(info)
            text = "  ".join(f"{k} {v:.3f}" for k, v in last.items())
            if now > t0:
                text += f"  {(steps - s0) / (now - t0):,.0f} env steps/s"
            progress.update(task, completed=completed, info=text)

        yield update


#: the stats a progress bar shows, and their labels: the training rollouts' own numbers (the
#: registered metrics are a separate deterministic evaluation, printed at the end)
SHOWN = {"bc_loss": "bc loss", "loss": "loss", "train_distance": "rollout dist", "eval_distance": "eval dist"}


def shown(stats: dict[str, float]) -> dict[str, float]:
    return {label: stats[k] for k, label in SHOWN.items() if k in stats}


def final_eval_words(plan: Any) -> str:
    episodes = getattr(plan.cfg, "eval_episodes", None)
    return (
        f"of {episodes} deterministic train-distribution episodes after training"
        if episodes
        else "those of the method's own final step"
    )


@contextmanager
def interrupted(*, resume_hint: bool, words: Callable[[], str] | None = None) -> Iterator[None]:
    """Ctrl-C or SIGTERM: say what was kept (nothing half-registered; a resumable checkpoint if one
    was taken). ``words()``: the command's own account of it (``cli.interrupt``), read then."""
    from bcirl_cli.cli.interrupt import Terminated, sigterm_as_interrupt

    try:
        with sigterm_as_interrupt():
            yield
    except KeyboardInterrupt as e:
        verb = "terminated" if isinstance(e, Terminated) else "interrupted"
        if words is not None:
            text = f"{verb} {words()}"
        else:
            how = (
                "the last checkpoint is kept: rerun the same command with --resume to continue"
                if resume_hint
                else "rerun the same command to start it again"
            )
            text = f"{verb}: nothing was registered; {how}"
        err.print(text, highlight=False, soft_wrap=True)
        raise typer.Exit(143 if isinstance(e, Terminated) else 130) from None


def metrics_table(title: str, rows: dict[str, Any]) -> Table:
    table = Table(title=title)
    table.add_column("field")
    table.add_column("value")
    from bcirl_cli.cli.metrics import value_text

    for k, v in rows.items():
        table.add_row(k, value_text(k, v))
    return table

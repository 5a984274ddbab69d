"""``bcirl sweep``, and the live board of runs it (and ``reproduce --backend ray``) shows on stderr."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Callable, Hashable, Optional

import typer
from rich.console import Console, Group
from rich.live import Live
from rich.progress_bar import ProgressBar
from rich.table import Table
from rich.text import Text

from bcirl_cli.cli.plain import EVERY_ENV
from bcirl_cli.methods import method_choices

BackendOpt = typer.Option("serial", "--backend", help="where the runs execute: serial (this process) | ray")
AddressOpt = typer.Option(
    None,
    "--address",
    help="ray: address of an existing Ray cluster (default: start a "
    "local Ray); its nodes need bcirl installed, not a shared filesystem",
)
NumCpusOpt = typer.Option(None, "--num-cpus", help="ray: CPUs of the local Ray, one run each (default: the machine's)")
StackOpt = typer.Option(
    False,
    "--stack",
    metavar="",
    help="serial: runs that differ only in their seed go side by side "
    "as one computation (each run's bytes the same; a stack keeps no checkpoints)",
)

_STATE_STYLE = {"queued": "dim", "running": "yellow", "done": "green", "reused": "cyan", "failed": "red"}


class RunBoard:
    """Every run's state (queued / running / done / reused / failed), env steps, elapsed time and
    latest stats, as a live table; rows appear with a backend's ``queued`` events. A file gets a
    line per start, finish or failure, and a running run's line every ``BCIRL_PROGRESS_SECONDS``."""

    def __init__(self, console: Console, title: str, *, quiet: bool = False, every: float | None = None) -> None:
        self.console, self.title, self.quiet = console, title, quiet
        self.every = float(os.environ.get(EVERY_ENV, "30")) if every is None else every
        self.rows: dict[Hashable, dict[str, Any]] = {}
        self.start = time.perf_counter()
        self._live = Live(get_renderable=self._render, console=console, refresh_per_second=2, transient=False)

    def __enter__(self) -> "RunBoard":
        if not self.quiet and self.console.is_terminal:  # a file (a log, CI) gets a line per change instead
            self._live.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._live.is_started:
            self._live.stop()
        elif not self.quiet:
            self.console.print(self._summary(), highlight=False, soft_wrap=True)

    def __call__(self, ev: Any) -> None:
        """A ``backends.RunEvent``."""
        row = self.rows.setdefault(
            ev.key,
            {"label": ev.label, "state": "queued", "steps": 0, "total": ev.total, "info": "", "t0": None, "t1": None},
        )
        row.setdefault("said", -float("inf"))
        now = time.perf_counter()
        if ev.event in ("start", "progress") and row["t0"] is None:
            row["state"], row["t0"] = "running", now
        if ev.event == "progress":
            row["steps"] = ev.steps
            row["info"] = "  ".join(f"{k} {v:.3f}" for k, v in ev.stats.items() if k in SHOWN)
        elif ev.event == "done":
            row.update(state="reused" if ev.reused else "done", steps=ev.total, info=ev.artefact_id or "", t1=now)
        elif ev.event == "failed":
            row.update(state="failed", info=ev.error, t1=now)
        due = ev.event in ("start", "done", "failed") or (ev.event == "progress" and now - row["said"] >= self.every)
        if due and not self.quiet and not self.console.is_terminal:
            row["said"] = now
            parts = (f"{row['steps']:,}/{row['total']:,} env steps", self._elapsed(row, now), row["info"])
            self.console.print(
                f"{row['state']:7} {row['label']}: " + ", ".join(p for p in parts if p), highlight=False, soft_wrap=True
            )

    @staticmethod
    def _elapsed(row: dict[str, Any], now: float) -> str:
        return "" if row["t0"] is None else f"{(row['t1'] or now) - row['t0']:,.0f} s"

    def _summary(self) -> Text:
        counts = {s: sum(r["state"] == s for r in self.rows.values()) for s in _STATE_STYLE}
        return Text(
            f"{self.title}: "
            + ", ".join(f"{n} {s}" for s, n in counts.items() if n)
            + f"  ({time.perf_counter() - self.start:,.0f} s)",
            style="bold",
        )

    def _render(self) -> Any:
        rows = list(self.rows.values())
        room = max(3, self.console.height - 6)
        order = {"running": 0, "failed": 1, "queued": 2, "done": 3, "reused": 4}
        shown = sorted(rows, key=lambda r: order[r["state"]])[:room] if len(rows) > room else rows
        table = Table(box=None, pad_edge=False, show_header=True, header_style="bold")
        table.add_column("run", no_wrap=True, overflow="ellipsis")
        for col, width in (("state", 7), ("env steps", 15), ("", 16), ("elapsed", 7)):
            table.add_column(col, no_wrap=True, min_width=width)
        table.add_column("latest")
        now = time.perf_counter()
        for r in shown:
            elapsed = self._elapsed(r, now)
            bar = ProgressBar(
                total=max(r["total"], 1),
                completed=r["steps"] if r["total"] else (1 if r["state"] in ("done", "reused") else 0),
                width=16,
            )
            table.add_row(
                r["label"],
                Text(r["state"], style=_STATE_STYLE[r["state"]]),
                f"{r['steps']:,}/{r['total']:,}",
                bar,
                elapsed,
                r["info"],
            )
        more = [Text(f"... and {len(rows) - len(shown)} more", style="dim")] if len(shown) < len(rows) else []
        return Group(self._summary(), table, *more)

    def reproduce_event(self, ev: Any) -> None:
        """A ``reproduce.ReproduceEvent``: its run's event, or a message."""
        from bcirl_cli.runs.jobs import RunEvent

        if ev.run is None:
            if ev.message:
                self.console.print(ev.message, highlight=False)
            return
        self(
            RunEvent(
                ev.event,
                ev.index,
                ev.run.label,
                steps=ev.run_steps,
                total=ev.run.steps,
                stats=ev.stats,
                artefact_id=ev.artefact_id,
                reused=ev.reused,
                error=ev.error,
            )
        )


#: the training stats a board row shows
SHOWN = ("bc_loss", "loss", "train_distance", "eval_distance")


def sweep_command(*, env_opt: Any, env_kwargs_opt: Any, json_opt: Any) -> Callable[..., None]:
    """``bcirl sweep``, with the options cli.py shares among its commands (passed in, not imported:
    cli.py may be running as ``__main__``)."""

    def sweep_cmd(
        ctx: typer.Context,
        env: str = env_opt,
        env_kwargs: Optional[list[str]] = env_kwargs_opt,
        method: str = typer.Option("bcirl", "--method", help=method_choices()),
        grid: Optional[list[str]] = typer.Option(
            None,
            "--grid",
            help="KEY=V1,V2,...: one axis of the grid (the runs "
            "are every combination of the axes, times the seeds); repeatable",
        ),
        seeds: str = typer.Option("0", "--seeds", help="comma-separated seeds, each point run once per seed"),
        overrides: Optional[list[str]] = typer.Option(
            None, "--set", help="KEY=VALUE: a setting of every run (dotted for nested: ppo.epochs=2); repeatable"
        ),
        steps: Optional[int] = typer.Option(None, "--steps", help="env steps of reward learning (default: preset)"),
        demos: Optional[Path] = typer.Option(
            None, "--demos", help="HDF5 demos (default: demos/ENV.h5 in the working folder, else the shipped ones)"
        ),
        env_backend: str = typer.Option("torch", "--env-backend", help="env backend: torch | pybullet (reach tasks)"),
        backend: str = BackendOpt,
        address: Optional[str] = AddressOpt,
        num_cpus: Optional[int] = NumCpusOpt,
        stack: bool = StackOpt,
        as_json: bool = json_opt,
    ) -> None:
        """Learn a reward at every point of a grid of settings (x seeds); rerun to resume."""
        from bcirl_cli.cli.common import emit, env_name, err, registry_root
        from bcirl_cli.registry.core import Registry
        from bcirl_cli.runs import checks
        from bcirl_cli.runs.backends import make_backend
        from bcirl_cli.runs.jobs import RunEvent
        from bcirl_cli.runs.sweep import plan_sweep, sweep

        checks.set_determinism()
        runner = make_backend(backend, address=address, num_cpus=num_cpus, stack=stack)
        env = env_name(env, env_kwargs)
        # every point planned and checked before anything is written
        plan = plan_sweep(
            env_id=env,
            method=method,
            grid=grid or (),
            seeds=checks.parse_seeds(seeds),
            overrides=overrides or (),
            steps=steps,
            demos_path=demos,
            backend=env_backend,
        )
        title = f"sweep {method} on {env}: {len(plan.points)} runs ({runner.name})"
        with runner, Registry(registry_root(ctx)) as registry:  # ray: Ray starts before the registry opens
            registry.preflight()
            if demos is None:  # your own demos/ENV.h5 in the working folder, else the shipped ones
                from bcirl_cli.runs.collect import default_demos, demos_choice

                err.print(demos_choice(env, default_demos(env)), highlight=False, soft_wrap=True)
            try:
                with RunBoard(err, title, quiet=as_json) as board:
                    for i, p in enumerate(plan.points):  # every run shown from the start
                        board(RunEvent("queued", i, p.label, total=p.steps))
                    outcome = sweep(plan, registry=registry, backend=runner, emit=board)
            except KeyboardInterrupt:
                err.print(
                    "interrupted: finished runs are registered; rerun the same command to resume", highlight=False
                )
                raise typer.Exit(130) from None
            metas = [registry.get(r.artefact_id) for r in outcome.runs]
        keys = [k for k, _ in plan.axes]
        shown = list(dict.fromkeys(k for m in metas for k in m.metrics if not k.endswith("_se")))[:4]
        rows = [
            {
                "id": m.id,
                "seed": p.seed,
                "settings": dict(s.split("=", 1) for s in p.settings),
                "reused": r.reused,
                "metrics": m.metrics,
            }
            for p, r, m in zip(plan.points, outcome.runs, metas)
        ]
        table = Table(title=f"sweep: {method} on {env}")
        for col in (*keys, "seed", "id", "run", *shown):
            table.add_column(col)
        for row in rows:
            table.add_row(
                *(row["settings"][k] for k in keys),
                str(row["seed"]),
                row["id"],
                "reused" if row["reused"] else "made",
                *("-" if row["metrics"].get(k) is None else f"{row['metrics'][k]:.4f}" for k in shown),
            )
        made = sum(not r.reused for r in outcome.runs)
        emit(as_json, {"env": env, "method": method, "runs": rows, "made": made, "reused": len(rows) - made}, table)
        if not as_json:
            err.print(f"{made} runs made, {len(rows) - made} reused", highlight=False)

    return sweep_cmd

"""``bcirl report`` and ``bcirl reproduce``: the paper's tables, claims and figures, and the runs
behind them. Registered on the main app by ``bcirl_cli.cli.app``, whose consoles and helpers they use."""

from __future__ import annotations

import sys
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any, Optional

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import method_choices
from bcirl_cli.report.names import TABLE_FIGURES
from bcirl_cli.util import is_gym


def report_cmd(
    ctx: typer.Context,
    table: Optional[str] = typer.Option(
        None,
        "--table",
        help="pointmass | pointmass-obstacle | reach | reach-adapt | reach-lr | reach-demos | trifinger",
    ),
    fmt: str = typer.Option("rich", "--format", help="rich | markdown | latex | csv | json (tables)"),
    figure: Optional[str] = typer.Option(
        None,
        "--figure",
        help="reward | rollouts | curves | frames | table; with --table: "
        "table, probes (every learner's reward probe), or reward | "
        "rollouts | curves of every column",
    ),
    reward: Optional[str] = typer.Option(None, "--reward", help="reward id for --figure"),
    transfer: Optional[str] = typer.Option(None, "--transfer", help="transfer id for --figure (rollouts, curves)"),
    out_path: Optional[Path] = typer.Option(
        None, "--out", help="table: file to write; figure: folder (default figures/)"
    ),
    claims: bool = typer.Option(
        False,
        "--claims",
        metavar="",
        help="check the paper's claims on the registry's runs (with --table: that table's claims)",
    ),
) -> None:
    """The paper's tables, claims and figures from what the registry holds."""
    from bcirl_cli.cli.common import env_name, err, registry_root

    if claims and figure is not None:
        raise BcirlError("report: --claims and --figure do not go together")
    per_table = figure in TABLE_FIGURES and table is not None  # a panel or line per column (or learner)
    if per_table and (reward or transfer):
        raise BcirlError(f"report: --figure {figure} draws either --table NAME's columns or one --reward/--transfer")
    if not claims and figure != "table" and not per_table and (table is None) == (figure is None):
        raise BcirlError("report: give exactly one of --table NAME, --figure NAME or --claims")
    if figure in ("table", "probes") and table is None:
        raise BcirlError(f"report: --figure {figure} draws the table named by --table NAME")
    from bcirl_cli.registry.shipped import open_layered

    with open_layered(registry_root(ctx), create=False) as registry:
        if claims:
            from bcirl_cli.report.claims import check_claims, render_claims
            from bcirl_cli.report.tables import FORMATS

            if fmt not in FORMATS:
                raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")
            if fmt == "rich" and out_path is None:
                from bcirl_cli.cli.common import out
                from bcirl_cli.cli.plain import plain

                fmt = "markdown" if plain(out) else fmt  # off a terminal: a line per claim, no width
            text = render_claims(check_claims(registry, table=table), fmt)
            if out_path is not None:
                out_path.parent.mkdir(parents=True, exist_ok=True)
                out_path.write_text(text)
                err.print(f"wrote {out_path}", highlight=False)
            else:
                sys.stdout.write(text)
            return
        if table is not None and is_gym(table):  # a gym env's table, from its transfers
            from bcirl_cli.report.gym_table import register_from_registry

            table = register_from_registry(registry, env_name(table, None))
        if table is not None and figure is None:
            from bcirl_cli.report.tables import FORMATS, build_table

            if fmt not in FORMATS:
                raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")
            _output_table(build_table(registry, table), fmt, out_path, print_too=False)
            return
        if per_table:
            from bcirl_cli.report.table_figures import table_figure as column_figure

            assert figure is not None and table is not None
            for p in column_figure(figure, registry=registry, table=table, out_dir=out_path or Path("figures")):
                sys.stdout.write(f"{p}\n")
            return
        if figure == "table":  # the table as a bar chart
            from bcirl_cli.report.table_figure import table_figure
            from bcirl_cli.report.tables import build_table

            assert table is not None
            for p in table_figure(build_table(registry, table), out_path or Path("figures")):
                sys.stdout.write(f"{p}\n")
            return
        from bcirl_cli.report.figures import make_figure

        assert figure is not None
        paths = make_figure(
            figure, registry=registry, reward_id=reward, transfer_id=transfer, out_dir=out_path or Path("figures")
        )
    for p in paths:
        sys.stdout.write(f"{p}\n")


def reproduce_command(*, env_kwargs_opt: Any) -> Any:
    """``reproduce``, with the option it shares with the other commands."""

    def reproduce_cmd(
        ctx: typer.Context,
        table: str = typer.Option(
            "pointmass",
            "--table",
            help="pointmass | pointmass-obstacle | reach | reach-adapt | reach-lr | reach-demos | trifinger",
        ),
        env: Optional[str] = typer.Option(None, "--env", help="reproduce a table for a gymnasium env (gym:ID) instead"),
        env_kwargs: Optional[list[str]] = env_kwargs_opt,
        transfer_kwargs: Optional[list[str]] = typer.Option(
            None,
            "--transfer-kwargs",
            help="with --env gym:ID, a distribution to transfer to, as KEY=VALUE[,KEY=VALUE]; repeatable",
        ),
        methods: Optional[str] = typer.Option(
            None, "--methods", help="comma-separated, from " + method_choices("reward") + " (default: the table's)"
        ),
        seeds: int = typer.Option(3, "--seeds", help="seeds 0..N-1 per method"),
        steps_scale: float = typer.Option(1.0, "--steps-scale", help="multiply every run's env-step budget"),
        demos: Optional[Path] = typer.Option(
            None,
            "--demos",
            help="HDF5 demos (default: demos/ENV.h5 in the "
            "working folder, else the shipped ones; recorded there if neither)",
        ),
        episodes: int = typer.Option(100, "--episodes", help="evaluation episodes per transfer run"),
        fmt: str = typer.Option("rich", "--format", help="rich | markdown | latex | csv | json"),
        out_path: Optional[Path] = typer.Option(None, "--out", help="also write the table to this file"),
        backend: str = typer.Option("serial", "--backend", help="where the runs execute: serial (this process) | ray"),
        address: Optional[str] = typer.Option(
            None, "--address", help="ray: an existing cluster (default: a local Ray)"
        ),
        num_cpus: Optional[int] = typer.Option(None, "--num-cpus", help="ray: CPUs of the local Ray (default: all)"),
        stack: bool = typer.Option(
            False,
            "--stack",
            metavar="",
            help="serial: each run's seeds side by side as one "
            "computation (the same bytes; a stack keeps no checkpoints)",
        ),
    ) -> None:
        """Run (or reuse) every run a paper table needs, then print the table. Rerun to resume."""
        from bcirl_cli.cli.common import env_name, err, registry_root
        from bcirl_cli.registry.core import Registry
        from bcirl_cli.report.tables import FORMATS, build_table
        from bcirl_cli.runs import checks
        from bcirl_cli.runs.backends import make_backend
        from bcirl_cli.runs.reproduce import ReproduceEvent, reproduce

        if fmt not in FORMATS:
            raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")
        checks.set_determinism()
        runner = make_backend(backend, address=address, num_cpus=num_cpus, stack=stack)
        if env is not None:  # a gym env's table: Train, Eval (train) and a row per --transfer-kwargs
            from bcirl_cli.report.gym_table import plan_gym_table

            table = plan_gym_table(env_name(env, env_kwargs), transfer_kwargs or ())
        elif env_kwargs or transfer_kwargs:
            raise BcirlError("--env-kwargs and --transfer-kwargs need --env gym:ID")
        wanted = [m.strip() for m in methods.split(",") if m.strip()] if methods is not None else None
        from bcirl_cli.cli.plain import LogProgress, plain

        progress: Any = (
            LogProgress(err, unit="env step")
            if plain(err)
            else Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                TextColumn("{task.percentage:>5.1f}%"),
                TextColumn("{task.fields[info]}"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=err,
            )
        )
        tasks: list[Any] = []  # the bar appears with the first run: a refusal before it prints one line only

        def on_event(ev: ReproduceEvent) -> None:
            if ev.event == "demos":
                progress.console.print(ev.message, highlight=False)
                return
            if ev.run is None or ev.event in ("queued", "failed"):
                return
            info = f"run {ev.index + 1}/{ev.runs}"
            if ev.event == "done":
                progress.console.print(
                    f"{'reused' if ev.reused else 'registered'} {ev.artefact_id}: {ev.run.label}", highlight=False
                )
            elif "train_distance" in ev.stats:
                info += f"  dist {ev.stats['train_distance']:.3f}"
            if not tasks:
                tasks.append(progress.add_task(f"reproduce {table}", total=None, info=""))
            progress.update(
                tasks[0], total=max(ev.steps_total, 1), completed=ev.steps_done, info=info, description=ev.run.label
            )

        display: AbstractContextManager[Any] = progress  # a bar, or a board of runs side by side
        events = on_event
        if runner.name == "ray":  # runs side by side: a row each, not one bar
            from bcirl_cli.cli.sweep import RunBoard

            display = board = RunBoard(err, f"reproduce {table} on ray")
            events = board.reproduce_event
        try:
            with runner, Registry(registry_root(ctx)) as registry, display:
                registry.preflight()
                outcome = reproduce(
                    registry=registry,
                    table=table,
                    methods=wanted,
                    seeds=seeds,
                    steps_scale=steps_scale,
                    demos_path=demos,
                    episodes=episodes,
                    progress=events,
                    backend=runner,
                )
                assembled = build_table(
                    registry,
                    table,
                    methods=outcome.methods,
                    reward_ids=outcome.rewards.values(),
                    transfer_ids=outcome.transfers.values(),
                )
        except KeyboardInterrupt:
            err.print("interrupted: finished runs are registered; rerun the same command to resume")
            raise typer.Exit(130) from None
        err.print(f"{len(outcome.created)} runs made, {len(outcome.reused)} reused", highlight=False)
        _output_table(assembled, fmt, out_path, print_too=True)

    return reproduce_cmd


def _output_table(assembled: Any, fmt: str, out_path: Optional[Path], *, print_too: bool) -> None:
    """The table to ``out_path`` (if given) and to stdout (if not, or ``print_too``)."""
    from bcirl_cli.cli.common import err, out
    from bcirl_cli.report.tables import render, rich_table

    if out_path is not None:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        out_path.write_text(render(assembled, fmt))
        err.print(f"wrote {out_path}", highlight=False)
        if not print_too:
            return
    from bcirl_cli.cli.plain import plain

    if fmt == "rich" and plain(out):  # off a terminal: one line per row, whatever the width
        sys.stdout.write(render(assembled, "markdown"))
    elif fmt == "rich":
        out.print(rich_table(assembled))
    else:
        sys.stdout.write(render(assembled, fmt))

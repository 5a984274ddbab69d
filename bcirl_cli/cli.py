"""The `bcirl` command line: parse options, call bcirl_cli.pipeline, present the result.

Results go to stdout (a rich table, or one JSON object with --json); progress and logs go to
stderr. Bad input raises BcirlError, which ``main`` turns into one line and exit code 2.
"""

from __future__ import annotations

import json
import os
import sqlite3
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from bcirl_cli.errors import BcirlError

app = typer.Typer(
    name="bcirl",
    help="Learn reward functions from demonstrations that generalise (BC-IRL and baselines).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
out = Console()
err = Console(stderr=True)

EnvOpt = typer.Option(..., "--env", help="pointmass | pointmass-obstacle | fetch | trifinger | gym:ID (any gymnasium env)")
EnvKwargsOpt = typer.Option(None, "--env-kwargs", help="KEY=VALUE passed to gymnasium.make for a gym:ID env; repeatable "
                            "or comma-separated (g=15,m=1.5)")
SeedOpt = typer.Option(0, "--seed", help="random seed (same seed, same result on CPU)")
JsonOpt = typer.Option(False, "--json", metavar="", help="print one JSON object on stdout")


def _env_name(env: str, env_kwargs: Optional[list[str]]) -> str:
    from bcirl_cli.envs.gym_env import canonical_env

    return canonical_env(env, env_kwargs or ())


def _registry_root(ctx: typer.Context) -> Path:
    return ctx.obj["registry"]


@app.callback()
def _main(
    ctx: typer.Context,
    registry: Path = typer.Option(
        Path("rewards"), "--registry", envvar="BCIRL_HOME", help="registry root (env BCIRL_HOME)"
    ),
) -> None:
    ctx.obj = {"registry": registry}


def _emit(as_json: bool, payload: dict[str, Any], table: Table | None = None) -> None:
    if as_json:
        sys.stdout.write(json.dumps(payload, default=str) + "\n")
    elif table is not None:
        out.print(table)


@contextmanager
def _progress(description: str, total: int, *, quiet: bool = False) -> Iterator[Any]:
    """A rich progress bar on stderr; yields a callback(completed, fields, steps)."""
    progress = Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
        TextColumn("{task.fields[info]}"), TimeElapsedColumn(), TimeRemainingColumn(),
        console=err, disable=quiet, transient=False,
    )
    with progress:
        task = progress.add_task(description, total=total, info="")
        start = time.perf_counter()
        last: dict[str, float] = {}  # an evaluation's number stays shown until the next one

        def update(completed: int, info: dict[str, float], steps: int) -> None:
            rate = steps / max(time.perf_counter() - start, 1e-9)
            last.update(info)
            text = "  ".join(f"{k} {v:.3f}" for k, v in last.items()) + f"  {rate:,.0f} steps/s"
            progress.update(task, completed=completed, info=text)

        yield update


#: the stats a progress bar shows, and their labels: the training rollouts' own numbers (the
#: registered metrics are a separate deterministic evaluation, printed at the end)
_SHOWN = {"bc_loss": "bc loss", "loss": "loss", "train_distance": "rollout dist", "eval_distance": "eval dist"}


def _shown(stats: dict[str, float]) -> dict[str, float]:
    return {label: stats[k] for k, label in _SHOWN.items() if k in stats}


def _final_eval_words(plan: Any) -> str:
    episodes = getattr(plan.cfg, "eval_episodes", None)
    return (f"of {episodes} deterministic train-distribution episodes after training" if episodes
            else "those of the method's own final step")


@contextmanager
def _interrupted(*, resume_hint: bool) -> Iterator[None]:
    """Ctrl-C: say what was kept (nothing half-registered; a resumable checkpoint if one was taken)."""
    try:
        yield
    except KeyboardInterrupt:
        how = ("the last checkpoint is kept: rerun the same command with --resume to continue"
               if resume_hint else "rerun the same command to start it again")
        err.print(f"interrupted: nothing was registered; {how}", highlight=False, soft_wrap=True)
        raise typer.Exit(130)


def _metrics_table(title: str, rows: dict[str, Any]) -> Table:
    table = Table(title=title)
    table.add_column("field")
    table.add_column("value")
    for k, v in rows.items():
        table.add_row(k, f"{v:.4f}" if isinstance(v, float) else str(v))
    return table


@app.command("collect-demos")
def collect_demos_cmd(
    ctx: typer.Context,
    env: str = EnvOpt,
    env_kwargs: Optional[list[str]] = EnvKwargsOpt,
    num: int = typer.Option(4, "--num", help="episodes to record"),
    seed: int = SeedOpt,
    out_path: Optional[Path] = typer.Option(None, "--out", help="HDF5 file (default demos/ENV.h5)"),
    backend: str = typer.Option("torch", "--backend", help="env backend: torch | pybullet (reach tasks) | sync | async (gym:ID)"),
    overrides: Optional[list[str]] = typer.Option(
        None, "--set", help="KEY=VALUE: change one setting of the expert's preset (ppo.lr=1e-3); repeatable"),
    as_json: bool = JsonOpt,
) -> None:
    """Train (or reuse a cached) expert PPO on the hand-engineered reward; record demos to HDF5."""
    from bcirl_cli import pipeline

    pipeline.set_determinism()
    env = _env_name(env, env_kwargs)
    plan = pipeline.prepare_collect(env, num=num, seed=seed, out=out_path, cache_dir=_registry_root(ctx) / "experts",
                                    backend=backend, overrides=overrides or ())
    target = plan.out
    with _progress(f"expert PPO on {env}", plan.iterations, quiet=as_json) as bar:
        demo_set = pipeline.collect_demos(plan, progress=lambda it, n, steps, st: bar(it + 1, _shown(st), steps))
    payload = {"path": str(target), "sha256": demo_set.sha256, **demo_set.attrs.model_dump(exclude={"expert"})}
    _emit(as_json, payload, _metrics_table(f"demos written to {target}", payload))


@app.command("learn-reward")
def learn_reward_cmd(
    ctx: typer.Context,
    env: str = EnvOpt,
    env_kwargs: Optional[list[str]] = EnvKwargsOpt,
    method: str = typer.Option("bcirl", "--method", help="bcirl | airl | gail | gcl | maxent | firl | bc | bcirl-mpc"),
    demos: Optional[Path] = typer.Option(None, "--demos", help="HDF5 demos (default demos/ENV.h5), or "
                                         "minari:DATASET_ID (a locally installed Minari dataset)"),
    steps: Optional[int] = typer.Option(None, "--steps", help="env steps of reward learning (default: preset)"),
    seed: int = SeedOpt,
    inner_updates: Optional[int] = typer.Option(None, "--inner-updates", help="bcirl: K differentiable PPO updates per reward step"),
    backend: str = typer.Option("torch", "--backend", help="env backend: torch | pybullet (reach tasks)"),
    overrides: Optional[list[str]] = typer.Option(
        None, "--set", help="KEY=VALUE: change one setting of the preset (dotted for nested: ppo.lr=3e-4); repeatable"),
    variant: Optional[str] = typer.Option(
        None, "--variant", help="a named variant of the method (e.g. airl: executed-logprob; gcl: mixture-proposal); "
                                "--set applies on top"),
    resume: bool = typer.Option(False, "--resume", metavar="", help="continue the last checkpoint a killed run of this same run left"),
    seeds: Optional[str] = typer.Option(
        None, "--seeds", help="several seeds in one process, e.g. 0,1,2, each its own artefact (bcirl: side by "
                              "side as one batched computation, with each seed's single-run bytes); replaces --seed"),
    as_json: bool = JsonOpt,
) -> None:
    """Learn a reward from demonstrations and register it as r<N> (bc: a policy, p<N>)."""
    from bcirl_cli import pipeline
    from bcirl_cli.registry import Registry

    pipeline.set_determinism()
    if variant is not None:
        from bcirl_cli.variants import variant as named_variant

        overrides = [*named_variant(method, variant).settings, *(overrides or ())]
    env = _env_name(env, env_kwargs)
    from bcirl_cli.minari_io import is_minari

    if is_minari(demos):  # converted once into the registry's demos/ folder, then read like any file
        from bcirl_cli.minari_io import materialise

        pipeline.prepare_learn(env_id=env, method=method, demos_path=pipeline.default_demos(env), steps=steps,
                               seed=seed, inner_updates=inner_updates, overrides=overrides or (), backend=backend,
                               check_demos=False)  # every other input first: a bad one writes nothing
        demos = materialise(_registry_root(ctx), str(demos), env=env)
    plan = pipeline.prepare_learn(env_id=env, method=method, demos_path=demos, steps=steps, seed=seed,
                                  inner_updates=inner_updates, overrides=overrides or (), backend=backend)
    if seeds is not None:
        from bcirl_cli.cli_seeds import learn_seeds

        return learn_seeds(ctx, plan, seeds, resume=resume, as_json=as_json)
    with Registry(_registry_root(ctx)) as registry:
        registry.preflight()  # a damaged or read-only index fails here, not after the training
        if not resume:
            left = pipeline.pending_checkpoint(registry, plan)
            if left is not None:
                err.print(f"note: a killed run of this same run left a checkpoint at iteration {left}; "
                          "add --resume to continue it", highlight=False, soft_wrap=True)
        with _interrupted(resume_hint=True), _progress(f"{method} on {env}", plan.iterations, quiet=as_json) as bar:
            outcome = pipeline.learn_reward(
                plan, registry=registry, resume=resume,
                progress=lambda it, n, s, st: bar(it + 1, _shown(st), s),
            )
    if resume:
        err.print("resumed from iteration {}".format(outcome.resumed_from) if outcome.resumed_from is not None
                  else "no checkpoint to resume: ran from the start", highlight=False)
    payload = {"id": outcome.meta.id, "kind": outcome.meta.kind, "env": env, "method": method, "seed": seed,
               "metrics": outcome.metrics}
    _emit(as_json, payload, _metrics_table(f"registered {outcome.meta.id}", {"id": outcome.meta.id, **outcome.metrics}))
    if not as_json:
        err.print(f"{outcome.meta.id} is in {_registry_root(ctx) / outcome.meta.id} "
                  f"(bcirl rewards show {outcome.meta.id}); its metrics are {_final_eval_words(plan)}",
                  highlight=False, soft_wrap=True)


@app.command("transfer")
def transfer_cmd(
    ctx: typer.Context,
    reward: str = typer.Option(..., "--reward", help="reward id (r<N>), a policy id (p<N>, with --mode policy), or gt-dense / gt-sparse (the env's own reward)"),
    dist: Optional[str] = typer.Option(None, "--dist", help="distribution to transfer to (e.g. train, test); "
                                       "required unless --env-kwargs gives it"),
    env_kwargs: Optional[list[str]] = typer.Option(
        None, "--env-kwargs", help="gym:ID envs: KEY=VALUE for gymnasium.make, the new distribution (e.g. g=15); "
        "replaces --dist"),
    mode: str = typer.Option("reward", "--mode", help="reward (new policy) | policy (zero-shot) | policy+reward (fine-tune)"),
    env: Optional[str] = typer.Option(None, "--env", help="env of a gt-dense / gt-sparse reward"),
    steps: Optional[int] = typer.Option(None, "--steps", help="env steps of PPO (default: the transfer preset)"),
    episodes: int = typer.Option(100, "--episodes", help="deterministic evaluation episodes"),
    backend: str = typer.Option("torch", "--backend", help="env backend for training"),
    eval_backend: Optional[str] = typer.Option(None, "--eval-backend", help="env backend for evaluation (default: --backend)"),
    seed: int = SeedOpt,
    seeds: Optional[str] = typer.Option(
        None, "--seeds", help="several seeds in one process, e.g. 0,1,2 (side by side as one batched computation "
                              "where they can, each seed's single-run bytes); with --reward r1,r2,r3 the pairs "
                              "(r1, 0), (r2, 1), (r3, 2); replaces --seed"),
    as_json: bool = JsonOpt,
) -> None:
    """Use a learned reward (or its policy) on a distribution; register the run as t<N>."""
    from bcirl_cli import pipeline
    from bcirl_cli.layers import open_layered
    from bcirl_cli.transfer import GT_REWARDS, prepare_transfer, transfer

    pipeline.check_seed(seed)
    pipeline.set_determinism()
    from bcirl_cli.envs.gym_env import transfer_dist

    env = None if env is None else _env_name(env, None)
    dist = transfer_dist(dist, env_kwargs or ())
    from bcirl_cli.layers import open_layered

    if seeds is not None:
        from bcirl_cli.cli_seeds import transfer_seeds

        return transfer_seeds(ctx, reward, seeds, as_json=as_json, dist=dist, mode=mode, steps=steps,
                              episodes=episodes, backend=backend, eval_backend=eval_backend, env=env)
    # a gt reward, or a shipped one (reach:r12), may start your registry; your own ids must be in it
    with open_layered(_registry_root(ctx), create=reward in GT_REWARDS or ":" in reward) as registry:
        plan = prepare_transfer(registry=registry, reward_id=reward, dist=dist, mode=mode, steps=steps,
                                episodes=episodes, backend=backend, eval_backend=eval_backend, env=env)
        registry.preflight()  # bad input fails above, before the progress bar
        with _interrupted(resume_hint=False), \
                _progress(f"transfer {reward} -> {dist} ({mode})", plan.total_updates, quiet=as_json) as bar:
            outcome = transfer(plan, registry=registry, seed=seed,
                               progress=lambda u, n, s, st: bar(u + 1, _shown(st), s))
    m = outcome.meta
    payload = {"id": m.id, "parent": m.parent, "env": m.env, "method": m.method, "mode": mode, "dist": dist,
               "seed": seed, "metrics": outcome.metrics}
    _emit(as_json, payload, _metrics_table(f"registered {m.id}", {"id": m.id, "parent": m.parent or "-",
                                                                   "mode": mode, "dist": dist, **outcome.metrics}))


@app.command("report")
def report_cmd(
    ctx: typer.Context,
    table: Optional[str] = typer.Option(
        None, "--table", help="pointmass | pointmass-obstacle | reach | reach-adapt | reach-lr | reach-demos | trifinger"),
    fmt: str = typer.Option("rich", "--format", help="rich | markdown | latex | csv | json (tables)"),
    figure: Optional[str] = typer.Option(None, "--figure", help="reward | rollouts | curves | frames | table; with --table: "
                                                      "table, or reward | rollouts | curves of every column"),
    reward: Optional[str] = typer.Option(None, "--reward", help="reward id for --figure"),
    transfer: Optional[str] = typer.Option(None, "--transfer", help="transfer id for --figure (rollouts, curves)"),
    out_path: Optional[Path] = typer.Option(None, "--out", help="table: file to write; figure: folder (default figures/)"),
    claims: bool = typer.Option(False, "--claims", metavar="", help="check the paper's claims on the registry's runs "
                                                        "(with --table: that table's claims)"),
) -> None:
    """The paper's tables, claims and figures from what the registry holds."""

    if claims and figure is not None:
        raise BcirlError("report: --claims and --figure do not go together")
    per_table = figure in ("reward", "rollouts", "curves") and table is not None  # a panel or line per column
    if per_table and (reward or transfer):
        raise BcirlError(f"report: --figure {figure} draws either --table NAME's columns or one --reward/--transfer")
    if not claims and figure != "table" and not per_table and (table is None) == (figure is None):
        raise BcirlError("report: give exactly one of --table NAME, --figure NAME or --claims")
    if figure == "table" and table is None:
        raise BcirlError("report: --figure table draws the table named by --table NAME")
    from bcirl_cli.layers import open_layered

    with open_layered(_registry_root(ctx), create=False) as registry:
        if claims:
            from bcirl_cli.report.claims import check_claims, render_claims
            from bcirl_cli.report.tables import FORMATS

            if fmt not in FORMATS:
                raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")
            text = render_claims(check_claims(registry, table=table), fmt)
            if out_path is not None:
                out_path.parent.mkdir(parents=True, exist_ok=True)
                out_path.write_text(text)
                err.print(f"wrote {out_path}", highlight=False)
            else:
                sys.stdout.write(text)
            return
        if table is not None and table.startswith("gym:"):  # a gym env's table, from its transfers
            from bcirl_cli.report.gym_table import register_from_registry

            table = register_from_registry(registry, _env_name(table, None))
        if table is not None and figure is None:
            from bcirl_cli.report.tables import FORMATS, build_table, render, rich_table

            if fmt not in FORMATS:
                raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")
            assembled = build_table(registry, table)
            if out_path is not None:
                out_path.parent.mkdir(parents=True, exist_ok=True)
                out_path.write_text(render(assembled, fmt))
                err.print(f"wrote {out_path}", highlight=False)
            elif fmt == "rich":
                out.print(rich_table(assembled))
            else:
                sys.stdout.write(render(assembled, fmt))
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
        paths = make_figure(figure, registry=registry, reward_id=reward, transfer_id=transfer,
                            out_dir=out_path or Path("figures"))
    for p in paths:
        sys.stdout.write(f"{p}\n")


@app.command("reproduce")
def reproduce_cmd(
    ctx: typer.Context,
    table: str = typer.Option("pointmass", "--table",
                              help="pointmass | pointmass-obstacle | reach | reach-adapt | reach-lr | reach-demos | trifinger"),
    env: Optional[str] = typer.Option(None, "--env", help="gym:ID: reproduce a table for a gymnasium env instead"),
    env_kwargs: Optional[list[str]] = EnvKwargsOpt,
    transfer_kwargs: Optional[list[str]] = typer.Option(
        None, "--transfer-kwargs", help="gym:ID: a distribution to transfer to, as KEY=VALUE[,KEY=VALUE]; repeatable"),
    methods: Optional[str] = typer.Option(
        None, "--methods", help="comma-separated (default: the table's; point mass: bcirl,airl,gcl,maxent,firl)"),
    seeds: int = typer.Option(3, "--seeds", help="seeds 0..N-1 per method"),
    steps_scale: float = typer.Option(1.0, "--steps-scale", help="multiply every run's env-step budget"),
    demos: Optional[Path] = typer.Option(None, "--demos", help="HDF5 demos (default demos/ENV.h5; recorded if missing)"),
    episodes: int = typer.Option(100, "--episodes", help="evaluation episodes per transfer run"),
    fmt: str = typer.Option("rich", "--format", help="rich | markdown | latex | csv | json"),
    out_path: Optional[Path] = typer.Option(None, "--out", help="also write the table to this file"),
    backend: str = typer.Option("serial", "--backend", help="where the runs execute: serial (this process) | ray"),
    address: Optional[str] = typer.Option(None, "--address", help="ray: an existing cluster (default: a local Ray)"),
    num_cpus: Optional[int] = typer.Option(None, "--num-cpus", help="ray: CPUs of the local Ray (default: all)"),
    stack: bool = typer.Option(False, "--stack", metavar="", help="serial: each run's seeds side by side as one "
                               "computation (the same bytes; a stack keeps no checkpoints)"),
) -> None:
    """Run (or reuse) every run a paper table needs, then print the table. Rerun to resume."""
    from bcirl_cli import pipeline
    from bcirl_cli.backends import make_backend
    from bcirl_cli.registry import Registry
    from bcirl_cli.report.tables import FORMATS, build_table, render, rich_table
    from bcirl_cli.reproduce import ReproduceEvent, reproduce

    if fmt not in FORMATS:
        raise BcirlError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="format")
    pipeline.set_determinism()
    runner = make_backend(backend, address=address, num_cpus=num_cpus, stack=stack)
    if env is not None:  # a gym env's table: Train, Eval (train) and a row per --transfer-kwargs
        from bcirl_cli.report.gym_table import plan_gym_table

        table = plan_gym_table(_env_name(env, env_kwargs), transfer_kwargs or ())
    elif env_kwargs or transfer_kwargs:
        raise BcirlError("--env-kwargs and --transfer-kwargs need --env gym:ID")
    wanted = [m.strip() for m in methods.split(",") if m.strip()] if methods is not None else None
    progress = Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TextColumn("{task.fields[info]}"), TimeElapsedColumn(), TimeRemainingColumn(), console=err,
    )
    task = progress.add_task(f"reproduce {table}", total=None, info="")

    def on_event(ev: ReproduceEvent) -> None:
        if ev.event == "demos":
            progress.console.print(ev.message, highlight=False)
            return
        if ev.run is None or ev.event in ("queued", "failed"):
            return
        info = f"run {ev.index + 1}/{ev.runs}"
        if ev.event == "done":
            progress.console.print(f"{'reused' if ev.reused else 'registered'} {ev.artefact_id}: {ev.run.label}",
                                   highlight=False)
        elif "train_distance" in ev.stats:
            info += f"  dist {ev.stats['train_distance']:.3f}"
        progress.update(task, total=max(ev.steps_total, 1), completed=ev.steps_done, info=info,
                        description=ev.run.label)

    display, events = progress, on_event
    if runner.name == "ray":  # runs side by side: a row each, not one bar
        from bcirl_cli.cli_sweep import RunBoard

        display = board = RunBoard(err, f"reproduce {table} on ray")
        events = board.reproduce_event
    try:
        with runner, Registry(_registry_root(ctx)) as registry, display:
            registry.preflight()
            outcome = reproduce(registry=registry, table=table, methods=wanted, seeds=seeds, steps_scale=steps_scale,
                                demos_path=demos, episodes=episodes, progress=events, backend=runner)
            assembled = build_table(registry, table, methods=outcome.methods, reward_ids=outcome.rewards.values(),
                                    transfer_ids=outcome.transfers.values())
    except KeyboardInterrupt:
        err.print("interrupted: finished runs are registered; rerun the same command to resume")
        raise typer.Exit(130)
    err.print(f"{len(outcome.created)} runs made, {len(outcome.reused)} reused", highlight=False)
    if out_path is not None:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        out_path.write_text(render(assembled, fmt))
        err.print(f"wrote {out_path}", highlight=False)
    if fmt == "rich":
        out.print(rich_table(assembled))
    else:
        sys.stdout.write(render(assembled, fmt))


def _add_rewards_group() -> None:
    from bcirl_cli.cli_rewards import rewards_app

    app.add_typer(rewards_app, name="rewards", help="List, show, export, remove and verify artefacts.")


_add_rewards_group()


def _add_demos_group() -> None:
    from bcirl_cli.cli_demos import demos_app

    app.add_typer(demos_app, name="demos", help="Import demos from Minari or export them to it.")


_add_demos_group()


def _add_sweep_command() -> None:
    from bcirl_cli.cli_sweep import sweep_command

    app.command("sweep")(sweep_command(env_opt=EnvOpt, env_kwargs_opt=EnvKwargsOpt, json_opt=JsonOpt))


_add_sweep_command()


#: library field -> the option that sets it, for error messages
FLAGS = {
    "env": "--env", "method": "--method", "dist": "--dist", "mode": "--mode", "steps": "--steps", "seed": "--seed",
    "seeds": "--seeds", "episodes": "--episodes", "backend": "--backend", "eval_backend": "--eval-backend",
    "inner_updates": "--inner-updates", "num": "--num", "out": "--out", "reward": "--reward", "demos": "--demos",
    "table": "--table", "format": "--format", "figure": "--figure", "transfer": "--transfer", "methods": "--methods",
    "steps_scale": "--steps-scale", "overrides": "--set", "variant": "--variant", "reward_inputs": "--set reward_inputs",
    "env_kwargs": "--env-kwargs", "stack": "--stack", "transfer_kwargs": "--transfer-kwargs", "id": "--id",
    "grid": "--grid", "address": "--address", "num_cpus": "--num-cpus", "env_backend": "--env-backend",
}


def _worded(e: BcirlError) -> str:
    """The error's line with its field replaced by the option that sets it."""
    field = getattr(e, "field", None)
    if field is None:
        return str(e)
    return f"{FLAGS.get(field, field)}: {e.message}"


def main() -> None:
    try:
        rc = app(standalone_mode=False)  # a command's typer.Exit(code) comes back as the return value
        sys.exit(rc if isinstance(rc, int) else 0)
    except BcirlError as e:
        err.print(f"[red]error:[/red] {_worded(e)}", highlight=False, soft_wrap=True)
        sys.exit(e.exit_code)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except sqlite3.Error as e:  # a registry method that missed its wrapper: still one line
        err.print(f"[red]error:[/red] registry index: {e}; run `bcirl rewards verify`", highlight=False, soft_wrap=True)
        sys.exit(2)
    except typer.Abort:
        err.print("aborted")
        sys.exit(130)
    except Exception as e:  # usage errors come through here in non-standalone mode
        if not isinstance(e, _click_exceptions()):
            raise
        # one line, like every other bad input: what is wrong and where to look
        ctx = getattr(e, "ctx", None)
        where = f"; see '{ctx.command_path} --help'" if ctx is not None else ""
        err.print(f"[red]error:[/red] {e.format_message()}{where}", highlight=False, soft_wrap=True)
        sys.exit(e.exit_code)


def _click_exceptions() -> tuple[type[Exception], ...]:
    """Click's exception base, both the standalone package's and the copy newer Typer vendors."""
    import click

    classes: list[type[Exception]] = [click.ClickException]
    try:
        from typer._click.exceptions import ClickException as Vendored
    except ImportError:
        pass
    else:
        classes.append(Vendored)
    return tuple(classes)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()

"""The `bcirl` command line: parse options, call bcirl_cli.pipeline, present the result.

Results go to stdout (a rich table, or one JSON object with --json); progress and logs go to
stderr. Bad input raises BcirlError, which ``main`` turns into one line and exit code 2.
"""

from __future__ import annotations

import json
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from bcirl_cli.envs import env_class
from bcirl_cli.errors import BcirlError, NotYetImplementedError

app = typer.Typer(
    name="bcirl",
    help="Learn reward functions from demonstrations that generalise (BC-IRL and baselines).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
out = Console()
err = Console(stderr=True)

EnvOpt = typer.Option(..., "--env", help="pointmass | pointmass-obstacle")
SeedOpt = typer.Option(0, "--seed", help="random seed (same seed, same result on CPU)")
JsonOpt = typer.Option(False, "--json", help="print one JSON object on stdout")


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
    """A rich progress bar on stderr; yields a callback(completed, fields)."""
    progress = Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
        TextColumn("{task.fields[info]}"), TimeElapsedColumn(), TimeRemainingColumn(),
        console=err, disable=quiet, transient=False,
    )
    with progress:
        task = progress.add_task(description, total=total, info="")
        start = time.perf_counter()

        def update(completed: int, info: dict[str, float], steps: int) -> None:
            rate = steps / max(time.perf_counter() - start, 1e-9)
            text = "  ".join(f"{k} {v:.3f}" for k, v in info.items()) + f"  {rate:,.0f} steps/s"
            progress.update(task, completed=completed, info=text)

        yield update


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
    num: int = typer.Option(4, "--num", help="episodes to record"),
    seed: int = SeedOpt,
    out_path: Optional[Path] = typer.Option(None, "--out", help="HDF5 file (default demos/ENV.h5)"),
    as_json: bool = JsonOpt,
) -> None:
    """Train (or reuse a cached) expert PPO on the hand-engineered reward; record demos to HDF5."""
    from bcirl_cli import pipeline
    from bcirl_cli.config import TrainConfig, preset

    pipeline.set_determinism()
    env_class(env)
    cfg = preset(env, "expert")
    assert isinstance(cfg, TrainConfig)
    target = out_path or pipeline.default_demos(env)
    total = max(1, cfg.total_steps // cfg.ppo.batch_size)
    with _progress(f"expert PPO on {env}", total, quiet=as_json) as bar:
        demo_set = pipeline.collect_demos(
            env, num=num, seed=seed, out=target, cache_dir=_registry_root(ctx) / "experts",
            on_update=lambda u, steps, st: bar(u + 1, {"dist": st["train_distance"]}, steps),
        )
    payload = {"path": str(target), "sha256": demo_set.sha256, **demo_set.attrs.model_dump(exclude={"expert"})}
    _emit(as_json, payload, _metrics_table(f"demos written to {target}", payload))


@app.command("learn-reward")
def learn_reward_cmd(
    ctx: typer.Context,
    env: str = EnvOpt,
    method: str = typer.Option("bcirl", "--method", help="bcirl (baselines: issue 5)"),
    demos: Optional[Path] = typer.Option(None, "--demos", help="HDF5 demos (default demos/ENV.h5)"),
    steps: Optional[int] = typer.Option(None, "--steps", help="env steps of reward learning (default: preset)"),
    seed: int = SeedOpt,
    inner_updates: Optional[int] = typer.Option(None, "--inner-updates", help="K differentiable PPO updates per reward step"),
    as_json: bool = JsonOpt,
) -> None:
    """Learn a reward from demonstrations and register it as r<N>."""
    from bcirl_cli import pipeline
    from bcirl_cli.config import BCIRLConfig, preset
    from bcirl_cli.registry import Registry

    pipeline.set_determinism()
    env_class(env)
    cfg = preset(env, method)
    assert isinstance(cfg, BCIRLConfig)
    if inner_updates is not None:
        if inner_updates < 1:
            raise BcirlError(f"--inner-updates must be at least 1, got {inner_updates}")
        cfg = cfg.model_copy(update={"inner_updates": inner_updates})
    demos_path = demos or pipeline.default_demos(env)
    pipeline.load_demos(demos_path, env)  # fail on bad demos before opening the registry
    total_steps = steps or cfg.total_steps
    iterations = max(1, total_steps // (cfg.ppo.batch_size * cfg.inner_updates))
    with Registry(_registry_root(ctx)) as registry:
        with _progress(f"{method} on {env}", iterations, quiet=as_json) as bar:
            outcome = pipeline.learn_reward(
                env_id=env, method=method, registry=registry, demos_path=demos_path, steps=steps, seed=seed, cfg=cfg,
                progress=lambda it, n, s, st: bar(it + 1, {"bc": st["bc_loss"], "dist": st["train_distance"]}, s),
            )
    payload = {"id": outcome.meta.id, "env": env, "method": method, "seed": seed, "metrics": outcome.metrics}
    _emit(as_json, payload, _metrics_table(f"registered {outcome.meta.id}", {"id": outcome.meta.id, **outcome.metrics}))


@app.command("transfer")
def transfer_cmd(
    reward: str = typer.Option(..., "--reward", help="reward id (r<N>) or gt-dense / gt-sparse"),
    dist: str = typer.Option(..., "--dist", help="distribution to transfer to"),
) -> None:
    """Train a new policy with a learned reward on a distribution (issue 4)."""
    raise NotYetImplementedError("transfer is not implemented yet (issue 4)")


@app.command("report")
def report_cmd(table: str = typer.Option("pointmass", "--table")) -> None:
    """The paper's tables and figures from what the registry holds (issue 4)."""
    raise NotYetImplementedError("report is not implemented yet (issue 4)")


def _add_rewards_group() -> None:
    from bcirl_cli.cli_rewards import rewards_app

    app.add_typer(rewards_app, name="rewards", help="List, show, export, remove and verify artefacts.")


_add_rewards_group()


def main() -> None:
    try:
        app(standalone_mode=False)
    except BcirlError as e:
        err.print(f"[red]error:[/red] {e}", highlight=False, soft_wrap=True)
        sys.exit(e.exit_code)
    except typer.Exit as e:
        sys.exit(e.exit_code)
    except typer.Abort:
        err.print("aborted")
        sys.exit(130)
    except Exception as e:  # click usage errors come through here in non-standalone mode
        import click

        if isinstance(e, click.ClickException):
            e.show()
            sys.exit(e.exit_code)
        raise


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()

"""The `bcirl` command line: parse options, build a plan (bcirl_cli.runs), run it, present the result.

Results go to stdout (a rich table, or one JSON object with --json); progress and logs go to
stderr. Bad input raises BcirlError, which ``main`` turns into one line and exit code 2.
"""

from __future__ import annotations

import sqlite3
import sys
from pathlib import Path
from typing import Optional

import typer

from bcirl_cli.cli.common import (
    EnvKwargsOpt,
    EnvOpt,
    JsonOpt,
    SeedOpt,
    emit,
    env_name,
    err,
    final_eval_words,
    interrupted,
    metrics_table,
    progress_bar,
    registry_root,
    shown,
)
from bcirl_cli.cli.metrics import say
from bcirl_cli.cli.style import Command, Group
from bcirl_cli.cli.wording import click_exceptions, worded
from bcirl_cli.errors import BcirlError
from bcirl_cli.methods import method_choices

app = typer.Typer(
    cls=Group,
    name="bcirl",
    help="Learn reward functions from demonstrations that generalise (BC-IRL and baselines).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


@app.callback()
def _main(
    ctx: typer.Context,
    registry: Path = typer.Option(
        Path("rewards"), "--registry", envvar="BCIRL_HOME", help="registry root (env BCIRL_HOME)"
    ),
) -> None:
    ctx.obj = {"registry": registry}


@app.command("collect-demos", cls=Command)
def collect_demos_cmd(
    ctx: typer.Context,
    env: str = EnvOpt,
    env_kwargs: Optional[list[str]] = EnvKwargsOpt,
    num: int = typer.Option(4, "--num", help="episodes to record"),
    seed: int = SeedOpt,
    out_path: Optional[Path] = typer.Option(
        None, "--out", help="HDF5 file (default: demos/ENV.h5 in the working folder)"
    ),
    backend: str = typer.Option(
        "torch", "--backend", help="env backend: torch | pybullet (reach tasks) | sync | async (gym:ID)"
    ),
    overrides: Optional[list[str]] = typer.Option(
        None, "--set", help="KEY=VALUE: change one setting of the expert's preset (ppo.lr=1e-3); repeatable"
    ),
    as_json: bool = JsonOpt,
) -> None:
    """Train (or reuse a cached) expert PPO on the hand-engineered reward; record demos to HDF5."""
    from bcirl_cli.runs import checks, collect

    checks.set_determinism()
    env = env_name(env, env_kwargs)
    plan = collect.prepare_collect(
        env,
        num=num,
        seed=seed,
        out=out_path,
        cache_dir=registry_root(ctx) / "experts",
        backend=backend,
        overrides=overrides or (),
    )
    target = plan.out
    with progress_bar(f"expert PPO on {env}", plan.iterations, quiet=as_json) as bar:
        demo_set = collect.collect_demos(plan, progress=lambda it, n, steps, st: bar(it + 1, shown(st), steps))
    payload = {"path": str(target), "sha256": demo_set.sha256, **demo_set.attrs.model_dump(exclude={"expert"})}
    emit(as_json, payload, metrics_table(f"demos written to {target}", payload))


@app.command("learn-reward", cls=Command)
def learn_reward_cmd(
    ctx: typer.Context,
    env: str = EnvOpt,
    env_kwargs: Optional[list[str]] = EnvKwargsOpt,
    method: str = typer.Option("bcirl", "--method", help=method_choices()),
    demos: Optional[Path] = typer.Option(
        None,
        "--demos",
        help="HDF5 demos (default: demos/ENV.h5 in the "
        "working folder, else the shipped ones), or minari:DATASET_ID (a locally "
        "installed Minari dataset)",
    ),
    steps: Optional[int] = typer.Option(None, "--steps", help="env steps of reward learning (default: preset)"),
    seed: int = SeedOpt,
    inner_updates: Optional[int] = typer.Option(
        None, "--inner-updates", help="bcirl: K differentiable PPO updates per reward step"
    ),
    backend: str = typer.Option("torch", "--backend", help="env backend: torch | pybullet (reach tasks)"),
    overrides: Optional[list[str]] = typer.Option(
        None, "--set", help="KEY=VALUE: change one setting of the preset (dotted for nested: ppo.lr=3e-4); repeatable"
    ),
    variant: Optional[str] = typer.Option(
        None,
        "--variant",
        help="a named variant of the method (e.g. airl: executed-logprob; gcl: mixture-proposal); --set applies on top",
    ),
    resume: bool = typer.Option(
        False, "--resume", metavar="", help="continue the last checkpoint a killed run of this same run left"
    ),
    seeds: Optional[str] = typer.Option(
        None,
        "--seeds",
        help="several seeds in one process, e.g. 0,1,2, each its own artefact (bcirl: side by "
        "side as one batched computation, with each seed's single-run bytes); replaces --seed",
    ),
    as_json: bool = JsonOpt,
) -> None:
    """Learn a reward from demonstrations and register it as r<N> (bc: a policy, p<N>)."""
    from bcirl_cli.registry.core import Registry
    from bcirl_cli.runs import checks, collect, learn

    checks.set_determinism()
    env = env_name(env, env_kwargs)
    if variant is not None:
        from bcirl_cli.runs.variants import variant as named_variant

        overrides = [*named_variant(method, variant).settings_on(env), *(overrides or ())]
    from bcirl_cli.demos.minari_io import is_minari

    if is_minari(demos):  # converted once into the registry's demos/ folder, then read like any file
        from bcirl_cli.demos.minari_io import materialise

        learn.prepare_learn(
            env_id=env,
            method=method,
            demos_path=collect.default_demos(env),
            steps=steps,
            seed=seed,
            inner_updates=inner_updates,
            overrides=overrides or (),
            backend=backend,
            check_demos=False,
        )  # every other input first: a bad one writes nothing
        demos = materialise(registry_root(ctx), str(demos), env=env)
    plan = learn.prepare_learn(
        env_id=env,
        method=method,
        demos_path=demos,
        steps=steps,
        seed=seed,
        inner_updates=inner_updates,
        overrides=overrides or (),
        backend=backend,
    )
    # your own demos/ENV.h5 in the working folder, else the shipped ones: said once every check passed
    note = collect.demos_choice(env, plan.demos_path) if demos is None else None
    if seeds is not None:
        from bcirl_cli.cli.seeds import learn_seeds

        return learn_seeds(ctx, plan, seeds, resume=resume, as_json=as_json, note=note)
    with Registry(registry_root(ctx)) as registry:
        registry.preflight()  # a damaged or read-only index fails here, not after the training
        if note is not None:
            err.print(note, highlight=False, soft_wrap=True)
        done = learn.settle_run(registry, plan)  # a killed run that had registered: adopted, not retrained
        if not resume and done is not None:
            err.print(
                f"note: a killed run of this same run had registered its result as {done.id}; "
                "its leftover checkpoint is removed (this run trains another)",
                highlight=False,
                soft_wrap=True,
            )
        if resume and done is None:
            learn.pending_checkpoint(registry, plan, strict=True)  # a damaged checkpoint: refused before any work
        if resume and done is not None:
            outcome = learn.adopted(done)
        else:
            from bcirl_cli.cli.interrupt import Pace, learn_start_note, learn_words

            if (start_note := learn_start_note(registry, plan, resume=resume)) is not None:
                err.print(start_note, highlight=False, soft_wrap=True)
            pace = Pace()
            with (
                interrupted(resume_hint=True, words=lambda: learn_words(registry, plan, pace)),
                progress_bar(f"{method} on {env}", plan.iterations, quiet=as_json) as bar,
            ):
                progress = pace.feeding(lambda it, n, s, st: bar(it + 1, shown(st), s))
                outcome = learn.learn_reward(plan, registry=registry, resume=resume, progress=progress)
    if resume:
        err.print(
            f"a killed run of this same run had registered {outcome.meta.id} before it died: adopted, nothing retrained"
            if outcome.adopted
            else "resumed from iteration {}".format(outcome.resumed_from)
            if outcome.resumed_from is not None
            else "no checkpoint to resume: ran from the start",
            highlight=False,
            soft_wrap=True,
        )
    payload = {
        "id": outcome.meta.id,
        "kind": outcome.meta.kind,
        "env": env,
        "method": method,
        "seed": seed,
        "metrics": outcome.metrics,
    }
    emit(as_json, payload, metrics_table(f"registered {outcome.meta.id}", {"id": outcome.meta.id, **outcome.metrics}))
    if not as_json:
        err.print(
            f"{outcome.meta.id} is in {registry_root(ctx) / outcome.meta.id} "
            f"(bcirl rewards show {outcome.meta.id}); its metrics are {final_eval_words(plan)}",
            highlight=False,
            soft_wrap=True,
        )
        say(err, env, outcome.metrics, episodes=getattr(plan.cfg, "eval_episodes", None))


@app.command("transfer", cls=Command)
def transfer_cmd(
    ctx: typer.Context,
    reward: str = typer.Option(
        ...,
        "--reward",
        help="reward id (r<N>), a policy id (p<N>, with --mode policy), or gt-dense / gt-sparse (the env's own reward)",
    ),
    dist: Optional[str] = typer.Option(
        None, "--dist", help="distribution to transfer to (e.g. train, test); required unless --env-kwargs gives it"
    ),
    env_kwargs: Optional[list[str]] = typer.Option(
        None,
        "--env-kwargs",
        help="gym:ID envs: KEY=VALUE for gymnasium.make, the new distribution (e.g. g=15); replaces --dist",
    ),
    mode: str = typer.Option(
        "reward", "--mode", help="reward (new policy) | policy (zero-shot) | policy+reward (fine-tune)"
    ),
    env: Optional[str] = typer.Option(None, "--env", help="env of a gt-dense / gt-sparse reward"),
    steps: Optional[int] = typer.Option(None, "--steps", help="env steps of PPO (default: the transfer preset)"),
    episodes: int = typer.Option(100, "--episodes", help="deterministic evaluation episodes"),
    backend: str = typer.Option("torch", "--backend", help="env backend for training"),
    eval_backend: Optional[str] = typer.Option(
        None, "--eval-backend", help="env backend for evaluation (default: --backend)"
    ),
    seed: int = SeedOpt,
    seeds: Optional[str] = typer.Option(
        None,
        "--seeds",
        help="several seeds in one process, e.g. 0,1,2 (side by side as one batched computation "
        "where they can, each seed's single-run bytes); with --reward r1,r2,r3 the pairs "
        "(r1, 0), (r2, 1), (r3, 2); replaces --seed",
    ),
    as_json: bool = JsonOpt,
) -> None:
    """Use a learned reward (or its policy) on a distribution; register the run as t<N>."""
    from bcirl_cli.envs.gym_env import transfer_dist
    from bcirl_cli.registry.shipped import open_layered
    from bcirl_cli.runs import checks
    from bcirl_cli.runs.transfer import transfer
    from bcirl_cli.runs.transfer_plan import GT_REWARDS, prepare_transfer

    checks.check_seed(seed)
    checks.set_determinism()
    env = None if env is None else env_name(env, None)
    dist = transfer_dist(dist, env_kwargs or ())

    if seeds is not None:
        from bcirl_cli.cli.seeds import transfer_seeds

        return transfer_seeds(
            ctx,
            reward,
            seeds,
            as_json=as_json,
            dist=dist,
            mode=mode,
            steps=steps,
            episodes=episodes,
            backend=backend,
            eval_backend=eval_backend,
            env=env,
        )
    # a gt reward, or a shipped one (reach:r12), may start your registry; your own ids must be in it
    with open_layered(registry_root(ctx), create=reward in GT_REWARDS or ":" in reward) as registry:
        plan = prepare_transfer(
            registry=registry,
            reward_id=reward,
            dist=dist,
            mode=mode,
            steps=steps,
            episodes=episodes,
            backend=backend,
            eval_backend=eval_backend,
            env=env,
        )
        registry.preflight()  # bad input fails above, before the progress bar
        with (
            interrupted(resume_hint=False),
            progress_bar(f"transfer {reward} -> {dist} ({mode})", plan.total_updates, quiet=as_json) as bar,
        ):
            outcome = transfer(
                plan, registry=registry, seed=seed, progress=lambda u, n, s, st: bar(u + 1, shown(st), s)
            )
    m = outcome.meta
    payload = {
        "id": m.id,
        "parent": m.parent,
        "env": m.env,
        "method": m.method,
        "mode": mode,
        "dist": dist,
        "seed": seed,
        "metrics": outcome.metrics,
    }
    emit(
        as_json,
        payload,
        metrics_table(
            f"registered {m.id}", {"id": m.id, "parent": m.parent or "-", "mode": mode, "dist": dist, **outcome.metrics}
        ),
    )
    if not as_json:
        say(err, m.env, outcome.metrics, dist=dist, episodes=episodes)


def _add_table_commands() -> None:
    from bcirl_cli.cli.tables import report_cmd, reproduce_command

    app.command("report", cls=Command)(report_cmd)
    app.command("reproduce", cls=Command)(reproduce_command(env_kwargs_opt=EnvKwargsOpt))


_add_table_commands()


def _add_rewards_group() -> None:
    from bcirl_cli.cli.rewards import rewards_app

    app.add_typer(rewards_app, name="rewards", help="List, show, export, remove and verify artefacts.")


_add_rewards_group()


def _add_demos_group() -> None:
    from bcirl_cli.cli.demos import demos_app

    app.add_typer(demos_app, name="demos", help="Import demos from Minari or export them to it.")


_add_demos_group()


def _add_sweep_command() -> None:
    from bcirl_cli.cli.sweep import sweep_command

    app.command("sweep", cls=Command)(sweep_command(env_opt=EnvOpt, env_kwargs_opt=EnvKwargsOpt, json_opt=JsonOpt))


_add_sweep_command()


def main() -> None:
    try:
        rc = app(standalone_mode=False)  # a command's typer.Exit(code) comes back as the return value
        sys.exit(rc if isinstance(rc, int) else 0)
    except BcirlError as e:
        err.print(f"[red]error:[/red] {worded(e)}", highlight=False, soft_wrap=True)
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
        if not isinstance(e, click_exceptions()):
            raise
        # one line, like every other bad input: what is wrong and where to look
        ctx = getattr(e, "ctx", None)
        where = f"; see '{ctx.command_path} --help'" if ctx is not None else ""
        err.print(f"[red]error:[/red] {e.format_message()}{where}", highlight=False, soft_wrap=True)
        sys.exit(e.exit_code)

"""`bcirl demos import | export`: demo sets between this project's HDF5 layout and Minari."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import typer

from bcirl_cli.cli.style import Command, Group
from bcirl_cli.errors import BcirlError

demos_app = typer.Typer(cls=Group, no_args_is_help=True, help="Import demos from Minari or export them to it.")
FORMATS = ("minari",)


@demos_app.command("import", cls=Command)
def import_cmd(
    source: str = typer.Argument(..., help="minari:DATASET_ID (a locally installed Minari dataset)"),
    out_path: Path = typer.Option(..., "--out", help="HDF5 demos file to write"),
    env: Optional[str] = typer.Option(None, "--env", help="gym:ID the demos are for (default: the dataset's env)"),
    env_kwargs: Optional[list[str]] = typer.Option(None, "--env-kwargs", help="KEY=VALUE for gymnasium.make"),
) -> None:
    """Convert a Minari dataset to the HDF5 layout, with the layout's checks (shapes, finite values, action box)."""
    from bcirl_cli.demos.hdf5 import read_demos, write_demos
    from bcirl_cli.demos.minari_io import dataset_id, import_minari, is_minari
    from bcirl_cli.registry.artefacts import check_writable

    if not is_minari(source):
        raise BcirlError(f"demos import {source!r}: expected minari:DATASET_ID")
    if env is not None:
        from bcirl_cli.cli.common import env_name

        env = env_name(env, env_kwargs)
    elif env_kwargs:
        raise BcirlError("--env-kwargs needs --env gym:ID")
    check_writable(out_path.parent, "out")
    demo_set, report = import_minari(dataset_id(source), env=env)
    write_demos(out_path, demo_set)
    written = read_demos(out_path, env=demo_set.attrs.env_id)  # the file passes the reader's checks too
    sys.stdout.write(json.dumps({"path": str(out_path), "sha256": written.sha256, **report}) + "\n")


@demos_app.command("export", cls=Command)
def export_cmd(
    path: Path = typer.Argument(..., help="HDF5 demos file"),
    fmt: str = typer.Option("minari", "--format", help="minari"),
    dataset: str = typer.Option(
        ..., "--id", help="new Minari dataset id, NAMESPACE/NAME-vN (e.g. bcirl/pendulum-expert-v0)"
    ),
    author: Optional[str] = typer.Option(None, "--author", help="author recorded in the dataset"),
) -> None:
    """Write a demos file as a new local Minari dataset (actions in the env's own units)."""
    from bcirl_cli.demos.hdf5 import read_demos
    from bcirl_cli.demos.minari_io import export_minari

    if fmt not in FORMATS:
        raise BcirlError(f"--format: unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    demo_set = read_demos(path)
    ds = export_minari(demo_set, dataset, author=author)
    sys.stdout.write(
        json.dumps(
            {
                "id": dataset,
                "episodes": int(ds.total_episodes),
                "steps": int(ds.total_steps),
                "source": str(path),
                "sha256": demo_set.sha256,
            }
        )
        + "\n"
    )

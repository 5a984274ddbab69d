"""How the CLI words an error: the library's field names replaced by the options that set them,
and which exceptions are Click's usage errors (``app.main`` prints each as one line)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from bcirl_cli.errors import BcirlError

if TYPE_CHECKING:
    import click
    from typer._click.exceptions import ClickException as VendoredClickException

#: library field -> the option that sets it, for error messages
FLAGS = {
    "env": "--env",
    "method": "--method",
    "dist": "--dist",
    "mode": "--mode",
    "steps": "--steps",
    "seed": "--seed",
    "seeds": "--seeds",
    "episodes": "--episodes",
    "backend": "--backend",
    "eval_backend": "--eval-backend",
    "inner_updates": "--inner-updates",
    "num": "--num",
    "out": "--out",
    "reward": "--reward",
    "demos": "--demos",
    "table": "--table",
    "format": "--format",
    "figure": "--figure",
    "transfer": "--transfer",
    "methods": "--methods",
    "steps_scale": "--steps-scale",
    "overrides": "--set",
    "variant": "--variant",
    "reward_inputs": "--set reward_inputs",
    "env_kwargs": "--env-kwargs",
    "stack": "--stack",
    "transfer_kwargs": "--transfer-kwargs",
    "id": "--id",
    "grid": "--grid",
    "address": "--address",
    "num_cpus": "--num-cpus",
    "env_backend": "--env-backend",
}


def worded(e: BcirlError) -> str:
    """The error's line with its field replaced by the option that sets it."""
    field = getattr(e, "field", None)
    if field is None:
        return str(e)
    return f"{FLAGS.get(field, field)}: {e.message}"


def click_exceptions() -> tuple[type[click.ClickException] | type[VendoredClickException], ...]:
    """Click's exception base, both the standalone package's and the copy newer Typer vendors."""
    import click

    classes: list[type[click.ClickException] | type[VendoredClickException]] = [click.ClickException]
    try:
        from typer._click.exceptions import ClickException as Vendored
    except ImportError:
        pass
    else:
        classes.append(Vendored)
    return tuple(classes)

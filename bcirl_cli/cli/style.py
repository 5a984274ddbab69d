"""How the CLI's help pages look, shared by every command and group."""

from __future__ import annotations

from typer.core import TyperCommand, TyperGroup


class _BareHelp:
    """typer shows its own --help as ``--help <bool>``; a flag reads better bare, like ours."""

    def get_help_option(self, ctx):
        option = super().get_help_option(ctx)
        if option is not None:
            option.metavar = ""
        return option


class Command(_BareHelp, TyperCommand):
    pass


class Group(_BareHelp, TyperGroup):
    pass

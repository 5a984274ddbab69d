"""The Typer CLI: ``app`` (cli/app.py) and its command groups, one module each.

Importing it stays light (no torch): commands import what they run when they run.
"""

from bcirl_cli.cli.app import app, main

__all__ = ["app", "main"]

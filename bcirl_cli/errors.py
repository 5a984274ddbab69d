"""User-facing errors: one line, exit code 2, never a traceback."""

from __future__ import annotations


class BcirlError(Exception):
    """Bad input from the user (a setting, a file, an id).

    ``field`` names the setting that is wrong, as the library calls it (``dist``, ``eval_backend``);
    ``str(error)`` is ``"field: message"``. The CLI prints the same line with the field's flag in
    its place (``--dist: ...``), so lower layers never word their errors in CLI flags.
    """

    exit_code = 2

    def __init__(self, message: str, *, field: str | None = None) -> None:
        self.message = " ".join(message.split())
        self.field = field
        super().__init__(self.message if field is None else f"{field}: {self.message}")

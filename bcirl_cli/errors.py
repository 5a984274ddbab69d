"""User-facing errors: one line, exit code 2, never a traceback."""

from __future__ import annotations


class BcirlError(Exception):
    """Bad input from the user (an option, a file, an id).

    The CLI prints ``str(error)`` on one line and exits with ``exit_code``; library callers get a
    normal exception they can catch.
    """

    exit_code = 2

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


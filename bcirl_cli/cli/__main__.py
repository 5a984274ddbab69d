"""``python -m bcirl_cli.cli``: the ``bcirl`` command."""

import os

from bcirl_cli.cli.app import main

if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    main()

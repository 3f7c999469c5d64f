"""``python -m segue``: the command line."""

from .cli import run

run()

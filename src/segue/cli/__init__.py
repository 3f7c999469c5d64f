"""The command line: a thin typer layer over the Python API (``segue --help``)."""

from __future__ import annotations

import os
import sys


def quick_info(arguments: list[str]) -> tuple[list[str], bool] | None:
    """The files and ``--json`` of the arguments after ``segue info``, when they are only files (none empty or
    starting with ``-``) and ``--json``; None for anything else (options, help, no file), which typer parses.

    Parameters
    ----------
    arguments : list of str
        The command line after ``info``.

    Returns
    -------
    tuple or None
        ``(files, as_json)``.
    """
    files = [argument for argument in arguments if argument != "--json"]
    if not files or any(not name or name.startswith("-") for name in files):
        return None
    return files, len(files) < len(arguments)


def run() -> None:
    """Console entry point (``segue``, ``python -m segue``).

    ``segue --version`` and ``segue info FILE ... [--json]`` (:func:`quick_info`) are answered without building
    the typer application, as typer's parsing of arguments imports pydantic, which takes longer than these
    commands' work: the same output, byte for byte, and the same exit codes. Every other command line goes to
    the typer application, :data:`segue.cli.commands.app` (``segue.cli.app``, imported on first use).
    """
    arguments = sys.argv[1:]
    if arguments == ["--version"]:
        from ..version import __version__

        print(f"segue {__version__}", flush=True)
        return
    chosen = quick_info(arguments[1:]) if arguments[:1] == ["info"] else None
    if chosen is not None:
        from pathlib import Path

        from .info import show_info
        from .output import user_errors

        files, as_json = chosen
        try:
            user_errors(show_info)([Path(name) for name in files], as_json)
        except KeyboardInterrupt:
            raise SystemExit(130) from None  # as typer ends on Ctrl-C
        except BrokenPipeError:
            # as typer ends when the reader of stdout has gone: code 1, and nothing more written to the pipe
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            raise SystemExit(1) from None
        return
    from .commands import app

    app()


def __getattr__(name: str):
    """``segue.cli.app``: the typer application, imported on first use (PEP 562)."""
    if name == "app":
        from .commands import app

        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

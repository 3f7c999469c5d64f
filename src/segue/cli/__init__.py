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


def quick_inbetween(arguments: list[str]) -> dict | None:
    """The values of the arguments after ``segue inbetween`` when they are only a source file, ``-o/--output``
    once and ``--gap A B`` (repeatable) with integers, and ``-q/--quiet``: ``{"source", "output", "gap",
    "quiet"}`` as typer would pass them; None for anything else (other options, help, a value typer would
    refuse), which typer parses.

    Parameters
    ----------
    arguments : list of str
        The command line after ``inbetween``.

    Returns
    -------
    dict or None
        Keyword arguments of :func:`segue.cli.commands.inbetween`.
    """
    from pathlib import Path

    sources, outputs, gap, quiet = [], [], [], False
    rest = iter(arguments)
    for argument in rest:
        if argument in ("-o", "--output"):
            outputs.append(next(rest, ""))
        elif argument == "--gap":
            pair = [next(rest, ""), next(rest, "")]
            if not all(value.isascii() and value.isdigit() for value in pair):
                return None
            gap += [int(value) for value in pair]
        elif argument in ("-q", "--quiet"):
            quiet = True
        else:
            sources.append(argument)
    if len(sources) != 1 or len(outputs) != 1 or not gap or any(not name or name.startswith("-")
                                                                 for name in sources + outputs):
        return None
    return {"source": Path(sources[0]), "output": Path(outputs[0]), "gap": gap, "quiet": quiet}


def option_defaults(command) -> dict:
    """The default value of every parameter of a typer command, from its ``typer.Option``/``typer.Argument``
    (the values typer passes for options not given)."""
    from inspect import signature

    return {name: parameter.default.default for name, parameter in signature(command).parameters.items()}


def _quick(command, *args) -> None:
    """Run a command answered without typer, ending as typer ends on Ctrl-C and on a closed stdout."""
    try:
        command(*args)
    except KeyboardInterrupt:
        raise SystemExit(130) from None  # as typer ends on Ctrl-C
    except BrokenPipeError:
        # as typer ends when the reader of stdout has gone: code 1, and nothing more written to the pipe
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        raise SystemExit(1) from None


def run() -> None:
    """Console entry point (``segue``, ``python -m segue``).

    ``segue --version``, ``segue info FILE ... [--json]`` (:func:`quick_info`) and ``segue inbetween FILE -o OUT
    --gap A B ... [-q]`` (:func:`quick_inbetween`, the other options at their defaults) are answered without
    typer's parsing, which imports pydantic and takes longer than the first two commands' work: the same
    output, byte for byte, and the same exit codes (``inbetween`` calls the typer command's function itself,
    with the values typer would pass). Every other command line goes to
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
        _quick(user_errors(show_info), [Path(name) for name in files], as_json)
        return
    given = quick_inbetween(arguments[1:]) if arguments[:1] == ["inbetween"] else None
    if given is not None:
        from .commands import inbetween

        _quick(lambda: inbetween(**{**option_defaults(inbetween), **given}))
        return
    from .commands import app

    app()


def __getattr__(name: str):
    """``segue.cli.app``: the typer application, imported on first use (PEP 562)."""
    if name == "app":
        from .commands import app

        return app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

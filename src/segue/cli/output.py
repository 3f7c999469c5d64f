"""The commands' consoles and their one-line errors and warnings, without typer: what ``segue info``'s quick
path (:func:`segue.cli.run`) shares with the typer commands (:mod:`segue.cli.commands`).

Bad input exits with code 2 and one line on stderr naming the problem, never a traceback; each warning is one
line on stderr.
"""

from __future__ import annotations

import functools
import sys
import warnings
from typing import TYPE_CHECKING, Callable

from ..character.bodymap import BodyMapError
from ..io.bvh import BVHError
from ..io.files import OverwriteError

if TYPE_CHECKING:
    from rich.console import Console

#: the exit code of bad input.
USER_ERROR_CODE = 2

#: exceptions that mean "bad input": reported in one line, exit code 2.
USER_ERRORS = (BVHError, BodyMapError, OverwriteError, ValueError, KeyError, FileNotFoundError, IsADirectoryError)


@functools.cache
def _console(stderr: bool) -> Console:
    from rich.console import Console

    return Console(stderr=stderr)


def console() -> Console:
    """The rich console of the commands' output (stdout), made on first use."""
    return _console(False)


def errors() -> Console:
    """The rich console of errors, warnings and progress bars (stderr), made on first use."""
    return _console(True)


def print_line(text: str, stderr: bool = False) -> None:
    """Print one line of plain text as the rich consoles print it without markup, highlighting, emoji or
    wrapping: with ``print`` itself where rich would write it unchanged (printable characters only: rich
    expands tabs and drops control characters), which spares rich's import to a command that prints no more.

    Parameters
    ----------
    text : str
        The line, without its newline.
    stderr : bool
        Print on stderr (:func:`errors`), else on stdout (:func:`console`).
    """
    if text.isprintable():
        print(text, file=sys.stderr if stderr else sys.stdout, flush=True)
    else:
        _console(stderr).print(text, markup=False, highlight=False, emoji=False, soft_wrap=True)


def fail(message: str) -> None:
    """Print ``segue: error: MESSAGE`` as one line on stderr and exit with code 2.

    Raises
    ------
    SystemExit
        Always, with code 2 (under typer as from a command's ``typer.Exit(2)``: the process ends with it, and
        typer's ``CliRunner`` records it as the exit code).
    """
    print_line(f"segue: error: {message}", stderr=True)
    raise SystemExit(USER_ERROR_CODE)


def user_errors(command: Callable) -> Callable:
    """A command that reports bad input as one line on stderr and exit code 2, and each warning as one line.

    Parameters
    ----------
    command : callable
        The command's function; the exceptions of :data:`USER_ERRORS` it raises mean bad input.

    Returns
    -------
    callable
        The wrapped function (``functools.wraps``: typer reads the same signature).
    """

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return command(*args, **kwargs)
            except USER_ERRORS as error:
                message = error.args[0] if isinstance(error, KeyError) and error.args else str(error)
                fail(message)
            finally:
                for warning in caught:
                    print_line(f"segue: warning: {warning.message}", stderr=True)

    return wrapper

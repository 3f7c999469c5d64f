"""Safe output files: atomic writes (temporary file + rename) that never overwrite an input."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


class OverwriteError(ValueError):
    """Raised when an output path is one of the inputs."""


def check_not_input(path: str | os.PathLike, inputs: Iterable[str | os.PathLike | None]) -> None:
    """Refuse an output path that names one of the inputs.

    Parameters
    ----------
    path : path-like
        The output.
    inputs : iterable of path-like or None
        The inputs (None entries are skipped).

    Raises
    ------
    OverwriteError
        If ``path`` names the same file as any of ``inputs``.
    """
    target = Path(path)
    for source in inputs:
        if source is None:
            continue
        source = Path(source)
        same = target.exists() and source.exists() and os.path.samefile(target, source)
        if same or target.resolve() == source.resolve():
            raise OverwriteError(f"{target}: refusing to overwrite the input file {source}")


def read_json(path: str | os.PathLike, what: str):
    """The parsed JSON of a file segue wrote (a batch record, a saved library's manifest); the files users write
    by hand are read by their own readers, which name the line (:class:`segue.io.textfiles.JSONDocument`).

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What the file holds, for the message, e.g. ``"the batch record"``.

    Raises
    ------
    ValueError
        ``"<path>: cannot read <what> (<reason>)"`` when the file cannot be opened or is not JSON.
    """
    try:
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    except (OSError, UnicodeDecodeError, RecursionError, json.JSONDecodeError) as error:
        raise ValueError(f"{os.fspath(path)}: cannot read {what} ({error})") from None


@contextmanager
def atomic_write(
    path: str | os.PathLike, mode: str = "w", inputs: Iterable[str | os.PathLike | None] = (), **kwargs
) -> Iterator[IO]:
    """Open a temporary file beside ``path`` for writing; rename it onto ``path`` only when the block succeeds.

    Readers never see a half-written file and a failure leaves any existing ``path`` as it was.

    Parameters
    ----------
    path : path-like
        The output file; its folder must exist.
    mode : str
        The :func:`open` mode (text or binary writing).
    inputs : iterable of path-like or None
        Files that must not be overwritten (see :func:`check_not_input`).
    **kwargs
        Passed to :func:`open` (e.g. ``newline``, ``encoding``).

    Yields
    ------
    file object
        The temporary file.
    """
    target = Path(path)
    check_not_input(target, inputs)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"{target}: the folder {directory} does not exist")
    fd, temporary = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(temporary, 0o644)
        os.replace(temporary, target)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise


def write_text(path: str | os.PathLike, text: str, inputs: Iterable[str | os.PathLike | None] = ()) -> None:
    """Write text atomically (:func:`atomic_write`) as UTF-8 with ``\n`` line ends on every platform.

    Parameters
    ----------
    path : path-like
        The output file; its folder must exist.
    text : str
        The whole file.
    inputs : iterable of path-like or None
        Files that must not be overwritten.
    """
    with atomic_write(path, "w", inputs=inputs, newline="\n", encoding="utf-8") as handle:
        handle.write(text)

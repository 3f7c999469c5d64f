"""Safe output files: atomic writes (temporary file + rename) that never overwrite an input."""

from __future__ import annotations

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

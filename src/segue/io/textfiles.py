"""What every reader of users' text files shares: the error naming the file and line, the file's text quoted
in it, and numbers read as files write them."""

from __future__ import annotations

#: characters of a file's text an error message shows (a word, a name, a line) before it cuts it short.
QUOTED_CHARACTERS = 40


class InputFileError(ValueError):
    """A malformed input file. ``path``, ``line`` (1-based, or None) and ``reason`` are kept as attributes; the
    message is ``"path, line N: reason"`` (``"path: reason"`` without a line)."""

    def __init__(self, path: str, line: int | None, reason: str):
        self.path, self.line, self.reason = path, line, reason
        where = f"{path}, line {line}" if line else str(path)
        super().__init__(f"{where}: {reason}")


def quoted(text: str) -> str:
    """``text`` as an error message quotes it: its repr (one line, whatever it holds), cut after
    :data:`QUOTED_CHARACTERS` characters (a file's word can be megabytes long)."""
    if len(text) <= QUOTED_CHARACTERS:
        return repr(text)
    return f"{text[:QUOTED_CHARACTERS]!r}… ({len(text)} characters)"


def shortened(text: str) -> str:
    """``text`` of one line (a count, a checked word) cut after :data:`QUOTED_CHARACTERS` characters, unquoted."""
    if len(text) <= QUOTED_CHARACTERS:
        return text
    return f"{text[:QUOTED_CHARACTERS]}… ({len(text)} characters)"


def decimal_number(text: str) -> float | None:
    """The value of a number written in ASCII (as ``np.loadtxt`` reads BVH motion rows), else None.

    ``float`` also reads ``1_000`` and other scripts' digits (``٣``, ``１``), which ``np.loadtxt`` refuses: a
    BVH header's numbers are held to the rows' rule.
    """
    if not text.isascii() or "_" in text:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def whole_number(text: str) -> int | None:
    """The value of a count written in ASCII digits (``CHANNELS 6``, ``Frames: 120``), else None.

    ``str.isdigit`` is also true of ``³`` and ``٣``, which ``int`` refuses or reads. A count past 18 digits
    reads as 10**18 (more than any file holds; ``int`` refuses thousands of digits).
    """
    if not (text.isascii() and text.isdigit()):
        return None
    digits = text.lstrip("0")
    return int(digits or "0") if len(digits) <= 18 else 10**18

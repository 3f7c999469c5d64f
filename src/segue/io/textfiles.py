"""What every reader of users' text files shares: the error naming the file and line, the file's text quoted
in it, and numbers read as files write them."""

from __future__ import annotations

#: characters of a file's text an error message shows (a word, a name, a line) before it cuts it short.
QUOTED_CHARACTERS = 40


class InputFileError(ValueError):
    """A malformed input file: the message is ``"path, line N: reason"`` (``"path: reason"`` without a line).

    Parameters
    ----------
    path : str
        The file.
    line : int or None
        1-based line number, or None where no line is to blame (an empty or binary file).
    reason : str
        What is wrong, and what was expected.

    Attributes
    ----------
    path, line, reason
        As given.
    """

    def __init__(self, path: str, line: int | None, reason: str):
        self.path, self.line, self.reason = path, line, reason
        where = f"{path}, line {line}" if line else str(path)
        super().__init__(f"{where}: {reason}")


def quoted(text: str) -> str:
    """A file's text as an error message quotes it.

    Parameters
    ----------
    text : str
        A word, a name or a line of the file (a word of a broken file can be megabytes long).

    Returns
    -------
    str
        Its repr (one line, whatever it holds), cut after :data:`QUOTED_CHARACTERS` characters with the length
        said: ``'xxxx'… (140000 characters)``.
    """
    if len(text) <= QUOTED_CHARACTERS:
        return repr(text)
    return f"{text[:QUOTED_CHARACTERS]!r}… ({len(text)} characters)"


def shortened(text: str) -> str:
    """Checked text of one line (a count in digits) as an error message shows it, unquoted.

    Parameters
    ----------
    text : str
        Text known to hold no line break or control character.

    Returns
    -------
    str
        ``text``, cut after :data:`QUOTED_CHARACTERS` characters with the length said.
    """
    if len(text) <= QUOTED_CHARACTERS:
        return text
    return f"{text[:QUOTED_CHARACTERS]}… ({len(text)} characters)"


def decimal_number(text: str) -> float | None:
    """The value of a number written in ASCII, as ``np.loadtxt`` reads BVH motion rows.

    ``float`` also reads ``1_000`` and other scripts' digits (``٣``, ``１``), which ``np.loadtxt`` refuses: a
    BVH header's numbers are held to the rows' rule.

    Parameters
    ----------
    text : str
        One word of the file.

    Returns
    -------
    float or None
        Its value (``nan`` and ``inf`` included: the caller says whether they may stand), None if it is not a
        number.
    """
    if not text.isascii() or "_" in text:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def whole_number(text: str) -> int | None:
    """The value of a count written in ASCII digits (``CHANNELS 6``, ``Frames: 120``).

    ``str.isdigit`` is also true of ``³`` and ``٣``, which ``int`` refuses or reads.

    Parameters
    ----------
    text : str
        The count as the file writes it.

    Returns
    -------
    int or None
        Its value, 10**18 for a count past 18 digits (more than any file holds; ``int`` refuses thousands of
        digits), None if it is not ASCII digits.
    """
    if not (text.isascii() and text.isdigit()):
        return None
    digits = text.lstrip("0")
    return int(digits or "0") if len(digits) <= 18 else 10**18

"""What every reader of users' text files shares: the error naming the file and line, the file's text quoted
in it, and numbers read as files write them."""

from __future__ import annotations

import bisect
import json
import math
import os
import re
import sys
from typing import NoReturn

from ..model.checks import QUOTED_CHARACTERS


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


def read_text(path: str | os.PathLike, error: type[InputFileError], what: str) -> str:
    """The text of a user's UTF-8 file (a byte order mark read past), its line ends made ``\\n``.

    Parameters
    ----------
    path : path-like
        The file.
    error : type
        The reader's :class:`InputFileError` subclass, raised for a file that cannot be read or is not UTF-8.
    what : str
        The kind of file, for messages: ``"contacts file"``.

    Returns
    -------
    str
        The text.

    Raises
    ------
    FileNotFoundError
        ``"<path>: no such <what>"``.
    InputFileError
        Of type ``error``: the file cannot be read, or the line of its first byte that is not UTF-8.
    """
    source = os.fspath(path)
    try:
        with open(path, "rb") as handle:
            raw = handle.read()
    except FileNotFoundError:
        raise FileNotFoundError(f"{source}: no such {what}") from None
    except OSError as failure:
        raise error(source, None, f"cannot read the {what} ({failure.strerror or failure})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as failure:
        line = raw.count(b"\n", 0, failure.start) + 1
        byte = raw[failure.start : failure.start + 1].hex()
        raise error(source, line, f"byte 0x{byte} is not UTF-8 text: expected a {what}") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")


JSON_SPACE = re.compile(r"[ \t\n\r]*")
_JSON_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')  # strings (skipped whole) and brackets
#: digits of a JSON integer past which it is read as infinite (``int`` refuses thousands of digits).
LONGEST_INTEGER = 4000


def json_integer(digits: str) -> int | float:
    """A JSON integer; past :data:`LONGEST_INTEGER` digits, ``inf`` (or ``-inf``)."""
    return int(digits) if len(digits) <= LONGEST_INTEGER else float("-inf" if digits.startswith("-") else "inf")


class LineIndex:
    """Line numbers (1-based) of character positions in a text."""

    def __init__(self, text: str):
        self.starts = [match.end() for match in re.finditer("\n", text)]

    def line(self, position: int) -> int:
        """The line of character ``position``."""
        return bisect.bisect_right(self.starts, position) + 1


def too_deep(text: str, deepest: int) -> int | None:
    """Where ``text`` (JSON) first nests deeper than ``deepest`` lists and objects, else None (brackets in
    strings skipped; in text that is not JSON, a guess)."""
    depth = 0
    for token in _JSON_TOKEN.finditer(text):
        bracket = token.group()
        if bracket in "[{":
            depth += 1
            if depth > deepest:
                return token.start()
        elif bracket in "]}":
            depth -= 1
    return None


def decode_json(text: str, source: str, error: type[InputFileError], what: str, deepest: int) -> object:
    """The value of a user's JSON text, or the error naming the line where it is not JSON.

    Parameters
    ----------
    text : str
        The file's text (:func:`read_text`).
    source : str
        The file, for messages.
    error : type
        The reader's :class:`InputFileError` subclass.
    what : str
        What the file holds, for messages: ``"support points as in segue.io.support_points"``.
    deepest : int
        How deeply the form nests lists and objects; deeper is refused (before json's recursion limit).

    Returns
    -------
    object
        The decoded value (integers past :data:`LONGEST_INTEGER` digits infinite, ``NaN`` and ``Infinity``
        as floats: the reader says whether they may stand).
    """
    try:
        data = json.loads(text, parse_int=json_integer)
    except json.JSONDecodeError as failure:
        raise error(
            source, failure.lineno, f"not valid JSON ({failure.msg}, column {failure.colno}); expected {what}"
        ) from None
    except RecursionError:  # json's way of refusing thousands of nested lists
        data = None
    deep = too_deep(text, deepest)
    if deep is not None:
        raise error(source, LineIndex(text).line(deep), f"nested deeper than {what} ({deepest} levels)")
    return data


def json_lines(text: str) -> dict[tuple, int]:
    """The line of every value of a JSON text (valid JSON, decoded once), by its path of keys and indices.

    Parameters
    ----------
    text : str
        The text.

    Returns
    -------
    dict
        ``{(): line of the whole value, ("points", 0, "frames"): line of that value, ...}``; of a key given
        twice, the last (as in the decoded object).
    """
    lines = LineIndex(text)
    decoder = json.JSONDecoder(parse_int=json_integer)
    found: dict[tuple, int] = {}
    containers: list[list] = []  # [bracket, path, items so far] of each open list or object

    def skip(position: int) -> int:
        return JSON_SPACE.match(text, position).end()

    def member(position: int, parent: tuple) -> tuple[int, tuple]:
        key, position = json.decoder.scanstring(text, position + 1)
        return skip(skip(position) + 1), parent + (key,)  # past ':'

    position, path = skip(0), ()
    while True:
        found[path] = lines.line(position)
        bracket = text[position]
        if bracket in "[{":
            position = skip(position + 1)
            if text[position] not in "]}":
                containers.append([bracket, path, 0])
                position, path = member(position, path) if bracket == "{" else (position, path + (0,))
                continue
            position += 1
        else:
            _, position = decoder.raw_decode(text, position)
        while containers:  # after a value: the next member or item, or the end of its containers
            position = skip(position)
            bracket, parent, count = containers[-1]
            if text[position] == ",":
                containers[-1][2] = count + 1
                position = skip(position + 1)
                position, path = member(position, parent) if bracket == "{" else (position, parent + (count + 1,))
                break
            position += 1
            containers.pop()
        else:
            return found


def json_number(value: object) -> bool:
    """Whether a decoded JSON value is a finite number a float holds (``true`` and ``false`` are not; nor is an
    integer past the largest float)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= sys.float_info.max if isinstance(value, int) else math.isfinite(value)


def json_shown(value: object) -> str:
    """A decoded JSON value as an error message shows it: one line, cut short; nested lists and objects by
    their kind."""
    inner = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
    if any(isinstance(item, (list, dict)) for item in inner):
        return "a nested list" if isinstance(value, list) else "an object"
    return shortened(repr(value))


class JSONDocument:
    """A user's JSON file decoded, with the line of each of its values, for a reader to check its form.

    Parameters
    ----------
    source : str
        Names the file (or the data) in messages.
    data : object
        The decoded value.
    lines : dict
        The line of each value by its path of keys and indices (:func:`json_lines`); empty for data that did
        not come from a file.
    error : type
        The reader's :class:`InputFileError` subclass, raised by :meth:`fail`.
    """

    def __init__(self, source: str, data: object, lines: dict[tuple, int], error: type[InputFileError]):
        self.source, self.data, self.lines, self.error = source, data, lines, error

    @classmethod
    def read(
        cls, path: str | os.PathLike, error: type[InputFileError], kind: str, expected: str, deepest: int
    ) -> JSONDocument:
        """Read and decode a file (:func:`read_text`, :func:`decode_json`): ``kind`` as ``"mapping file"``,
        ``expected`` says what its JSON holds, ``deepest`` how deeply its form nests."""
        source = os.fspath(path)
        text = read_text(path, error, kind)
        data = decode_json(text, source, error, expected, deepest)
        return cls(source, data, json_lines(text), error)

    def line(self, at: tuple) -> int | None:
        """The line of the value at path ``at`` (of its nearest enclosing value found), None without lines."""
        while at not in self.lines and at:
            at = at[:-1]
        return self.lines.get(at)

    def only(self, at: tuple, value: dict, known: tuple[str, ...], what: str = "field", prefix: str = "") -> None:
        """Fail at the first key of the object ``value`` (at path ``at``) that is not one of ``known``:
        ``"<prefix>unknown <what> 'key' (expected <known>)"``."""
        unknown = [key for key in value if key not in known]
        if unknown:
            known_list = ", ".join(known)
            self.fail(at + (unknown[0],), f"{prefix}unknown {what} {json_shown(unknown[0])} (expected {known_list})")

    def fail(self, at: tuple, reason: str) -> NoReturn:
        """Raise the reader's error for the value at path ``at``: the file, its line and ``reason``."""
        raise self.error(self.source, self.line(at), reason)

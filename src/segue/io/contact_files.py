"""Contact files: the JSON and CSV forms users edit (``--contacts`` on the command line).

**JSON**: an object whose keys are contact points (``left_heel``, ``left_toe``, ``right_heel``, ``right_toe``)
or whole feet (``left``, ``right``: heel and toe alike), each a list of ``[start, stop]`` frame intervals,
0-based, ``stop`` excluded (as in ``--frames A:B``); an optional ``"frames"`` key gives the clip's frame count
and is checked against it. Points left out have no contact. Example::

    {"frames": 120, "left": [[0, 30], [60, 90]], "right_heel": [[25, 70]], "right_toe": [[25, 80]]}

**CSV**: a header row naming ``frame`` and any of the contact points (or ``left``/``right``), then one row per
frame with ``0``/``1`` (or ``true``/``false``) per column; every frame of the clip appears exactly once.
Both are UTF-8 (a byte order mark is allowed). :func:`write_contacts` writes either form, chosen by the file's
extension. A malformed file raises :class:`ContactFileError` naming the file, the line and what was expected.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

from ..model.checks import expect_instance, expect_path, expect_whole, quoted
from ..model.contacts import CONTACT_POINTS, FEET, FOOT_POINTS, Contacts
from .files import atomic_write
from .textfiles import (
    JSON_SPACE,
    InputFileError,
    LineIndex,
    decode_json,
    json_integer,
    json_shown,
    read_text,
    whole_number,
)


class ContactFileError(InputFileError):
    """A malformed contacts file: a ``ValueError`` whose ``path``, ``line`` (None for an empty file) and
    ``reason`` say where and what was expected (:class:`~segue.io.textfiles.InputFileError`)."""


#: how deep a contacts file nests (an object of lists of [start, stop]); deeper is refused.
_DEEPEST = 3


def read_contacts(path: str | os.PathLike, num_frames: int) -> Contacts:
    """Read user contacts from a JSON or CSV file (module docstring).

    Parameters
    ----------
    path : path-like
        The file; ``.csv`` is read as CSV, anything else as JSON (UTF-8, a byte order mark allowed).
    num_frames : int
        Frames ``F`` of the clip the contacts are for.

    Returns
    -------
    Contacts
        ``F`` frames.

    Raises
    ------
    ContactFileError
        A ``ValueError`` naming the file, the line and what is wrong (not JSON or CSV, unknown point, bad
        interval, wrong frame count, a frame missing or repeated).
    FileNotFoundError
        If there is no such file.
    """
    expect_path(path)
    expect_whole(num_frames, "num_frames", 1)
    path = Path(path)
    text = read_text(path, ContactFileError, "contacts file")
    if path.suffix.lower() == ".csv":
        return _contacts_from_csv(text, num_frames, str(path))
    return _contacts_from_json(text, num_frames, str(path))


def contacts_from_dict(data: dict, num_frames: int, source: str = "contacts") -> Contacts:
    """Contacts from the JSON form ``{point or foot: [[start, stop], ...], "frames": F}`` (module docstring).

    Parameters
    ----------
    data : dict
        The parsed JSON.
    num_frames : int
        Frames ``F`` of the clip.
    source : str
        Names the data in error messages.

    Returns
    -------
    Contacts
        ``F`` frames.

    Raises
    ------
    ContactFileError
        Naming ``source`` and what is wrong (without a line: a dict has none).
    """
    if not isinstance(data, dict):
        raise ContactFileError(source, None, "expected an object mapping contact points to [start, stop] intervals")
    return _contacts_from_members([(key, value, None, None) for key, value in data.items()], num_frames, source)


def _contacts_from_json(text: str, num_frames: int, source: str) -> Contacts:
    """Contacts from a JSON file's text: decoded, then checked member by member with the lines they are on."""
    data = decode_json(
        text, source, ContactFileError, "a contacts file as in docs/contacts.md (an object of lists of [start, stop])",
        _DEEPEST,
    )
    lines = LineIndex(text)
    if not isinstance(data, dict):
        start = JSON_SPACE.match(text).end()
        raise ContactFileError(
            source, lines.line(start), "expected an object mapping contact points to [start, stop] intervals"
        )
    return _contacts_from_members(_members(text, lines), num_frames, source)


def _members(text: str, lines: LineIndex) -> list[tuple[str, object, int, list[int] | None]]:
    """The members of the JSON object ``text`` (valid JSON, an object, already decoded once):
    ``(key, value, line of the key, line of each item if the value is a list)``, in file order."""
    decoder = json.JSONDecoder(parse_int=json_integer)

    def skip(position: int) -> int:
        return JSON_SPACE.match(text, position).end()

    def after_comma(position: int) -> int:
        position = skip(position)
        return skip(position + 1) if text[position] == "," else position

    members = []
    position = skip(skip(0) + 1)  # past '{'
    while text[position] != "}":
        key_line = lines.line(position)
        key, position = json.decoder.scanstring(text, position + 1)
        position = skip(skip(position) + 1)  # past ':'
        if text[position] != "[":
            value, position = decoder.raw_decode(text, position)
            members.append((key, value, key_line, None))
        else:
            items, item_lines = [], []
            position = skip(position + 1)
            while text[position] != "]":
                item_lines.append(lines.line(position))
                item, position = decoder.raw_decode(text, position)
                items.append(item)
                position = after_comma(position)
            members.append((key, items, key_line, item_lines))
            position += 1
        position = after_comma(position)
    return members


def _contacts_from_members(
    members: list[tuple[str, object, int | None, list[int] | None]], num_frames: int, source: str
) -> Contacts:
    """Contacts from an object's members ``(key, value, line or None, item lines or None)``; the last of a
    repeated key counts (as in a decoded dict)."""
    last = {key: index for index, (key, *_) in enumerate(members)}
    members = [member for index, member in enumerate(members) if last[member[0]] == index]
    members.sort(key=lambda member: member[0] != "frames")  # a file written for another clip says so first
    masks = {name: np.zeros(num_frames, dtype=bool) for name in CONTACT_POINTS}
    for key, spans, line, item_lines in members:
        if key == "frames":
            if spans != num_frames:
                raise ContactFileError(
                    source, line, f"written for {json_shown(spans)} frames, the clip has {num_frames}"
                )
            continue
        if key not in CONTACT_POINTS and key not in FEET:
            raise ContactFileError(
                source, line, f"unknown contact point {quoted(str(key))} (expected {', '.join(CONTACT_POINTS + FEET)})"
            )
        if not isinstance(spans, list):
            raise ContactFileError(
                source, line, f"{key}: expected a list of [start, stop] intervals, found {json_shown(spans)}"
            )
        for number, span in enumerate(spans):
            where = item_lines[number] if item_lines else line
            valid = (
                isinstance(span, list) and len(span) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in span)
            )
            if not valid:
                raise ContactFileError(
                    source, where, f"{key}: interval {json_shown(span)} is not [start, stop] in whole frames"
                )
            start, stop = span
            if not 0 <= start < stop <= num_frames:
                raise ContactFileError(
                    source,
                    where,
                    f"{key}: interval [{json_shown(start)}, {json_shown(stop)}] must satisfy 0 <= start < stop <= "
                    f"{num_frames}",
                )
            for name in FOOT_POINTS.get(key, (key,)):
                masks[name][start:stop] = True
    return Contacts(**masks)


_TRUE = {"1", "true", "yes", "y", "t"}


_FALSE = {"0", "false", "no", "n", "f", ""}


def _csv_rows(text: str, source: str) -> list[tuple[int, list[str]]]:
    """The rows of a CSV text with the line each starts on (a quoted field may span lines); blank rows left out."""
    reader = csv.reader(io.StringIO(text))
    rows, line = [], 1
    try:
        for row in reader:
            if any(cell.strip() for cell in row):
                rows.append((line, row))
            line = reader.line_num + 1
    except csv.Error as error:
        raise ContactFileError(source, reader.line_num, f"not valid CSV ({error})") from None
    return rows


def _contacts_from_csv(text: str, num_frames: int, source: str) -> Contacts:
    rows = _csv_rows(text, source)
    if not rows:
        raise ContactFileError(
            source, None, "empty contacts file: expected a header row naming frame and contact points"
        )
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    if "frame" not in header:
        raise ContactFileError(source, header_line, "the header must name a 'frame' column and contact points")
    columns = [h for h in header if h != "frame"]
    for name in columns:
        if name not in CONTACT_POINTS and name not in FEET:
            raise ContactFileError(
                source,
                header_line,
                f"unknown column {quoted(name)} (expected frame, {', '.join(CONTACT_POINTS + FEET)})",
            )
    masks = {name: np.zeros(num_frames, dtype=bool) for name in CONTACT_POINTS}
    first_line = np.zeros(num_frames, dtype=np.intp)  # the line of each frame's row, 0 while it has none
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ContactFileError(source, line, f"{len(row)} values, the header has {len(header)}")
        values = dict(zip(header, (cell.strip().lower() for cell in row)))
        frame = whole_number(values["frame"])
        if frame is None:
            raise ContactFileError(source, line, f"frame {quoted(values['frame'])} is not a whole number")
        if not frame < num_frames:
            raise ContactFileError(source, line, f"frame {frame} is out of range 0..{num_frames - 1}")
        if first_line[frame]:
            raise ContactFileError(source, line, f"frame {frame} is repeated (first on line {first_line[frame]})")
        first_line[frame] = line
        for name in columns:
            if values[name] not in _TRUE | _FALSE:
                raise ContactFileError(source, line, f"{name} = {quoted(values[name])}, expected 0 or 1")
            if values[name] in _TRUE:
                for point in FOOT_POINTS.get(name, (name,)):
                    masks[point][frame] = True
    if len(rows) - 1 != num_frames:
        missing = np.flatnonzero(first_line == 0)
        raise ContactFileError(
            source, rows[-1][0], f"the file ends after {len(rows) - 1} frame rows, the clip has {num_frames} frames "
            f"(no row for frame {missing[0]}{' and others' if len(missing) > 1 else ''})"
        )
    return Contacts(**masks)


def write_contacts(contacts: Contacts, path: str | os.PathLike, inputs=()) -> None:
    """Write contacts as JSON intervals or, for a ``.csv`` path, one row per frame (module docstring).

    Parameters
    ----------
    contacts : Contacts
        The contacts.
    path : path-like
        The output file, written atomically.
    inputs : iterable of path-like
        Files that must not be overwritten.
    """
    expect_instance(contacts, Contacts, "contacts", "Contacts (segue.detect_contacts finds them)")
    expect_path(path)
    path = Path(path)
    with atomic_write(path, inputs=inputs, newline="") as handle:
        if path.suffix.lower() == ".csv":
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(("frame",) + CONTACT_POINTS)
            for frame, row in enumerate(contacts.array.astype(int)):
                writer.writerow((frame, *row))
        else:
            handle.write(json.dumps(contacts.as_dict()) + "\n")

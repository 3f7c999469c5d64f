"""Support-point files: extra points the body rests on (a seat, a hand on a rail), for balance (``--support-points``).

The file is ``{"points": [...]}`` (or the list alone), one object per point: either a fixed world position
``"position": [x, y, z]`` (file units) or a skeleton point followed over the frames, ``"joint": name`` (a joint or
``"<joint>/End Site"``); ``"frames"`` (optional) lists the 0-based ``[start, stop)`` intervals where it supports
the body, all frames when left out::

    {"points": [{"position": [0.5, 0.0, 0.3], "frames": [[10, 20]]}, {"joint": "LeftHand", "frames": [[20, 60]]}]}

This module checks the form (a malformed file raises :class:`SupportPointFileError` naming the file, the line of
the offending value and what was expected); :func:`segue.balance.support.read_support_points` makes support
points of it.
"""

from __future__ import annotations

import os

from .textfiles import InputFileError, JSONDocument, json_number, json_shown

#: the fields of a support point.
FIELDS = ("position", "joint", "frames")
#: how deeply the form nests: ``{"points": [{"frames": [[start, stop]]}]}``.
DEEPEST = 5


class SupportPointFileError(InputFileError):
    """A malformed support-point file: a ``ValueError`` whose ``path``, ``line`` (None for an empty file) and
    ``reason`` say where and what was expected (:class:`~segue.io.textfiles.InputFileError`)."""


def read_support_entries(path: str | os.PathLike) -> list[dict]:
    """The support points of a JSON file, checked (module docstring).

    Parameters
    ----------
    path : path-like
        The support-point file (UTF-8, a byte order mark allowed).

    Returns
    -------
    list of dict
        One ``{"position": (x, y, z) or None, "point": name or None, "frames": ((start, stop), ...)}`` per
        point, in the file's order; exactly one of ``position`` and ``point`` is given.

    Raises
    ------
    SupportPointFileError
        A ``ValueError`` naming the file, the line and what was expected: not UTF-8 or JSON, no list of points,
        an unknown field, neither or both of ``position`` and ``joint``, a position that is not three finite
        numbers, a joint that is not a name, frames that are not ``[start, stop]`` whole frames with
        ``0 <= start < stop``.
    FileNotFoundError
        If there is no such file.
    """
    document = JSONDocument.read(
        path, SupportPointFileError, "support-point file",
        'support points as in {"points": [{"position": [x, y, z], "frames": [[start, stop]]}, {"joint": name}]}',
        DEEPEST,
    )
    data = document.data
    if isinstance(data, dict):
        document.only((), data, ("points",))
        if "points" not in data:
            document.fail((), 'expected {"points": [...]} with one object per support point')
    entries, at = (data["points"], ("points",)) if isinstance(data, dict) else (data, ())
    if not isinstance(entries, list):
        document.fail(
            at, f'expected {{"points": [...]}} with one object per support point, found {json_shown(entries)}'
        )
    return [_entry(document, at + (number,), entry) for number, entry in enumerate(entries)]


def _entry(document: JSONDocument, at: tuple, entry: object) -> dict:
    """One support point of the file, checked: ``at`` is its path in the document."""
    number = at[-1]
    if not isinstance(entry, dict):
        document.fail(at, f'support point {number}: expected an object, found {json_shown(entry)}')
    document.only(at, entry, FIELDS, prefix=f"support point {number}: ")
    if ("position" in entry) == ("joint" in entry):
        document.fail(at, f'support point {number}: give either "position": [x, y, z] or "joint": name')
    position = entry.get("position")
    if "position" in entry:
        if not (isinstance(position, list) and len(position) == 3 and all(json_number(v) for v in position)):
            document.fail(
                at + ("position",), f"support point {number}: position must be 3 finite numbers [x, y, z], found "
                f"{json_shown(position)}"
            )
        position = tuple(float(v) for v in position)
    joint = entry.get("joint")
    if "joint" in entry and not (isinstance(joint, str) and joint):
        document.fail(
            at + ("joint",), f"support point {number}: joint must be a joint's name, found {json_shown(joint)}"
        )
    spans = entry.get("frames", [])
    if not isinstance(spans, list):
        document.fail(
            at + ("frames",), f"support point {number}: frames must be a list of [start, stop] intervals, found "
            f"{json_shown(spans)}"
        )
    for item, span in enumerate(spans):
        whole = isinstance(span, list) and len(span) == 2 and all(
            isinstance(v, int) and not isinstance(v, bool) for v in span
        )
        if not (whole and 0 <= span[0] < span[1]):
            document.fail(
                at + ("frames", item), f"support point {number}: interval {json_shown(span)} is not [start, stop] "
                "in whole frames with 0 <= start < stop"
            )
    return {"position": position, "point": joint, "frames": tuple((start, stop) for start, stop in spans)}

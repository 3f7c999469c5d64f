"""Joint-limit files: the JSON that gives the ranges of joints' Euler angles (``--limits`` on the command line).

The file maps joint names to ranges per axis letter of the joint's channel order, in degrees, ``null`` for an
axis left free::

    {"joints": {"LeftUpLeg": {"X": [-120, 40], "Y": [-40, 40], "Z": null}}}

This module reads and writes the form (a malformed file raises :class:`LimitFileError` naming the file, the line
of the offending value and what was expected); :class:`segue.feet.ik.JointLimits` matches the names and axes
with a skeleton.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping

from .files import atomic_write
from .textfiles import InputFileError, JSONDocument, json_number, json_shown

#: the axis letters a range is given for (in either case).
AXES = ("X", "Y", "Z")
#: how deeply the form nests: ``{"joints": {name: {axis: [lowest, highest]}}}``.
DEEPEST = 4


class LimitFileError(InputFileError):
    """A malformed joint-limit file: a ``ValueError`` whose ``path``, ``line`` (None for an empty file) and
    ``reason`` say where and what was expected (:class:`~segue.io.textfiles.InputFileError`)."""


def read_limit_ranges(
    path: str | os.PathLike, orders: Mapping[str, str] | None = None
) -> dict[str, dict[str, tuple[float, float] | None]]:
    """The ranges of a joint-limit file, checked (module docstring).

    Parameters
    ----------
    path : path-like
        The joint-limit file (UTF-8, a byte order mark allowed).
    orders : mapping, optional
        ``{joint name: rotation order}`` of the skeleton the file is for (``"ZXY"``); when given, every joint
        of the file must be one of them, with three rotation channels, and every axis one of its channels.

    Returns
    -------
    dict
        ``{joint name: {axis letter: (lowest, highest) degrees, or None for free}}``, in the file's order
        (axis letters as written).

    Raises
    ------
    LimitFileError
        A ``ValueError`` naming the file, the line and what was expected: not UTF-8 or JSON, no ``"joints"``
        object, ranges that are not an object per joint, an axis that is not X, Y or Z, bounds that are not
        ``[lowest, highest]`` finite degrees; with ``orders``, a joint not in the skeleton, a joint without three
        rotation channels, an axis that is not one of the joint's channels.
    FileNotFoundError
        If there is no such file.
    """
    document = JSONDocument.read(
        path, LimitFileError, "joint-limit file",
        'joint limits as in {"joints": {"LeftUpLeg": {"X": [-120, 40], "Y": [-40, 40], "Z": null}}}', DEEPEST,
    )
    data = document.data
    if not isinstance(data, dict) or not isinstance(data.get("joints"), dict):
        document.fail(
            ("joints",) if isinstance(data, dict) else (),
            "expected an object with a 'joints' object mapping joint names to ranges",
        )
    document.only((), data, ("joints",))
    joints = {}
    for name, ranges in data["joints"].items():
        at = ("joints", name)
        if not name:
            document.fail(at, "a joint without a name: expected joint names as the skeleton spells them")
        if not isinstance(ranges, dict):
            document.fail(
                at, f'joint {json_shown(name)}: expected an object of axis ranges like {{"X": [-30, 30]}}, found '
                f"{json_shown(ranges)}"
            )
        if orders is not None:
            _check_joint(document, at, name, ranges, orders)
        joints[name] = {axis: _bounds(document, at + (axis,), name, axis, bounds) for axis, bounds in ranges.items()}
    return joints


def _check_joint(document: JSONDocument, at: tuple, name: str, ranges: dict, orders: Mapping[str, str]) -> None:
    """A joint of the file held to the skeleton's rotation ``orders``."""
    if name not in orders:
        document.fail(at, f"no joint named {json_shown(name)} in the skeleton")
    order = orders[name]
    if len(order) != 3:
        document.fail(at, f"joint {json_shown(name)} has {len(order)} rotation channels; only 3 can be limited")
    for axis in ranges:
        if axis.upper() not in order:
            document.fail(at + (axis,), f"joint {json_shown(name)}: axis {json_shown(axis)} is not one of its channels "
                          f"{order}")


def _bounds(document: JSONDocument, at: tuple, name: str, axis: str, bounds) -> tuple[float, float] | None:
    """``(lowest, highest)`` of one axis of the file, or None for a free axis; ``at`` is its path."""
    if axis.upper() not in AXES:
        document.fail(at, f"joint {json_shown(name)}: axis {json_shown(axis)} is not one of X, Y, Z")
    if bounds is None:
        return None
    if not (isinstance(bounds, list) and len(bounds) == 2 and all(json_number(b) for b in bounds)
            and bounds[0] <= bounds[1]):
        document.fail(
            at, f"joint {json_shown(name)} axis {axis}: expected [lowest, highest] finite degrees, found "
            f"{json_shown(bounds)}"
        )
    return bounds[0], bounds[1]


def write_limit_ranges(path: str | os.PathLike, joints: dict[str, dict[str, tuple[float, float] | None]]) -> None:
    """Write ranges as a joint-limit file :func:`read_limit_ranges` reads back, atomically.

    Parameters
    ----------
    path : path-like
        The JSON file to write.
    joints : dict
        ``{joint name: {axis letter: (lowest, highest) degrees, or None for free}}``.
    """
    ranges = {name: {axis: None if b is None else [float(b[0]), float(b[1])] for axis, b in axes.items()}
              for name, axes in joints.items()}
    with atomic_write(path, encoding="utf-8") as handle:
        handle.write(json.dumps({"joints": ranges}, indent=1) + "\n")

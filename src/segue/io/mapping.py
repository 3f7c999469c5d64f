"""Body-map mapping files: the JSON a user writes to say which joints are the limbs, spine and head of a rig.

The file is an object naming joints (or ``"<joint>/End Site"``) for any of the parts of a body map: limbs
(:data:`LIMB_PARTS`) are objects with ``upper``, ``middle`` and ``end`` (required) and ``tip``, ``girdle``
(optional); ``spine`` and ``neck`` are lists of names; the other parts (:data:`POINT_PARTS`) one name, or null.
``docs/skeletons.md`` shows an example. This module checks the form (a malformed file raises
:class:`MappingFileError` naming the file, the line of the offending value and what was expected);
:func:`segue.character.bodymap.find_body_map` looks the names up in a skeleton.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from .textfiles import InputFileError, JSONDocument, json_shown

#: the limbs a mapping may name, each an object of :data:`LIMB_POINTS`.
LIMB_PARTS = ("left_leg", "right_leg", "left_arm", "right_arm")
#: the points of a limb: the first three are required.
LIMB_POINTS = ("upper", "middle", "end", "tip", "girdle")
#: the parts that are lists of joint names.
CHAIN_PARTS = ("spine", "neck")
#: the parts that are one name (or null), ``method`` included as the body map's field of that name (text, read
#: back from :meth:`segue.character.bodymap.BodyMap.named` and not a joint).
POINT_PARTS = ("pelvis", "chest", "head", "head_top", "method")
#: how deeply the form nests: ``{"left_leg": {"upper": name}}``, ``{"spine": [name]}``.
DEEPEST = 2


class MappingFileError(InputFileError):
    """A malformed body-map mapping (file or dict): a ``ValueError`` whose ``path`` (``"the mapping"`` for a
    dict), ``line`` (None for an empty file or a dict) and ``reason`` say where and what was expected
    (:class:`~segue.io.textfiles.InputFileError`)."""


def read_mapping(mapping: dict | str | os.PathLike, lookup: Callable[[str], int] | None = None) -> dict:
    """The mapping of a JSON file, or of a dict in the same form, checked (module docstring).

    Parameters
    ----------
    mapping : dict or path-like
        The mapping itself, or the path of its JSON file (UTF-8, a byte order mark allowed).
    lookup : callable, optional
        ``lookup(name)``: the point a joint name stands for in the skeleton (``KeyError`` saying why a name
        is not one, reported at its line); when given, the result holds points instead of names.

    Returns
    -------
    dict
        ``{part: name}`` for points, ``{part: [name, ...]}`` for chains, ``{part: {point: name or None}}`` for
        limbs, in the file's order (points instead of names with ``lookup``).

    Raises
    ------
    MappingFileError
        A ``ValueError`` naming the file (or "the mapping" for a dict), the line and what was expected: not
        UTF-8 or JSON, an unknown part, a limb without ``upper``, ``middle`` and ``end``, a name that is not text
        (or, with ``lookup``, not a point of the skeleton).
    FileNotFoundError
        If there is no such file.
    TypeError
        If ``mapping`` is neither a dict nor a path.
    """
    if isinstance(mapping, dict):
        return check_mapping(JSONDocument("the mapping", mapping, {}, MappingFileError), lookup)
    if not isinstance(mapping, (str, os.PathLike)):
        raise TypeError(f"mapping: expected a dict or the path of a mapping file, got {type(mapping).__name__}")
    return check_mapping(JSONDocument.read(
        mapping, MappingFileError, "mapping file",
        'a body-map mapping as in {"left_leg": {"upper": "LeftUpLeg", "middle": "LeftLeg", "end": "LeftFoot"}}',
        DEEPEST,
    ), lookup)


def check_mapping(document: JSONDocument, lookup: Callable[[str], int] | None = None) -> dict:
    """A decoded mapping checked (see :func:`read_mapping`).

    Parameters
    ----------
    document : JSONDocument
        The decoded JSON (or a dict given in its place, without lines) and its error type.
    lookup : callable, optional
        As in :func:`read_mapping`.

    Returns
    -------
    dict
        As :func:`read_mapping`.
    """
    data = document.data
    if not isinstance(data, dict):
        document.fail((), f"expected an object naming joints for parts of the body, found {json_shown(data)}")
    document.only((), data, tuple(sorted(LIMB_PARTS + CHAIN_PARTS + POINT_PARTS)))
    result: dict = {}
    for key, value in data.items():
        at = (key,)
        if key in LIMB_PARTS:
            if not isinstance(value, dict) or not {"upper", "middle", "end"} <= set(value):
                document.fail(at, f"{key} needs 'upper', 'middle' and 'end', found {json_shown(value)}")
            document.only(at, value, LIMB_POINTS, "point", prefix=f"{key}: ")
            result[key] = {
                point: _name(document, at + (point,), name, lookup, optional=True) for point, name in value.items()
            }
        elif key in CHAIN_PARTS:
            if not isinstance(value, list):
                document.fail(at, f"{key}: expected a list of joint names, found {json_shown(value)}")
            result[key] = [_name(document, at + (index,), name, lookup) for index, name in enumerate(value)]
        elif key == "method":  # how the map was found, as BodyMap.named writes it: text, never looked up
            result[key] = _name(document, at, value, None, optional=True)
        else:
            result[key] = _name(document, at, value, lookup, optional=True)
    return result


def _name(document: JSONDocument, at: tuple, value, lookup: Callable[[str], int] | None,
          optional: bool = False) -> str | int | None:
    """A joint name of the mapping at path ``at``, or its point with ``lookup`` (None where a part may be left
    empty)."""
    if value is None and optional:
        return None
    if not isinstance(value, str):
        document.fail(at, f"{at[0]}: expected a joint name, found {json_shown(value)}")
    if lookup is None:
        return value
    try:
        return lookup(value)
    except KeyError as error:
        document.fail(at, f"{at[0]}: {error.args[0] if error.args else error}")

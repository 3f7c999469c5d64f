"""Arguments checked at the door of public functions: each guard names the argument and says what it accepts.

A wrong type raises ``TypeError``, a value of the right type that is out of range or of the wrong shape
``ValueError``; the message starts with the argument's name: ``"fps: expected a number, got str '30'"``. The guards
of the model's own types are beside them: :func:`segue.model.motion.expect_motion`,
:func:`segue.model.skeleton.expect_skeleton`, :func:`segue.model.contacts.expect_contacts`.
"""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

#: characters of a text an error message shows (a word, a name, a line) before it cuts it short.
QUOTED_CHARACTERS = 40


def quoted(text: str) -> str:
    """Text as an error message quotes it (a file's, or a name given).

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


def _shown(value: object) -> str:
    """A value as a message shows it: its type and repr cut short (an array by its shape)."""
    if isinstance(value, np.ndarray):
        return f"an array of shape {value.shape}"
    text = repr(value)
    return f"{type(value).__name__} {text}" if len(text) <= 60 else f"a {type(value).__name__}"


def expect_instance(value: object, kind: type | tuple[type, ...], name: str, expected: str) -> object:
    """``value`` when it is an instance of ``kind``, else TypeError ``"<name>: expected <expected>, got ..."``."""
    if not isinstance(value, kind):
        raise TypeError(f"{name}: expected {expected}, got {_shown(value)}")
    return value


def expect_flag(value: object, name: str) -> bool:
    """``value`` when it is a bool (``numpy.bool_`` included), else TypeError naming ``name``."""
    return bool(expect_instance(value, (bool, np.bool_), name, "True or False"))


def expect_path(value: object, name: str = "path") -> str | os.PathLike:
    """``value`` when it is a path (``str`` or path-like), else TypeError naming ``name``."""
    return expect_instance(value, (str, os.PathLike), name, "a file path (str or pathlib.Path)")


def expect_whole(value: object, name: str, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` when it is a whole number (``numpy`` integers included, bools not) in
    ``low..high`` (either end optional, both included), else TypeError or ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected a whole number, got {_shown(value)}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f"{low} to {high}" if low is not None and high is not None else (
            f"at least {low}" if low is not None else f"at most {high}"
        )
        raise ValueError(f"{name}: expected a whole number {bounds}, got {value}")
    return value


def expect_positive(value: object, name: str, zero: bool = False) -> float:
    """``value`` as a ``float`` when it is a finite real number above 0 (or 0 itself with ``zero``), else
    TypeError or ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a number, got {_shown(value)}")
    value = float(value)
    if not (math.isfinite(value) and (value >= 0 if zero else value > 0)):
        raise ValueError(f"{name}: expected a finite number {'>= 0' if zero else '> 0'}, got {value}")
    return value


def expect_choice(value: object, choices: tuple[str, ...], name: str) -> str:
    """``value`` when it is one of ``choices``, else TypeError or ValueError naming ``name`` and them."""
    expect_instance(value, str, name, f"one of {', '.join(map(repr, choices))}")
    if value not in choices:
        raise ValueError(f"{name} {value!r}: expected one of {', '.join(map(repr, choices))}")
    return value


def expect_array(value: object, shape: tuple, name: str, meaning: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` (None: any size; a leading ``...``: any leading axes), else
    TypeError or ValueError naming ``name`` and the shape, ``meaning`` saying what the axes are
    (``"(frames, joints, 4)"``)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected an array shaped {meaning}, got {type(value).__name__}") from None
    leading = shape[:1] == (...,)
    trailing = shape[1:] if leading else shape
    have = array.shape[array.ndim - len(trailing):] if array.ndim >= len(trailing) else None
    if have is None or (not leading and array.ndim != len(trailing)) or any(
        want is not None and size != want for size, want in zip(have, trailing)
    ):
        wanted = "(" + ", ".join("..." if want is ... else "any" if want is None else str(want) for want in shape) + ")"
        raise ValueError(f"{name}: expected an array shaped {meaning} = {wanted}, got shape {array.shape}")
    return array

"""Reading and writing BVH files, faithfully and fast.

What is read
------------
* Any channel order per joint, any number of channels (0 to 6), position channels on any joint. Position
  channels replace the matching components of the joint's OFFSET; rotation channels are intrinsic Euler
  angles in the listed order (:mod:`segue.model.rotation`), in degrees.
* Names are the rest of the ``ROOT``/``JOINT`` line, so ``:`` ``.`` ``-`` and spaces are kept.
* End Sites are kept (offset, parent and the line that opens them, so ``End LeftToeBase_End`` comes back as
  written). A leaf written ``JOINT Site { OFFSET …; CHANNELS 0 }`` is read as an End Site and written back the
  same way. A top-level ``JOINT`` is read as a ``ROOT``, a ``ROOT`` inside a joint as a ``JOINT``. Any depth
  of nesting.
* Several ROOT blocks: all are read, as a skeleton with several roots (motion rows hold their channels in
  file order); they are written back as several ROOT blocks.
* LF, CRLF or CR line ends, tabs, blank lines, scientific notation, ``Frame Time: .0083333``; UTF-8 (with or
  without a byte order mark), UTF-16 with a byte order mark, else Latin-1 names.
* Frame rate: a frame time rounded from a whole rate (``.0083333``, ``0.033333``) is read as that rate (120,
  30 fps), see :func:`fps_from_frame_time`; the writer writes the shortest frame time that reads back as the
  motion's rate.
* Frame count: the rows that follow are the motion. When the ``Frames:`` header disagrees with the number of
  complete rows, a :class:`BVHWarning` says so and the rows are used (a file cut at a row boundary loses
  nothing that is there; a file cut inside a row is an error).

Every malformed input raises :class:`BVHError` (a ``ValueError``) whose message names the file, the line
and what was expected.
"""

from __future__ import annotations

import io
import math
import os
import re
import warnings
from collections.abc import Callable

import numpy as np

from ..model.checks import expect_path, expect_whole, quoted
from ..model.motion import Motion, expect_motion
from ..model.rotation import euler_components, quat_angle, quat_from_euler, quat_to_euler
from ..model.skeleton import CHANNEL_NAMES, ROTATION_CHANNELS, Skeleton
from .files import write_text
from .textfiles import InputFileError, decimal_number, shortened, whole_number

__all__ = ["BVHError", "BVHWarning", "format_bvh", "fps_from_frame_time", "parse_bvh", "read_bvh", "write_bvh"]


_CHANNEL_BY_LOWER = {c.lower(): c for c in CHANNEL_NAMES}


_MOTION_LINE = re.compile(rb"^[ \t]*MOTION[ \t\r]*$", re.MULTILINE | re.IGNORECASE)


_CONTROL = re.compile(rb"[\x00-\x08\x0e-\x1f\x7f]")  # bytes no text file has (tab, line ends, FF and VT allowed)


_FRAMES = re.compile(r"^\s*Frames\s*:\s*(\S*)\s*$", re.IGNORECASE)


_NOT_SPACE = re.compile(rb"\S")


_HEAD_BYTES = 1 << 16  # read at first: more than the header of most files


_FRAME_TIME = re.compile(r"^\s*Frame\s*Time\s*:\s*(\S*)\s*$", re.IGNORECASE)


class BVHError(InputFileError):
    """A malformed BVH file: a ``ValueError`` whose ``path``, ``line`` (None for an empty or binary file) and
    ``reason`` say where and what was expected (:class:`~segue.io.textfiles.InputFileError`)."""


class BVHWarning(UserWarning):
    """A BVH file that can be read but disagrees with itself (e.g. the frame count in its header)."""


#: what should come next in a file, for an error message: the text, or a function giving it (so that the
#: message is only built when it is needed, not for every token of a good file).
_Expected = str | Callable[[], str]


def _expected(expected: _Expected) -> str:
    return expected() if callable(expected) else expected


class _Tokens:
    """The hierarchy as tokens ``(text, line)``; ``ROOT``/``JOINT``/``End`` lines give one token with their name."""

    def __init__(self, lines: list[str], path: str):
        self.path = path
        self.items: list[tuple[str, str, int]] = []  # (kind, text, line)
        for number, raw in enumerate(lines, start=1):
            words = raw.split()
            if not words:
                continue
            keyword = words[0].upper()
            if keyword in ("ROOT", "JOINT", "END"):
                rest = raw.strip()[len(words[0]) :].lstrip()
                brace = rest.endswith("{")
                if brace:
                    rest = rest[:-1].rstrip()
                self.items.append((keyword, rest, number))
                if brace:
                    self.items.append(("WORD", "{", number))
            else:
                self.items.extend([("WORD", word, number) for word in words])
        self.position = 0
        self.last_line = self.items[-1][2] if self.items else 1  # where a hierarchy cut short ends

    def peek(self) -> tuple[str, str, int] | None:
        return self.items[self.position] if self.position < len(self.items) else None

    def next(self, expected: _Expected) -> tuple[str, str, int]:
        if self.position >= len(self.items):
            raise BVHError(self.path, self.last_line, f"the hierarchy ends early: expected {_expected(expected)}")
        self.position += 1
        return self.items[self.position - 1]

    def word(self, expected: _Expected) -> tuple[str, int]:
        kind, text, line = self.next(expected)
        if kind != "WORD":
            raise BVHError(self.path, line, f"expected {_expected(expected)}, found {kind} {quoted(text)}")
        return text, line

    def expect(self, literal: str) -> int:
        text, line = self.word(lambda: repr(literal))
        if text.upper() != literal.upper():
            raise BVHError(self.path, line, f"expected {literal!r}, found {quoted(text)}")
        return line

    def number(self, what: _Expected) -> float:
        text, line = self.word(what)
        value = decimal_number(text)
        if value is None:
            raise BVHError(self.path, line, f"expected {_expected(what)}, found {quoted(text)}")
        if not math.isfinite(value):
            raise BVHError(self.path, line, f"{_expected(what)} is {quoted(text)}: expected a finite number")
        return value


#: words that can follow a joint's channel names; anything else there is a misspelt channel name.
_STRUCTURE_WORDS = {"{", "}", "OFFSET", "CHANNELS"}


class _HierarchyParser:
    """The skeleton arrays from the hierarchy tokens: a loop over a stack of open joints, so any depth."""

    def __init__(self, tokens: _Tokens):
        self.t = tokens
        self.path = tokens.path
        self.names: list[str] = []
        self.lines: list[int] = []
        self.line_of: dict[str, int] = {}  # each joint name's line: a duplicate found without a scan
        self.parents: list[int] = []
        self.offsets: list[list[float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.site_parents: list[int] = []
        self.site_offsets: list[list[float]] = []
        self.site_headers: list[str] = []

    def parse(self) -> Skeleton:
        self.t.expect("HIERARCHY")
        while self.t.peek() is not None:
            kind, text, line = self.t.peek()
            if kind not in ("ROOT", "JOINT"):
                raise BVHError(self.path, line, f"expected ROOT or MOTION, found {quoted(text)}")
            self.tree()
        if not self.names:
            raise BVHError(self.path, self.t.last_line, "the hierarchy has no joints: expected ROOT")
        return Skeleton(
            tuple(self.names),
            np.array(self.parents, dtype=np.intp),
            np.array(self.offsets, dtype=float).reshape(-1, 3),
            tuple(self.channels),
            np.array(self.site_parents, dtype=np.intp),
            np.array(self.site_offsets, dtype=float).reshape(-1, 3),
            tuple(self.site_headers),
        )

    def offset(self, owner: _Expected) -> list[float]:
        self.t.expect("OFFSET")
        def what() -> str:
            return f"an OFFSET value of {_expected(owner)}"

        return [self.t.number(what) for _ in range(3)]

    def tree(self) -> None:
        """One top-level block (``ROOT``, or ``JOINT`` read as a root) and everything below it."""
        # The open joints, innermost last, each as [index, keyword, number of children so far].
        stack = [self.open_joint(-1)]
        while stack:
            top = stack[-1]
            index, keyword = top[0], top[1]
            name = self.names[index]
            kind, text, line = self.t.next(lambda name=name: f"JOINT, End Site or '}}' in joint {quoted(name)}")
            if kind in ("JOINT", "ROOT"):
                self.t.position -= 1
                top[2] += 1
                stack.append(self.open_joint(index))
            elif kind == "END":
                self.end_site(index, text, line)
                top[2] += 1
            elif text == "}":
                stack.pop()
                self.close_joint(index, keyword, top[2])
            elif text.upper() in ("OFFSET", "CHANNELS"):
                raise BVHError(self.path, line, f"a second {text.upper()} line in joint {quoted(name)} (expected one)")
            elif text.lower() in _CHANNEL_BY_LOWER:
                raise BVHError(
                    self.path,
                    line,
                    f"joint {quoted(name)}: more channel names than the {len(self.channels[index])} its CHANNELS "
                    f"line declares (found {quoted(text)})",
                )
            else:
                raise BVHError(
                    self.path, line, f"expected JOINT, End Site or '}}' in joint {quoted(name)}, found {quoted(text)}"
                )

    def open_joint(self, parent: int) -> list:
        """Read ``JOINT name {``, its OFFSET and CHANNELS; returns the new stack entry."""
        keyword, name, line = self.t.next("a joint")
        if not name:
            raise BVHError(self.path, line, f"{keyword} without a name")
        if name in self.line_of:
            first = self.line_of[name]
            raise BVHError(self.path, line, f"joint name {quoted(name)} appears twice (first on line {first})")
        self.t.expect("{")
        self.names.append(name)
        self.lines.append(line)
        self.line_of[name] = line
        self.parents.append(parent)
        self.offsets.append(self.offset(lambda: f"joint {quoted(name)}"))
        self.channels.append(self.channel_list(name))
        return [len(self.names) - 1, keyword, 0]

    def end_site(self, joint: int, text: str, line: int) -> None:
        if not text:
            raise BVHError(self.path, line, "expected 'End Site', found 'End'")
        self.t.expect("{")
        self.site_offsets.append(self.offset(lambda: f"the End Site of {quoted(self.names[joint])}"))
        self.site_parents.append(joint)
        self.site_headers.append(f"End {text}")
        self.t.expect("}")

    def close_joint(self, index: int, keyword: str, children: int) -> None:
        """After a joint's ``}``: a leaf ``JOINT Site { OFFSET …; CHANNELS 0 }`` is an End Site in another spelling."""
        parent = self.parents[index]
        if keyword == "JOINT" and children == 0 and not self.channels[index] and self.names[index] == "Site" and parent >= 0:
            self.site_parents.append(parent)
            self.site_offsets.append(self.offsets.pop())
            self.site_headers.append(f"JOINT {self.names.pop()}")
            del self.line_of["Site"]
            self.lines.pop()
            self.parents.pop()
            self.channels.pop()

    def channel_list(self, name: str) -> tuple[str, ...]:
        item = self.t.peek()
        if item is None or item[0] != "WORD" or item[1].upper() != "CHANNELS":
            return ()
        _, _, channels_line = self.t.next("CHANNELS")
        count_text, line = self.t.word("the number of channels")
        count = whole_number(count_text)
        if count is None:
            raise BVHError(
                self.path, line, f"expected the number of channels of {quoted(name)}, found {quoted(count_text)}"
            )
        if count > len(CHANNEL_NAMES):
            raise BVHError(
                self.path,
                line,
                f"joint {quoted(name)}: CHANNELS {shortened(count_text)}, but a joint has at most {len(CHANNEL_NAMES)}",
            )
        channels: list[str] = []
        while len(channels) < count:
            kind, text, channel_line = self.t.peek() or ("END", "", self.t.last_line)
            if kind != "WORD" or text.upper() in _STRUCTURE_WORDS:
                raise BVHError(
                    self.path,
                    channels_line,
                    f"joint {quoted(name)}: CHANNELS {count} but {len(channels)} channel names follow",
                )
            self.t.position += 1
            channel = _CHANNEL_BY_LOWER.get(text.lower())
            if channel is None:
                raise BVHError(
                    self.path,
                    channel_line,
                    f"joint {quoted(name)}: {quoted(text)} is not a channel "
                    f"(expected {count} of {', '.join(CHANNEL_NAMES)})",
                )
            if channel in channels:
                raise BVHError(self.path, channel_line, f"joint {quoted(name)}: channel {channel} listed twice")
            channels.append(channel)
        return tuple(channels)


def read_bvh(path: str | os.PathLike) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : path-like
        The file (any encoding and line ends of the module docstring).

    Returns
    -------
    Motion
        Its skeleton, local rotations and translations (file units) and frame rate, with ``source=path``.

    Raises
    ------
    BVHError
        When the file is malformed or cannot be read (naming the file, the line and what was expected).
    """
    expect_path(path)
    path = os.fspath(path)
    try:
        with open(path, "rb") as stream:
            start = stream.read(4096)
            stream.seek(0)
            if _needs_normalising(start):
                motion = parse_bvh(stream.read(), path)
            else:
                motion = _parse(stream, path)
    except OSError as error:
        raise BVHError(path, None, f"cannot read the file ({error.strerror or error})") from None
    return Motion(motion.skeleton, motion.rotations, motion.translations, motion.fps, source=path)


def parse_bvh(data: bytes | str, path: str = "<string>") -> Motion:
    """Parse the contents of a BVH file.

    Parameters
    ----------
    data : bytes or str
        The file's contents.
    path : str
        Only used in error messages.

    Returns
    -------
    Motion
        Without a ``source``.

    Raises
    ------
    BVHError
        When the contents are malformed.
    """
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        try:
            raw = raw.decode("utf-16").encode("utf-8")
        except UnicodeError:
            pass  # not UTF-16 text after all: found binary below
    if b"\n" not in raw:
        raw = raw.replace(b"\r", b"\n")  # old Mac line ends
    return _parse(io.BytesIO(raw), path)


def _needs_normalising(start: bytes) -> bool:
    """True for files :func:`parse_bvh` must convert first: UTF-16, or old Mac (CR-only) line ends."""
    return start[:2] in (b"\xff\xfe", b"\xfe\xff") or (b"\r" in start and b"\n" not in start)


def _parse(stream: io.BufferedIOBase, path: str) -> Motion:
    """Parse a BVH file from a binary stream positioned at its start.

    Only the header is held as bytes; the motion rows go from the stream straight into ``np.loadtxt`` (a
    copy of the rows would be fresh memory, which is slow to touch).
    """
    head = _read_head(stream)
    if b"\0" in head or _CONTROL.search(head, 0, 4096):
        raise BVHError(path, None, "binary data (control bytes): not a BVH text file")
    if not head or head.isspace():
        raise BVHError(path, None, "the file is empty: expected HIERARCHY")
    match = _MOTION_LINE.search(head)
    header_lines = _decode(head[: match.start()] if match else head).split("\n")
    if match is None:
        first = next((i for i, line in enumerate(header_lines, 1) if line.strip()), 1)
        if header_lines[first - 1].strip().upper() != "HIERARCHY":
            raise BVHError(path, first, f"expected HIERARCHY, found {quoted(header_lines[first - 1].strip())}")
        # A hierarchy cut short says so; a whole one is followed by nothing.
        tokens = _Tokens(header_lines, path)
        _HierarchyParser(tokens).parse()
        raise BVHError(path, tokens.last_line, "no MOTION section after the hierarchy")
    header_lines.pop()  # the start of the MOTION line
    skeleton = _HierarchyParser(_Tokens(header_lines, path)).parse()
    fps, rows = _parse_motion(head, stream, match.end(), len(header_lines) + 1, path, skeleton.num_channels)
    return _motion_from_channels(skeleton, rows, fps)


def _read_head(stream: io.BufferedIOBase) -> bytes:
    """The first bytes of a BVH stream: through the MOTION line, the two lines after it and the start of the
    first motion row (or the whole stream, if it ends before)."""
    head = stream.read(_HEAD_BYTES)
    while True:
        match = _MOTION_LINE.search(head)
        if match is not None:
            position, lines = match.end(), 0
            while lines < 2 and (end := head.find(b"\n", position)) >= 0:
                lines += bool(head[position:end].strip())
                position = end + 1
            if lines == 2 and _NOT_SPACE.search(head, position) is not None:
                return head
        more = stream.read(max(len(head), _HEAD_BYTES))
        if not more:
            return head
        head += more


def _decode(raw: bytes) -> str:
    """Text of the header: UTF-8 (a byte order mark dropped), else Latin-1; CRLF line ends read as LF."""
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    text = text.removeprefix("\ufeff")  # a byte order mark
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def _parse_motion(
    raw: bytes, stream: io.BufferedIOBase, start: int, motion_line: int, path: str, num_channels: int
) -> tuple[float, np.ndarray]:
    """The fps and the motion rows ``(F, C)`` of a file whose MOTION line ends at byte ``start``.

    ``raw`` is the head of the file (:func:`_read_head`), ``stream`` the whole file.
    """
    position, line_number = raw.find(b"\n", start) + 1 or len(raw), motion_line
    header = []
    for pattern, what in ((_FRAMES, "Frames: <count>"), (_FRAME_TIME, "Frame Time: <seconds>")):
        line = ""
        while not line.strip() and position < len(raw):
            end = raw.find(b"\n", position)
            end = len(raw) if end < 0 else end
            line, position, line_number = _decode(raw[position:end]), end + 1, line_number + 1
        if not line.strip():
            raise BVHError(path, line_number, f"the file ends early: expected '{what}'")
        found = pattern.match(line)
        if found is None:
            raise BVHError(path, line_number, f"expected '{what}', found {quoted(line.strip())}")
        header.append((found.group(1), line_number))
    (count_text, count_line), (time_text, time_line) = header
    declared = whole_number(count_text)
    if declared is None:
        raise BVHError(path, count_line, f"expected a whole number of frames, found {quoted(count_text)}")
    frame_time = decimal_number(time_text)
    if frame_time is None:
        raise BVHError(path, time_line, f"expected the frame time in seconds, found {quoted(time_text)}")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise BVHError(
            path, time_line, f"the frame time must be a positive number of seconds, found {quoted(time_text)}"
        )
    if not np.isfinite(1.0 / frame_time):
        raise BVHError(path, time_line, f"the frame time {quoted(time_text)} is too small to give a frame rate")
    if num_channels == 0:
        raise BVHError(path, motion_line, "the hierarchy has no channels, so there is no motion to read")
    if _NOT_SPACE.search(raw, position) is None:
        raise BVHError(path, line_number, f"no motion rows after the header (it says Frames: {shortened(count_text)})")
    stream.seek(position)
    try:
        data = np.loadtxt(stream, dtype=float, ndmin=2, comments=None)
    except ValueError:
        data = None
    # NaN and ±inf show in the extremes (min and max pass NaN on): no temporary array the size of the rows.
    if (
        data is None
        or data.shape[1] != num_channels
        or data.size == 0
        or not (math.isfinite(data.min()) and math.isfinite(data.max()))
    ):
        stream.seek(position)
        rows = stream.read()
        if b"\0" in rows:
            raise BVHError(path, None, "binary data (NUL bytes): not a BVH text file")
        _diagnose_rows(rows, line_number + 1, path, num_channels)
        raise BVHError(path, line_number + 1, "the motion rows could not be read as numbers")
    if len(data) != declared:
        warnings.warn(
            BVHWarning(
                f"{path}, line {count_line}: the header says Frames: {shortened(count_text)} but "
                + (f"{len(data)} rows follow; using them" if len(data) > 1 else "1 row follows; using it")
            ),
            stacklevel=4,
        )
    return fps_from_frame_time(time_text), data


def _diagnose_rows(rows: bytes, first_line: int, path: str, num_channels: int) -> None:
    """Find the first bad motion row and raise a BVHError naming its line (slow path, only on failure).

    The rows are judged as the fast path judges them (``np.loadtxt``: each row ``num_channels`` finite
    values), :data:`_DIAGNOSIS_ROWS` lines at a time, then the bad block line by line, so that finding a bad
    value near the end of a long clip costs about one more read of it.
    """
    lines = rows.split(b"\n")
    last = max((i for i, line in enumerate(lines) if line.strip()), default=-1)
    for start in range(0, len(lines), _DIAGNOSIS_ROWS):
        if _rows_accepted(lines[start : start + _DIAGNOSIS_ROWS], num_channels):
            continue
        for i in range(start, min(start + _DIAGNOSIS_ROWS, len(lines))):
            if not _rows_accepted(lines[i : i + 1], num_channels):
                _raise_for_row(_decode(lines[i]), first_line + i, i == last, path, num_channels)


_DIAGNOSIS_ROWS = 256


def _rows_accepted(lines: list[bytes], num_channels: int) -> bool:
    """True when the fast path would take these motion rows: ``np.loadtxt`` reads each (blank lines apart)
    as ``num_channels`` finite values."""
    if not any(line.strip() for line in lines):
        return True  # nothing to read (np.loadtxt would warn so)
    try:
        data = np.loadtxt(io.BytesIO(b"\n".join(lines)), dtype=float, ndmin=2, comments=None)
    except ValueError:
        return False
    return data.size == 0 or (data.shape[1] == num_channels and bool(np.isfinite(data).all()))


def _raise_for_row(line: str, number: int, last: bool, path: str, num_channels: int) -> None:
    """Raise the BVHError saying what is wrong with motion row ``line`` (file line ``number``, the file's last
    row if ``last``), which ``np.loadtxt`` refused."""
    values = line.split()
    for k, value in enumerate(values, start=1):
        number_value = decimal_number(value)
        if number_value is None:
            raise BVHError(path, number, f"value {k} is {quoted(value)}: expected a number")
        if not np.isfinite(number_value):
            raise BVHError(path, number, f"value {k} is {quoted(value)}: expected a finite number")
    if len(values) != num_channels:
        hint = " (the file looks truncated)" if last and len(values) < num_channels else ""
        raise BVHError(
            path,
            number,
            f"expected {num_channels} values (one per channel of the hierarchy), found {len(values)}{hint}",
        )
    raise BVHError(path, number, f"the row is not {num_channels} numbers separated by spaces or tabs")


def _motion_from_channels(skeleton: Skeleton, data: np.ndarray, fps: float) -> Motion:
    """Local rotations and translations from motion rows ``(F, C)`` (one column per channel)."""
    frames = len(data)
    joints = skeleton.num_joints
    translations = np.empty((frames, joints, 3))
    translations[:] = skeleton.offsets
    rotations = np.empty((frames, joints, 4))
    fixed = [j for j in range(joints) if not skeleton.rotation_order(j)]
    rotations[:, fixed] = (1.0, 0.0, 0.0, 0.0)
    position_columns, position_joints, position_axes = [], [], []
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    for j, channels in enumerate(skeleton.channels):
        start = skeleton.channel_starts[j]
        rotation_columns = []
        for k, channel in enumerate(channels):
            if channel in ROTATION_CHANNELS:
                rotation_columns.append(start + k)
            else:
                position_columns.append(start + k)
                position_joints.append(j)
                position_axes.append("XYZ".index(channel[0]))
        if rotation_columns:
            group = by_order.setdefault(skeleton.rotation_order(j), ([], []))
            group[0].append(j)
            group[1].append(rotation_columns)
    translations[:, position_joints, position_axes] = data[:, position_columns]
    # Convert a block of frames at a time: the temporaries stay in cache (faster on long clips).
    for order, (group_joints, columns) in by_order.items():
        block = max(64, 8192 // len(group_joints))
        contiguous = group_joints == list(range(group_joints[0], group_joints[-1] + 1))
        target = slice(group_joints[0], group_joints[-1] + 1) if contiguous else group_joints
        columns = np.array(columns).T  # (axes, joints)
        for first in range(0, frames, block):
            rows = slice(first, first + block)
            angles = data[rows][:, columns]  # one gather: (frames, axes, joints)
            components = euler_components([angles[:, n] for n in range(len(order))], order)
            for k, component in enumerate(components):
                rotations[rows, target, k] = component
    return Motion(skeleton, rotations, translations, fps)


def channel_values(motion: Motion) -> np.ndarray:
    """The motion as BVH channel values: positions in file units, Euler angles in degrees.

    Euler angles are continuous across frames (:func:`segue.model.rotation.quat_to_euler`).

    Parameters
    ----------
    motion : Motion
        ``F`` frames of a skeleton with ``C`` channels.

    Returns
    -------
    numpy.ndarray, shape (F, C)
        One column per channel, in file order.

    Raises
    ------
    ValueError
        If a joint's translation changed along an axis it has no position channel for, or a joint without
        rotation channels rotates. Warns (:class:`BVHWarning`) if a rotation cannot be expressed by a joint's
        fewer-than-three rotation channels.
    """
    skeleton = motion.skeleton
    data = np.empty((motion.num_frames, skeleton.num_channels))
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    for j, channels in enumerate(skeleton.channels):
        start = skeleton.channel_starts[j]
        kept = np.ones(3, dtype=bool)
        rotation_columns = []
        for k, channel in enumerate(channels):
            if channel in ROTATION_CHANNELS:
                rotation_columns.append(start + k)
            else:
                axis = "XYZ".index(channel[0])
                data[:, start + k] = motion.translations[:, j, axis]
                kept[axis] = False
        moved = np.abs(motion.translations[:, j, kept] - skeleton.offsets[j, kept])
        if moved.size and moved.max() > 1e-9 * max(1.0, np.abs(skeleton.offsets).max()):
            raise ValueError(
                f"joint {skeleton.names[j]!r} moved along an axis it has no position channel for: "
                "it cannot be written to BVH"
            )
        if rotation_columns:
            group = by_order.setdefault(skeleton.rotation_order(j), ([], []))
            group[0].append(j)
            group[1].append(rotation_columns)
        elif np.any(quat_angle(motion.rotations[:, j], np.array([1.0, 0, 0, 0])) > 1e-9):
            raise ValueError(f"joint {skeleton.names[j]!r} rotates but has no rotation channels")
    for order, (group_joints, columns) in by_order.items():
        local = motion.rotations[:, group_joints]
        angles = quat_to_euler(local, order)
        if len(order) < 3:
            error = quat_angle(quat_from_euler(angles, order), local).max()
            if error > 1e-6:
                warnings.warn(
                    BVHWarning(
                        f"joints with rotation channels {order} cannot express their rotation exactly "
                        f"(up to {np.degrees(error):.3g}°): projected onto those channels"
                    ),
                    stacklevel=3,
                )
        data[:, np.array(columns)] = angles
    return data


def _number(value: float) -> str:
    """Shortest text that reads back as exactly ``value``."""
    return repr(float(value)) if value != 0 else "0.0" if not np.signbit(value) else "-0.0"


def fps_from_frame_time(text: str) -> float:
    """The frame rate of a ``Frame Time`` value: the whole rate it was rounded from, else its inverse.

    Exporters write 1/120 s as ``.0083333`` and 1/30 s as ``0.033333``: with at least four significant
    digits, a frame time within half a unit of its last digit of ``1/n`` for a whole ``n`` is read as ``n``
    fps (so 120 → 30 fps keeps every fourth frame exactly); NTSC's ``0.0333667`` stays 29.97 fps.

    Parameters
    ----------
    text : str
        The value as written, seconds.

    Returns
    -------
    float
        Frames per second.
    """
    frame_time = float(text)
    mantissa = text.strip().lower().split("e")[0].lstrip("+-")
    digits = mantissa.replace(".", "").lstrip("0")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent_text = text.strip().lower().partition("e")[2]
    # leading zeros dropped: int() refuses thousands of digits, float() reads them
    exponent = int(exponent_text.lstrip("+-").lstrip("0") or "0") * (-1 if exponent_text.startswith("-") else 1)
    whole = round(1.0 / frame_time)
    if len(digits) >= 4 and whole >= 1 and abs(1.0 / whole - frame_time) <= 0.5 * 10.0 ** (exponent - decimals):
        return float(whole)
    return 1.0 / frame_time


def _frame_time_text(fps: float) -> str:
    """The shortest frame time that reads back as exactly ``fps``."""
    for digits in range(6, 18):
        text = f"{1.0 / fps:.{digits}g}"
        if fps_from_frame_time(text) == fps:
            return text
    return repr(1.0 / fps)


def format_bvh(motion: Motion, precision: int = 6) -> str:
    """The BVH text of a motion.

    Parameters
    ----------
    motion : Motion
        The motion: its skeleton and channel layout are written as they are.
    precision : int
        Decimals of the channel values, 0 to 17.

    Returns
    -------
    str
        The whole file.
    """
    precision = expect_whole(precision, "precision (decimals)", 0, 17)
    skeleton = motion.skeleton
    out = ["HIERARCHY"]
    sites_of: list[list[int]] = [[] for _ in skeleton.names]
    for e, parent in enumerate(skeleton.end_site_parents):
        sites_of[parent].append(e)

    def offset(values: np.ndarray) -> str:
        return "OFFSET " + " ".join(_number(v) for v in values)

    def write_joint(j: int, depth: int) -> None:
        pad = "\t" * depth
        keyword = "ROOT" if skeleton.parents[j] < 0 else "JOINT"
        out.append(f"{pad}{keyword} {skeleton.names[j]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\t{offset(skeleton.offsets[j])}")
        channels = skeleton.channels[j]
        out.append(f"{pad}\tCHANNELS {len(channels)}" + "".join(" " + c for c in channels))
        for child in skeleton.children[j]:
            write_joint(child, depth + 1)
        for e in sites_of[j]:
            header = skeleton.end_site_headers[e]
            out.append(f"{pad}\t{header}")
            out.append(f"{pad}\t{{")
            out.append(f"{pad}\t\t{offset(skeleton.end_site_offsets[e])}")
            if header.startswith("JOINT"):
                out.append(f"{pad}\t\tCHANNELS 0")
            out.append(f"{pad}\t}}")
        out.append(f"{pad}}}")

    for root in skeleton.roots:
        write_joint(int(root), 0)
    out.append("MOTION")
    out.append(f"Frames: {motion.num_frames}")
    out.append(f"Frame Time: {_frame_time_text(motion.fps)}")
    data = channel_values(motion)
    data[data == 0] = 0.0  # no "-0.000000"
    row = " ".join([f"%.{precision}f"] * skeleton.num_channels)
    out.extend(row % tuple(values) for values in data.tolist())
    return "\n".join(out) + "\n"


def write_bvh(
    motion: Motion,
    path: str | os.PathLike,
    precision: int = 6,
    inputs: tuple[str | os.PathLike, ...] = (),
) -> None:
    """Write a motion to a BVH file atomically (temporary file + rename).

    Parameters
    ----------
    motion : Motion
        The motion.
    path : path-like
        The output file.
    precision : int
        Decimals of the channel values; the default 6 keeps every world position of a re-read file within 1e-6
        of the body height of the original.
    inputs : tuple of path-like
        Files that must not be overwritten, besides the one the motion was read from.

    Raises
    ------
    OverwriteError
        When ``path`` is the motion's source or one of ``inputs``.
    """
    expect_motion(motion)
    expect_path(path)
    write_text(path, format_bvh(motion, precision), inputs=(motion.source, *inputs))

"""Fuzzing the readers of the files users hand segue: real files mutated, read in-process, each outcome judged.

Kinds (:data:`KINDS`): ``bvh`` (:func:`segue.read_bvh` on a file, and :func:`segue.io.bvh.parse_bvh` on its
bytes, which must agree with it), ``contacts-json`` and ``contacts-csv`` (:func:`segue.read_contacts`),
``support-points`` (:func:`segue.io.support_points.read_support_entries`), ``limits``
(:func:`segue.io.limits.read_limit_ranges`) and ``mapping`` (:func:`segue.io.mapping.read_mapping`), the last two
held to the clip's skeleton (its joints, channels and End Sites).

Seeds (:func:`seeds`) are real files: the BVH files of the shared corpus (``shared/mocap`` and ``odd/``, or the
clips bundled in ``segue.data`` where it is absent). Files over :data:`WHOLE_BELOW` bytes are cut to their
hierarchy and first :data:`EXCERPT_ROWS` rows (their ``Frames:`` line says so), so that mutations land where
the parser decides things and 10⁵ inputs take minutes; :func:`large_seeds` keeps them whole, for a share of the
inputs. Contact seeds are the files ``segue contacts`` writes for the human clips among them (JSON as written
and indented, with point and whole-foot keys; CSV); the other JSON kinds' seeds are made of the same clips:
their joint limits as :meth:`segue.JointLimits.write` writes them (the clip's ranges widened), their body map
as a mapping file (:meth:`~segue.character.bodymap.BodyMap.named`), support points following the hands while
the feet are on the ground and fixed at the first frame's pelvis (compact and indented).

An input is 1 to 3 mutations (:data:`MUTATIONS`) of a seed: bits flipped, bytes set, tokens inserted or
replaced (keywords, separators, control and non-UTF-8 bytes, numbers such as ``nan``, ``1e400``, ``³``, ``٣``,
5000 digits, nothing), counts replaced, lines duplicated, dropped, swapped or repeated thousands of times,
the file cut short, a chunk spliced in, deep nesting, line ends and encodings changed, a keyword's case
changed, a huge field, an empty file.

:func:`check` reads one input and returns its :class:`Outcome`: ``parsed``, ``rejected`` with or without a line
(the declared error of the kind, :data:`DECLARED`), or a
failure, which is a bug: ``exception`` (any other exception, or a warning other than BVHWarning), ``message``
(an error or warning not naming the file and its line as its attributes say, spanning lines, or longer than
:data:`MESSAGE_LIMIT`), ``non-finite`` (a parsed motion with NaN or infinite values), ``disagree``
(read_bvh and parse_bvh differ), ``slow`` (over :data:`SLOW` seconds) and ``hang`` (stopped after
:data:`HANG` seconds). :func:`run` tallies a run; input ``i`` of run ``(kind, seed)`` is the same on every
machine (:func:`fuzzed_input`), so a failure can be replayed alone.
"""

from __future__ import annotations

import json
import random
import re
import signal
import tempfile
import threading
import time
import traceback
import warnings
from collections import Counter
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

import benchmarks
from segue.io.bvh import BVHError, BVHWarning, parse_bvh, read_bvh
from segue.io.contact_files import ContactFileError, read_contacts
from segue.io.limits import LimitFileError, read_limit_ranges
from segue.io.mapping import MappingFileError, read_mapping
from segue.io.support_points import SupportPointFileError, read_support_entries

KINDS = ("bvh", "contacts-json", "contacts-csv", "support-points", "limits", "mapping")
#: the kinds that are JSON.
JSON_KINDS = ("contacts-json", "support-points", "limits", "mapping")
FILE_NAMES = {
    "bvh": "fuzzed.bvh", "contacts-json": "fuzzed.json", "contacts-csv": "fuzzed.csv",
    "support-points": "support.json", "limits": "limits.json", "mapping": "mapping.json",
}
#: the error each kind's reader declares.
DECLARED = {
    "bvh": BVHError, "contacts-json": ContactFileError, "contacts-csv": ContactFileError,
    "support-points": SupportPointFileError, "limits": LimitFileError, "mapping": MappingFileError,
}
SLOW = 1.0  # CPU seconds: reading an input, good or bad, takes less
HANG = 20.0  # seconds: a read still running is stopped and counted as a hang
MESSAGE_LIMIT = 300  # characters of an error message after the file's name
WHOLE_BELOW = 64 * 1024  # bytes: smaller BVH files are seeds whole, larger ones cut to an excerpt
EXCERPT_ROWS = 8
CONTACT_FRAMES = 600  # contact seeds come from clips of at most this many frames (a CSV row per frame)
FAILURES = ("exception", "message", "non-finite", "disagree", "slow", "hang")


@dataclass(frozen=True)
class Seed:
    """One real file to mutate: its ``kind``, a ``name`` saying where it came from, its bytes, and (the files
    made of a clip) the clip, its frame count (which contacts are read against) and its joints' rotation
    orders (which limits are read against)."""

    kind: str
    name: str
    data: bytes
    num_frames: int = 0
    clip: Path | None = None
    orders: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Outcome:
    """How reading one input went: ``status`` (``parsed``, ``rejected-line``, ``rejected`` or one of
    :data:`FAILURES`), the seconds it took and the error's message (what is wrong, for a failure)."""

    status: str
    seconds: float
    message: str = ""

    @property
    def failed(self) -> bool:
        return self.status in FAILURES


# ---------------------------------------------------------------------------------------------------- seeds


def corpus() -> tuple[list[Path], str]:
    """The BVH files to seed from, and a sentence saying which they are."""
    folder = benchmarks.shared_folder()
    if folder is not None:
        files = sorted(folder.glob("*.bvh")) + sorted((folder / "odd").glob("*.bvh"))
        if files:
            return files, f"the {len(files)} BVH files of the shared corpus ({folder}, with odd/)"
    from segue.data import bundled

    files = bundled()
    return files, f"the {len(files)} clips bundled in segue.data (the shared corpus was not found)"


def excerpt(data: bytes, rows: int = EXCERPT_ROWS) -> bytes:
    """A BVH file cut to its hierarchy, MOTION header and first ``rows`` rows, its ``Frames:`` line saying so."""
    lines = data.splitlines(keepends=True)
    motion = next((i for i, line in enumerate(lines) if line.strip().upper() == b"MOTION"), None)
    if motion is None or len(lines) < motion + 3 + rows:
        return data
    ending = lines[motion][len(lines[motion].rstrip(b"\r\n")) :]
    return b"".join(lines[: motion + 1] + [b"Frames: %d" % rows + ending] + lines[motion + 2 : motion + 3 + rows])


@cache
def seeds(kind: str) -> tuple[tuple[Seed, ...], str]:
    """The seeds of one kind (:data:`KINDS`) and a sentence saying where they come from."""
    files, source = corpus()
    if kind == "bvh":
        found = []
        for path in files:
            data = path.read_bytes()
            small = len(data) <= WHOLE_BELOW
            found.append(Seed(kind, path.name if small else f"{path.name} (excerpt)", data if small else excerpt(data)))
        return tuple(found), source
    if kind.startswith("contacts"):
        return _contact_seeds(kind, files), f"contacts detected on the human clips of {source}"
    return _clip_seeds(kind, files), f"made of the human clips of {source}"


@cache
def large_seeds() -> tuple[Seed, ...]:
    """The BVH files over :data:`WHOLE_BELOW` bytes, whole."""
    files, _ = corpus()
    return tuple(Seed("bvh", p.name, p.read_bytes()) for p in files if p.stat().st_size > WHOLE_BELOW)


def _human_clips(files: list[Path]):
    """``(path, motion, contacts)`` of the clips of at most :data:`CONTACT_FRAMES` frames whose body is found."""
    import segue

    for path in files:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", BVHWarning)
                motion = segue.read_bvh(path)
            if motion.num_frames > CONTACT_FRAMES:
                continue
            contacts = segue.detect_contacts(motion)
        except ValueError:  # the malformed file (BVHError), or not a human body (BodyMapError): no contacts
            continue
        yield path, motion, contacts


def _contact_seeds(kind: str, files: list[Path]) -> tuple[Seed, ...]:
    from segue.io.contact_files import write_contacts
    from segue.model.contacts import FEET
    from segue.model.intervals import intervals

    found = []
    with tempfile.TemporaryDirectory() as folder:
        for path, motion, contacts in _human_clips(files):
            frames = motion.num_frames
            if kind == "contacts-csv":
                target = Path(folder) / "contacts.csv"
                write_contacts(contacts, target)
                found.append(Seed(kind, f"contacts of {path.name}", target.read_bytes(), frames, path))
                continue
            points = contacts.as_dict()
            feet = {"frames": frames, **{side: [list(s) for s in intervals(contacts.foot(side))] for side in FEET}}
            for name, text in (
                (f"contacts of {path.name}", json.dumps(points) + "\n"),
                (f"contacts of {path.name} (indented)", json.dumps(points, indent=2)),
                (f"foot contacts of {path.name} (indented)", json.dumps(feet, indent=1)),
            ):
                found.append(Seed(kind, name, text.encode(), frames, path))
    return tuple(found)


def _clip_seeds(kind: str, files: list[Path]) -> tuple[Seed, ...]:
    """Support-point, joint-limit or mapping files made of the human clips (module docstring)."""
    from segue import JointLimits
    from segue.character.bodymap import find_body_map, point_name
    from segue.kinematics import world_positions
    from segue.model.intervals import intervals

    found = []
    with tempfile.TemporaryDirectory() as folder:
        for path, motion, contacts in _human_clips(files):
            skeleton = motion.skeleton
            orders = tuple((name, skeleton.rotation_order(j)) for j, name in enumerate(skeleton.names))
            if kind == "limits":
                target = Path(folder) / "limits.json"
                JointLimits.from_motions(motion).write(target, skeleton)
                texts = {f"limits of {path.name}": target.read_text()}
            elif kind == "mapping":
                named = find_body_map(motion).named(skeleton)
                texts = {f"body map of {path.name}": json.dumps(named) + "\n",
                         f"body map of {path.name} (indented)": json.dumps(named, indent=2)}
            else:
                body = find_body_map(motion)
                pelvis = world_positions(motion)[0, body.pelvis]
                points = [{"position": [round(float(v), 3) for v in pelvis], "frames": [[0, motion.num_frames]]}]
                for side, arm in enumerate(body.arms):
                    spans = [list(span) for span in intervals(contacts.foot(side))]
                    points.append({"joint": point_name(skeleton, arm.end), "frames": spans})
                texts = {f"support points of {path.name}": json.dumps({"points": points}) + "\n",
                         f"support points of {path.name} (indented)": json.dumps(points, indent=2)}
            found += [Seed(kind, name, text.encode(), motion.num_frames, path, orders) for name, text in texts.items()]
    return tuple(found)


# ------------------------------------------------------------------------------------------------ mutations

NUMBERS = (
    "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "-Infinity", "1e400", "-1e400", "1e-400", "", "³", "²³",
    "¹", "٣", "١٢", "𝟑", "½", "Ⅻ", "0x1F", "1_000", "1,5", "+", "-", ".", "e5", "1e", "--1", "1e+", "9" * 400,
    "9" * 5000, "-0", "0" * 400 + "1", "1e308", "4294967297", "18446744073709551617", "-1", "3.0", "2.5",
    "1.", ".5", "true", "null", "1e-" + "0" * 5000 + "2",
)
COUNTS = (
    "³", "٣", "𝟔", "⁶", "99999999999999999999", "-1", "", "1e3", "6.0", "0", "7", "4294967296", "9" * 5000, "nan",
)
SPECIAL = (
    b"\t", b"\r", b"\n", b"\r\n", b"\x0b", b"\x0c", "\u00a0".encode(), "\u2028".encode(), "\u3000".encode(),
    "\x85".encode(), "\ufeff".encode(), b"\x00", b"\x1b", b"\xff", b"\xc3(", b"\xed\xa0\x80", "é".encode(),
    "日本".encode(),
)
TOKENS = {
    "bvh": (
        "HIERARCHY", "ROOT", "JOINT", "End", "Site", "End Site", "{", "}", "OFFSET", "CHANNELS", "MOTION",
        "Frames:", "Frame Time:", "Xposition", "Zrotation", "Wrotation", "JOINT Site", "ROOT Hips", "CHANNELS ³",
        "CHANNELS 6", "CHANNELS 0", "OFFSET 0 0", ":", "#",
    ),
    "contacts-json": (
        "{", "}", "[", "]", ",", ":", '"', '"left"', '"right_toe"', '"frames"', '"left_knee"', "[]", "{}", "[0, 2]",
        "[5, 1]", "[[0, 1]]", '"\\ud800"', '"\\u0000"', "\\", "NaN",
    ),
    "support-points": (
        "{", "}", "[", "]", ",", ":", '"', '"points"', '"position"', '"joint"', '"frames"', '"point"', '"LeftHand"',
        '"Hips/End Site"', "[0, 0, 0]", "[1, 2]", "[[0, 1]]", "[5, 1]", "[]", "{}", '"\\ud800"', "\\", "NaN",
        "true", "null",
    ),
    "limits": (
        "{", "}", "[", "]", ",", ":", '"', '"joints"', '"X"', '"y"', '"W"', '"XY"', '""', '"Hips"', '"nobody"',
        "[-30, 30]", "[30, -30]", "[0]", "null", "{}", "[]", '"\\ud800"', "\\", "NaN", "Infinity", "true",
    ),
    "mapping": (
        "{", "}", "[", "]", ",", ":", '"', '"left_leg"', '"upper"', '"middle"', '"end"', '"tip"', '"girdle"',
        '"heel"', '"spine"', '"neck"', '"head"', '"method"', '"Hips/End Site"', '"Hips"', "null", "[]", "{}", "3",
        '"\\ud800"', "\\", "true",
    ),
    "contacts-csv": (
        ",", '"', '""', '"a\nb"', "frame", "left", "right_heel", "ankle", "true", "yes", "False", "2", "-1", ";",
        "\t",
    ),
}
COUNT_PATTERNS = {
    "bvh": re.compile(rb"(?:CHANNELS|Frames:)[ \t]*(\S*)", re.IGNORECASE),
    "contacts-json": re.compile(rb'"frames"\s*:\s*([^,}\s]*)'),
    "contacts-csv": re.compile(rb"^(\d+),", re.MULTILINE),
    "support-points": re.compile(rb"\[\s*(-?\d+)"),
    "limits": re.compile(rb"\[\s*(-?[\d.]+)"),
    "mapping": re.compile(rb'"([^"]*)"'),
}
_TOKEN = re.compile(rb'[^\s,:\[\]{}"]+')
_SPACE = re.compile(rb"\s")
_NUMBER = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
MAX_GROWTH = 4 << 20  # bytes a mutation may add (a line repeated, nesting)
BVH_DEPTH = 10_000  # deepest BVH nesting made: 30 times the joints of the largest real skeleton


def _line_of(data: bytes, position: int) -> int:
    return data.count(b"\n", 0, position) + 1


def _vocabulary(kind: str) -> tuple[bytes, ...]:
    return tuple(t.encode() for t in TOKENS[kind]) + tuple(n.encode() for n in NUMBERS) + SPECIAL


def _flip_bits(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    if not data:
        return data, "nothing to flip"
    out = bytearray(data)
    positions = [rng.randrange(len(out)) for _ in range(rng.randint(1, 4))]
    for position in positions:
        out[position] ^= 1 << rng.randrange(8)
    return bytes(out), f"flip bits of {len(positions)} bytes (line {_line_of(data, positions[0])})"


def _set_byte(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    if not data:
        return data, "nothing to set"
    position, value = rng.randrange(len(data)), rng.randrange(256)
    described = f"byte {value:#04x} on line {_line_of(data, position)}"
    return data[:position] + bytes([value]) + data[position + 1 :], described


def _insert_token(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    token = rng.choice(_vocabulary(kind))
    position = rng.randrange(len(data) + 1)
    if rng.random() < 0.5:  # between words rather than inside one
        space = _SPACE.search(data, position)
        position = space.start() if space else len(data)
        token = b" " + token + b" "
    return data[:position] + token + data[position:], f"insert {token!r} on line {_line_of(data, position)}"


def _replace_token(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    found = _TOKEN.search(data, rng.randrange(len(data) + 1)) or _TOKEN.search(data)
    if found is None:
        return data, "no token to replace"
    token = rng.choice(_vocabulary(kind))
    described = f"replace {found.group()[:20]!r} on line {_line_of(data, found.start())} by {token[:20]!r}"
    return data[: found.start()] + token + data[found.end() :], described


def _replace_number(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    found = _NUMBER.search(data, rng.randrange(len(data) + 1)) or _NUMBER.search(data)
    if found is None:
        return data, "no number to replace"
    number = rng.choice(NUMBERS).encode()
    described = f"replace the number {found.group()[:20]!r} on line {_line_of(data, found.start())} by {number[:20]!r}"
    return data[: found.start()] + number + data[found.end() :], described


def _replace_count(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    found = list(COUNT_PATTERNS[kind].finditer(data))
    if not found:
        return _replace_number(data, rng, kind)
    match = rng.choice(found)
    count = rng.choice(COUNTS).encode()
    described = f"count {match.group(1)[:20]!r} on line {_line_of(data, match.start(1))} replaced by {count[:20]!r}"
    return data[: match.start(1)] + count + data[match.end(1) :], described


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True) or [b""]


def _duplicate_line(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    return b"".join(lines[: i + 1] + lines[i:]), f"line {i + 1} twice"


def _drop_line(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    return b"".join(lines[:i] + lines[i + 1 :]), f"line {i + 1} dropped"


def _swap_lines(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    lines = _lines(data)
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]
    return b"".join(lines), f"lines {i + 1} and {j + 1} swapped"


def _repeat_line(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    times = min(rng.choice((10, 1000, 10000)), MAX_GROWTH // max(1, len(lines[i])))
    return b"".join(lines[:i] + [lines[i]] * times + lines[i + 1 :]), f"line {i + 1} repeated {times} times"


def _truncate(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    position = rng.randrange(len(data) + 1)
    return data[:position], f"cut on line {_line_of(data, position)} (byte {position})"


def _splice(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    start = rng.randrange(len(data) + 1)
    chunk = data[start : start + rng.randint(1, 200)]
    position = rng.randrange(len(data) + 1)
    described = f"{len(chunk)} bytes from line {_line_of(data, start)} copied to line {_line_of(data, position)}"
    return data[:position] + chunk + data[position:], described


def _nest(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    depth = rng.choice((50, 1000, 100000))
    closed = rng.random() < 0.5
    if kind == "bvh":
        depth = min(depth, BVH_DEPTH)
        joint = b"JOINT n%d\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        opening = b"".join(joint % k for k in range(depth))
        nested = opening + (b"End Site\n{\nOFFSET 0 1 0\n}\n" + b"}\n" * depth if closed else b"")
        lines = _lines(data)
        i = rng.randrange(len(lines))
        described = f"{depth} nested joints{' closed' if closed else ''} at line {i + 1}"
        return b"".join(lines[:i]) + nested + b"".join(lines[i:]), described
    opening, closing = (b"[", b"]") if kind in JSON_KINDS and rng.random() < 0.5 else (b'{"a":', b"}")
    if kind == "contacts-csv":
        opening, closing = b'"', b'"'
    position = rng.randrange(len(data) + 1)
    nested = opening * depth + (closing * depth if closed else b"")
    described = f"{depth} × {opening!r}{' closed' if closed else ''} on line {_line_of(data, position)}"
    return data[:position] + nested + data[position:], described


def _huge_field(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    size = rng.choice((200, 140000, 1 << 19))
    filler = rng.choice((b"x", b"1", b"9", b" "))
    position = rng.randrange(len(data) + 1)
    return data[:position] + filler * size + data[position:], f"{size} × {filler!r} on line {_line_of(data, position)}"


def _encoding(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    choice = rng.choice(("crlf", "cr", "bom", "utf-16", "utf-16-be", "latin-1"))
    if choice == "crlf":
        return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n"), "CRLF line ends"
    if choice == "cr":
        return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r"), "CR line ends"
    if choice == "bom":
        return b"\xef\xbb\xbf" + data, "UTF-8 byte order mark"
    text = data.decode("utf-8", "replace")
    if choice == "utf-16":
        return text.encode("utf-16"), "UTF-16 with a byte order mark"
    if choice == "utf-16-be":
        return text.encode("utf-16-be"), "UTF-16 (big-endian) without a byte order mark"
    return text.encode("latin-1", "replace"), "Latin-1"


def _case(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    found = _TOKEN.search(data, rng.randrange(len(data) + 1)) or _TOKEN.search(data)
    if found is None:
        return data, "no word to change"
    word = found.group()
    changed = rng.choice((word.lower(), word.upper(), word.swapcase(), word.title()))
    described = f"{word[:20]!r} on line {_line_of(data, found.start())} as {changed[:20]!r}"
    return data[: found.start()] + changed + data[found.end() :], described


def _empty(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, str]:
    empty = rng.choice((b"", b" ", b"\n\n", b"\xef\xbb\xbf", b"\xff\xfe", b"\x00" * 16))
    return empty, f"file replaced by {empty!r}"


#: the mutations, each ``(data, rng, kind) -> (mutated data, what it did)``, with their weights.
MUTATIONS = {
    _flip_bits: 3, _set_byte: 2, _insert_token: 4, _replace_token: 4, _replace_number: 4, _replace_count: 3,
    _duplicate_line: 2, _drop_line: 2, _swap_lines: 1, _repeat_line: 1, _truncate: 2, _splice: 1, _nest: 1,
    _huge_field: 1, _encoding: 1, _case: 1, _empty: 0.2,
}


def mutate(data: bytes, rng: random.Random, kind: str) -> tuple[bytes, list[str]]:
    """1 to 3 mutations of ``data`` drawn with ``rng``: the mutated bytes and what each mutation did."""
    steps = []
    for mutation in rng.choices(list(MUTATIONS), weights=list(MUTATIONS.values()), k=rng.choice((1, 1, 1, 2, 3))):
        data, described = mutation(data, rng, kind)
        steps.append(described)
    return data, steps


def fuzzed_input(kind: str, seed: int, index: int, large_share: float = 0.0) -> tuple[Seed, bytes, list[str]]:
    """Input ``index`` of the run ``(kind, seed)``: its seed, its bytes and the mutations that made it."""
    rng = random.Random(f"{kind}:{seed}:{index}")
    pool = large_seeds() if kind == "bvh" and rng.random() < large_share else seeds(kind)[0]
    origin = rng.choice(pool)
    data, steps = mutate(origin.data, rng, kind)
    return origin, data, steps


# ------------------------------------------------------------------------------------------------- checking


class _Hang(BaseException):
    """Raised by the alarm in a read that runs past :data:`HANG` seconds (a BaseException: no reader catches it)."""


def _alarm(_signum, _frame):
    raise _Hang


def _timed(function, *args) -> tuple[object, float, list[warnings.WarningMessage]]:
    """``function(*args)`` with its result (or the exception it raised), the CPU seconds it took (the machine is
    shared: wall-clock time would also count the other jobs) and its warnings."""
    alarm = threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer")
    if alarm:
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, HANG)
    begin = time.process_time()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                result = function(*args)
            except Exception as error:  # judged by the caller
                result = error
    except _Hang:
        result = _Hang()
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    return result, time.process_time() - begin, caught


def _judge_error(error: BaseException, declared: type, path: Path) -> Outcome | None:
    """The failure an exception is (None if it is the declared error, well worded)."""
    if isinstance(error, _Hang):
        return Outcome("hang", HANG, f"still reading after {HANG:.0f} s")
    if not isinstance(error, declared):
        where = traceback.extract_tb(error.__traceback__)[-1]
        raised_at = f"{Path(where.filename).name}:{where.lineno}"
        return Outcome("exception", 0, f"{type(error).__name__}: {str(error)[:200]} ({raised_at})")
    return _judge_message(str(error), str(path), error.line)


def _judge_message(message: str, path: str, line: int | None) -> Outcome | None:
    prefix = f"{path}, line {line}: " if line else f"{path}: "
    if not message.startswith(prefix):
        return Outcome("message", 0, f"does not start with {prefix!r}: {message[:200]!r}")
    if "\n" in message or "\r" in message:
        return Outcome("message", 0, f"spans lines: {message[:200]!r}")
    if len(message) - len(prefix) > MESSAGE_LIMIT:
        return Outcome("message", 0, f"{len(message)} characters long: {message[:200]!r}…")
    return None


def _judge_warnings(caught: list[warnings.WarningMessage], path: Path) -> Outcome | None:
    for warning in caught:
        if not issubclass(warning.category, BVHWarning):
            raised_at = f"{Path(warning.filename).name}:{warning.lineno}"
            return Outcome("exception", 0, f"{warning.category.__name__}: {warning.message} ({raised_at})")
        message = str(warning.message)
        line = re.match(re.escape(str(path)) + r", line (\d+): ", message)
        failure = _judge_message(message, str(path), int(line.group(1)) if line else None)
        if failure is not None:
            return failure
    return None


def _judge_read(result: object, caught: list[warnings.WarningMessage], declared: type, path: Path) -> Outcome | None:
    """The failure one read is: None if it parsed (a BVH file into finite arrays) or raised the declared error,
    well worded, with no warning but BVHWarning."""
    failure = _judge_warnings(caught, path)
    if failure is None and isinstance(result, BaseException):
        failure = _judge_error(result, declared, path)
    elif failure is None and declared is BVHError and not (
        np.isfinite(result.rotations).all() and np.isfinite(result.translations).all()
    ):
        failure = Outcome("non-finite", 0, "the motion read has NaN or infinite values")
    return failure


def _same_motion(a, b) -> bool:
    return (
        a.skeleton.names == b.skeleton.names
        and a.skeleton.channels == b.skeleton.channels
        and np.array_equal(a.skeleton.parents, b.skeleton.parents)
        and np.array_equal(a.skeleton.offsets, b.skeleton.offsets)
        and a.fps == b.fps
        and np.array_equal(a.rotations, b.rotations)
        and np.array_equal(a.translations, b.translations)
    )


def _disagreement(from_file: object, from_bytes: object) -> Outcome | None:
    """The failure two reads of one BVH input are when they differ (None when they raise the same error or
    read the same motion)."""
    if isinstance(from_file, BaseException) or isinstance(from_bytes, BaseException):
        same = type(from_file) is type(from_bytes) and str(from_file) == str(from_bytes)
    else:
        same = _same_motion(from_file, from_bytes)
    if same:
        return None
    shown = ["a motion" if not isinstance(r, BaseException) else repr(str(r)[:120]) for r in (from_file, from_bytes)]
    return Outcome("disagree", 0, f"read_bvh: {shown[0]}; parse_bvh: {shown[1]}")


def _reading(origin: Seed, path: Path) -> tuple:
    """The reader of a file of ``origin``'s kind (not BVH) and its arguments."""
    if origin.kind.startswith("contacts"):
        return read_contacts, path, origin.num_frames
    if origin.kind == "limits":
        return read_limit_ranges, path, dict(origin.orders)
    if origin.kind == "mapping":
        return read_mapping, path, _point_lookup(origin.clip)
    return read_support_entries, path


@cache
def _point_lookup(clip: Path):
    """The point of a joint name (or ``'<joint>/End Site'``) in a clip's skeleton, as a mapping is read for it."""
    from segue.character.bodymap import point_index

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BVHWarning)
        skeleton = read_bvh(clip).skeleton
    return lambda name: point_index(skeleton, name)


def check(origin: Seed, data: bytes, folder: Path, slow: float = SLOW) -> Outcome:
    """Write ``data`` to a file in ``folder``, read it as a file of ``origin``'s kind, and judge the outcome
    (a read over ``slow`` CPU seconds is a failure)."""
    path = folder / FILE_NAMES[origin.kind]
    path.write_bytes(data)
    if origin.kind == "bvh":
        result, seconds, caught = _timed(read_bvh, path)
        again, again_seconds, again_caught = _timed(parse_bvh, data, str(path))
        seconds = max(seconds, again_seconds)
        failure = (
            _judge_read(result, caught, BVHError, path)
            or _judge_read(again, again_caught, BVHError, path)
            or _disagreement(result, again)
        )
    else:
        result, seconds, caught = _timed(*_reading(origin, path))
        failure = _judge_read(result, caught, DECLARED[origin.kind], path)
    if failure is not None:
        return Outcome(failure.status, max(seconds, failure.seconds), failure.message)
    if seconds > slow:
        return Outcome("slow", seconds, f"took {seconds:.2f} s")
    if isinstance(result, BaseException):
        return Outcome("rejected-line" if result.line else "rejected", seconds, str(result))
    return Outcome("parsed", seconds)


# -------------------------------------------------------------------------------------------------- a run


@dataclass
class Tally:
    """The outcomes of the run ``(kind, seed)``: counts by status, the slowest rejection ``(CPU seconds, input,
    what made it)``, the reasons given without a line, and the failures ``(input, what made it, outcome)``."""

    kind: str
    seed: int
    counts: Counter = field(default_factory=Counter)
    slowest_rejection: tuple[float, int, str] = (0.0, -1, "")
    reasons_without_line: Counter = field(default_factory=Counter)
    failures: list[tuple[int, str, Outcome]] = field(default_factory=list)

    @property
    def inputs(self) -> int:
        return sum(self.counts.values())

    def add(self, index: int, made: str, outcome: Outcome) -> None:
        self.counts[outcome.status] += 1
        if outcome.failed:
            self.failures.append((index, made, outcome))
        elif outcome.status.startswith("rejected"):
            if outcome.seconds > self.slowest_rejection[0]:
                self.slowest_rejection = (outcome.seconds, index, made)
            if outcome.status == "rejected":
                self.reasons_without_line[outcome.message.split(": ", 1)[-1][:60]] += 1


def scratch_folder() -> tempfile.TemporaryDirectory:
    """A temporary folder for the inputs, in memory (``/dev/shm``) where there is one: a disk is slower."""
    memory = Path("/dev/shm")
    return tempfile.TemporaryDirectory(prefix="segue-fuzz-", dir=memory if memory.is_dir() else None)


def run(
    kind: str, count: int, seed: int = 0, large_share: float = 0.0, slow: float = SLOW, progress=None
) -> Tally:
    """Read inputs ``0 … count-1`` of the run ``(kind, seed)`` (:func:`fuzzed_input`) and tally the outcomes.

    ``large_share`` is the share of BVH inputs mutated from a whole large file (:func:`large_seeds`); a read
    over ``slow`` CPU seconds is a failure; ``progress(done)`` is called every 10,000 inputs.
    """
    tally = Tally(kind, seed)
    with scratch_folder() as folder:
        for index in range(count):
            origin, data, steps = fuzzed_input(kind, seed, index, large_share)
            outcome = check(origin, data, Path(folder), slow)
            tally.add(index, f"{origin.name}: {'; '.join(steps)}", outcome)
            if progress is not None and (index + 1) % 10_000 == 0:
                progress(index + 1)
    return tally


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.fuzzing KIND SEED INDEX [-o FILE] [--large-share S]``: replay one input.

    Prints what made input ``INDEX`` of the run ``(KIND, SEED)`` and how reading it went; ``-o`` writes it to
    ``FILE`` (to try it with ``segue``). The long run's failures in docs/benchmarks.md name their inputs so.
    """
    import argparse

    parser = argparse.ArgumentParser(prog="python -m benchmarks.fuzzing", description=main.__doc__.split("\n\n")[0])
    parser.add_argument("kind", choices=KINDS)
    parser.add_argument("seed", type=int)
    parser.add_argument("index", type=int)
    parser.add_argument("-o", "--output", type=Path, help="write the input to this file")
    parser.add_argument(
        "--large-share", type=float, default=0.0, help="as in the run (the long BVH run's is bench_fuzz.LARGE_SHARE)"
    )
    args = parser.parse_args(argv)
    origin, data, steps = fuzzed_input(args.kind, args.seed, args.index, args.large_share)
    print(f"{origin.name}: {'; '.join(steps)} ({len(data)} bytes)")
    with scratch_folder() as folder:
        outcome = check(origin, data, Path(folder))
    print(f"{outcome.status} in {outcome.seconds:.3f} s CPU{': ' + outcome.message if outcome.message else ''}")
    if args.output is not None:
        args.output.write_bytes(data)
        against = f" (read it against {origin.clip}, {origin.num_frames} frames)" if origin.clip else ""
        print(f"wrote {args.output}{against}")
    return 1 if outcome.failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

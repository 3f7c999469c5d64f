"""Foot contacts: when each foot's heel and toe rest on the ground, detected from the data or given by the user.

Points
------
Each foot has two contact points (:data:`CONTACT_POINTS`): the *heel* is the ankle point (``Limb.end`` of the
leg) and the *toe* the toe point (``Limb.tip``). A contact mask is a bool array ``(F,)`` per point; frame ``k``
is in contact when the point rests on the ground at that frame.

Detection
---------
A point touches the ground when it is both *low* and *slow*:

* **Low**: its *clearance* — height above the local floor minus its own resting height — is small. The local
  floor at frame ``k`` is the lowest height of any *slow* foot point within ``floor_window`` seconds of
  ``k`` (it follows slopes, steps and platforms; a foot in the air does not lower it, nor does a fast
  outlier frame; where no point is slow within the window, the scene's floor is used). The resting height of a
  point is the 5th percentile of its height above that floor over the frames where it is slow: the ankle of
  a flat foot rests a few centimetres up, the toe near zero.
* **Slow**: its horizontal speed, a Savitzky–Golay derivative over about 1/15 s (so noise at 120 fps and
  at 30 fps is filtered alike), is small.

Both thresholds are fractions of the body height (``Scene.height``; speeds in body heights per second), with
hysteresis: a contact starts where the point is below the *enter* thresholds and lasts while it stays below
the looser *exit* thresholds (each run of "loosely low and slow" frames that contains a "strictly low and
slow" frame is a contact). Gaps shorter than ``max_gap`` seconds between contacts of a point are closed, and
contacts shorter than ``min_duration`` seconds are dropped. All of it runs on whole arrays.

**Pieces** (``breaks``): the frames may be runs of a clip that are not consecutive in time, joined (the known
frames on both sides of a gap that in-betweening may not read). The floor and resting heights come from all of
them; speeds, hysteresis, closing and dropping stay within each piece, and a contact reaching a break is kept
however short (it goes on beyond the piece). A piece of one frame has no speed: it counts as slow, and its
contacts follow its clearance.

File format (``--contacts`` on the command line)
------------------------------------------------
**JSON**: an object whose keys are contact points (``left_heel``, ``left_toe``, ``right_heel``, ``right_toe``)
or whole feet (``left``, ``right``: heel and toe alike), each a list of ``[start, stop]`` frame intervals,
0-based, ``stop`` excluded (as in ``--frames A:B``); an optional ``"frames"`` key gives the clip's frame count
and is checked against it. Points left out have no contact. Example::

    {"frames": 120, "left": [[0, 30], [60, 90]], "right_heel": [[25, 70]], "right_toe": [[25, 80]]}

**CSV**: a header row naming ``frame`` and any of the contact points (or ``left``/``right``), then one row per
frame with ``0``/``1`` (or ``true``/``false``) per column; every frame of the clip appears exactly once.
:func:`write_contacts` writes either form, chosen by the file's extension.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.ndimage import minimum_filter1d
from scipy.signal import savgol_filter

from .bodymap import BodyMap, find_body_map
from .files import atomic_write
from .kinematics import world_positions
from .motion import Motion
from .scene import Scene, infer_scene

#: the contact points, in the order of :attr:`Contacts.array` columns.
CONTACT_POINTS = ("left_heel", "left_toe", "right_heel", "right_toe")
#: contacts shorter than this (seconds) are dropped, and gaps shorter than this (seconds) between two closed.
MIN_DURATION = 0.08
MAX_GAP = 0.05
#: whole feet and the points they stand for (in user files).
FEET = {"left": ("left_heel", "left_toe"), "right": ("right_heel", "right_toe")}


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contact masks of the four foot points, bool arrays ``(F,)`` (True: the point rests on the ground)."""

    left_heel: np.ndarray
    left_toe: np.ndarray
    right_heel: np.ndarray
    right_toe: np.ndarray

    def __post_init__(self) -> None:
        masks = [np.asarray(getattr(self, name), dtype=bool).reshape(-1) for name in CONTACT_POINTS]
        if len({len(m) for m in masks}) != 1:
            raise ValueError(f"contact masks differ in length: {[len(m) for m in masks]}")
        for name, mask in zip(CONTACT_POINTS, masks):
            object.__setattr__(self, name, mask)

    @classmethod
    def from_array(cls, array: np.ndarray) -> Contacts:
        """Contacts from a bool array ``(F, 4)`` with columns in :data:`CONTACT_POINTS` order."""
        array = np.asarray(array, dtype=bool)
        if array.ndim != 2 or array.shape[1] != len(CONTACT_POINTS):
            raise ValueError(f"contacts array must be shaped (F, 4), got {array.shape}")
        return cls(*array.T)

    @classmethod
    def none(cls, num_frames: int) -> Contacts:
        """No contact at any of ``num_frames`` frames."""
        return cls.from_array(np.zeros((num_frames, len(CONTACT_POINTS)), dtype=bool))

    @property
    def num_frames(self) -> int:
        """Number of frames ``F`` of the masks."""
        return len(self.left_heel)

    def __len__(self) -> int:
        return self.num_frames

    @property
    def array(self) -> np.ndarray:
        """All masks as one bool array ``(F, 4)``, columns in :data:`CONTACT_POINTS` order."""
        return np.stack([getattr(self, name) for name in CONTACT_POINTS], axis=1)

    def point(self, name: str) -> np.ndarray:
        """The mask ``(F,)`` of a contact point or of a whole foot (``left``/``right``: heel or toe)."""
        if name in FEET:
            return getattr(self, name)
        if name not in CONTACT_POINTS:
            raise KeyError(f"no contact point {name!r}: expected one of {', '.join(CONTACT_POINTS + tuple(FEET))}")
        return getattr(self, name)

    @property
    def left(self) -> np.ndarray:
        """Frames where the left foot touches the ground (heel or toe), ``(F,)``."""
        return self.left_heel | self.left_toe

    @property
    def right(self) -> np.ndarray:
        """Frames where the right foot touches the ground (heel or toe), ``(F,)``."""
        return self.right_heel | self.right_toe

    @property
    def double_support(self) -> np.ndarray:
        """Frames where both feet touch the ground, ``(F,)``."""
        return self.left & self.right

    @property
    def flight(self) -> np.ndarray:
        """Frames where no foot touches the ground, ``(F,)``."""
        return ~(self.left | self.right)

    def __getitem__(self, frames) -> Contacts:
        """The contacts at a slice or an index array of frames."""
        return Contacts.from_array(self.array[frames])

    def intervals(self) -> dict[str, list[tuple[int, int]]]:
        """``{point: [(start, stop), ...]}`` for the four points (``stop`` excluded)."""
        return {name: intervals(getattr(self, name)) for name in CONTACT_POINTS}

    def as_dict(self) -> dict:
        """The JSON form of the file format (see the module docstring)."""
        result: dict = {"frames": self.num_frames}
        result.update({name: [list(i) for i in spans] for name, spans in self.intervals().items()})
        return result


def intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True in a bool array ``(F,)`` as ``[(start, stop), ...]``, ``stop`` excluded."""
    starts, stops = _runs(mask)
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


def mask_from_intervals(spans, num_frames: int) -> np.ndarray:
    """A bool array ``(num_frames,)``, True on each ``[start, stop)`` of ``spans``."""
    change = np.zeros(num_frames + 1, dtype=np.intp)
    for start, stop in spans:
        change[start] += 1
        change[stop] -= 1
    return np.cumsum(change[:-1]) > 0


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (excluded) indices of the runs of True in ``mask (F,)``."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return edges[0::2], edges[1::2]


def foot_points(body: BodyMap) -> dict[str, int | None]:
    """Point index of each contact point (see :mod:`segue.bodymap`): heels are ankles, toes are ``Limb.tip``."""
    left, right = body.legs
    return {"left_heel": left.end, "left_toe": left.tip, "right_heel": right.end, "right_toe": right.tip}


def contact_point_indices(body: BodyMap) -> list[int]:
    """The four contact points as point indices in :data:`CONTACT_POINTS` order; a leg without a toe point
    stands in its heel (its toe mask is then always empty)."""
    points = foot_points(body)
    return [points[n] if points[n] is not None else points[n.split("_")[0] + "_heel"] for n in CONTACT_POINTS]


@dataclass(frozen=True)
class FootSignals:
    """What contact detection looks at, per contact point (columns in :data:`CONTACT_POINTS` order).

    Attributes:
        clearance: height above the local floor minus the point's resting height ``(F, 4)``, body heights.
        speed: horizontal speed ``(F, 4)``, body heights per second.
        present: which points the body map has ``(4,)`` (a leg without a toe point has no toe contact).
    """

    clearance: np.ndarray
    speed: np.ndarray
    present: np.ndarray


def foot_signals(
    motion: Motion,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    positions: np.ndarray | None = None,
    slow: float = 0.15,
    floor_window: float = 1.0,
    smoothing: float = 1.0 / 15.0,
    breaks: Sequence[int] = (),
) -> FootSignals:
    """Clearance and horizontal speed of the four foot points (see the module docstring).

    Args:
        motion: the clip.
        body, scene: its body map and scene (found when left out).
        positions: world positions with End Sites ``(F, J + E, 3)``, if already computed.
        slow: speed (body heights per second) below which a point counts as slow when estimating its
            resting height.
        floor_window: half-width in seconds of the window of the local floor.
        smoothing: length in seconds of the Savitzky–Golay window of the speed.
        breaks: frames that start a new piece (module docstring): speeds are computed within each piece.
    """
    body = body or find_body_map(motion.skeleton)
    scene = scene or infer_scene(motion, body)
    if positions is None:
        positions = world_positions(motion, end_sites=True)
    present = np.array([point is not None for point in foot_points(body).values()])
    feet = positions[:, contact_point_indices(body)]
    heights = scene.height_of(feet) / scene.height
    ground = scene.ground(feet)
    speed = np.concatenate([_ground_speed(ground[a:b], motion.fps, smoothing)
                            for a, b in _pieces(breaks, len(ground))]) / scene.height
    is_slow = (speed < slow) & present
    # The local floor: the lowest slow foot point within the window (a fast point, such as the T-pose frame
    # that opens many CMU files, says nothing about the ground); the scene's floor where none is slow.
    window = max(1, int(round(floor_window * motion.fps)))
    resting_heights = np.where(is_slow, heights, np.inf).min(axis=1)
    floor = minimum_filter1d(resting_heights, size=2 * window + 1, mode="nearest")
    floor[~np.isfinite(floor)] = 0.0
    above = heights - floor[:, None]
    resting = np.empty(len(CONTACT_POINTS))
    for k in range(len(CONTACT_POINTS)):
        sample = above[is_slow[:, k], k] if is_slow[:, k].sum() >= 3 else above[:, k]
        resting[k] = np.percentile(sample, 5)
    return FootSignals(above - resting, speed, present)


def _pieces(breaks: Sequence[int], count: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` of the pieces of ``count`` frames split at ``breaks`` (each piece's first frame)."""
    edges = sorted({0, count, *(int(b) for b in breaks if 0 < b < count)})
    return list(itertools.pairwise(edges))


def _ground_speed(ground: np.ndarray, fps: float, smoothing: float) -> np.ndarray:
    """Speed ``(F, P)`` (file units per second) of ground-plane tracks ``(F, P, 2)``, Savitzky–Golay smoothed."""
    frames = ground.shape[0]
    if frames < 2:
        return np.zeros(ground.shape[:2])
    length = max(3, int(round(smoothing * fps)) | 1)
    if length > frames:
        length = frames if frames % 2 else frames - 1
    if length < 3:
        velocity = np.diff(ground, axis=0, append=ground[-1:]) * fps
    else:
        velocity = savgol_filter(ground, length, polyorder=2, deriv=1, delta=1.0 / fps, axis=0)
    return np.linalg.norm(velocity, axis=-1)


def detect_contacts(
    motion: Motion,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    height: float = 0.02,
    height_exit: float = 0.035,
    speed: float = 0.15,
    speed_exit: float = 0.3,
    min_duration: float = MIN_DURATION,
    max_gap: float = MAX_GAP,
    positions: np.ndarray | None = None,
    signals: FootSignals | None = None,
    breaks: Sequence[int] = (),
) -> Contacts:
    """Detect the contacts of heels and toes (see the module docstring for the method).

    Args:
        motion: the clip.
        body, scene: its body map and scene (found when left out).
        height, height_exit: clearance (body heights) below which a contact starts / continues.
            The defaults are 3.4 cm and 6 cm for a 1.7 m person.
        speed, speed_exit: horizontal speed (body heights per second) below which a contact starts /
            continues. The defaults are 0.26 m/s and 0.51 m/s for a 1.7 m person.
        min_duration: contacts shorter than this (seconds) are dropped.
        max_gap: gaps shorter than this (seconds) between two contacts of a point are closed.
        positions: world positions with End Sites ``(F, J + E, 3)``, if already computed.
        signals: the :func:`foot_signals`, if already computed (with the same ``breaks``).
        breaks: frames that start a new piece of frames not consecutive in time with the one before (module
            docstring).
    """
    if not (0 < height <= height_exit and 0 < speed <= speed_exit):
        raise ValueError("contact thresholds: need 0 < height <= height_exit and 0 < speed <= speed_exit")
    if signals is None:
        signals = foot_signals(motion, body, scene, positions=positions, slow=speed, breaks=breaks)
    strict = (signals.clearance < height) & (signals.speed < speed) & signals.present
    loose = (signals.clearance < height_exit) & (signals.speed < speed_exit) & signals.present
    masks = np.empty_like(strict)
    pieces = _pieces(breaks, len(strict))
    for k in range(len(CONTACT_POINTS)):
        for first, stop in pieces:
            mask = hysteresis(strict[first:stop, k], loose[first:stop, k])
            # A contact reaching a break goes on beyond its piece: kept however short.
            edges = np.zeros(len(mask), dtype=bool)
            edges[0] |= first > 0
            edges[-1] |= stop < len(strict)
            masks[first:stop, k] = clean_runs(mask, motion.fps, edges, min_duration, max_gap)
    return Contacts.from_array(masks)


def clean_runs(mask: np.ndarray, fps: float, edges: np.ndarray, min_duration: float = MIN_DURATION,
               max_gap: float = MAX_GAP) -> np.ndarray:
    """``mask (F,)`` of contact frames with its gaps shorter than ``max_gap`` seconds closed, then its runs
    shorter than ``min_duration`` seconds dropped, except runs holding a frame of ``edges (F,)`` (a contact
    going on beyond the frames seen)."""
    mask = close_gaps(mask, int(np.floor(max_gap * fps + 1e-9)))
    return drop_short(mask, int(np.ceil(min_duration * fps - 1e-9))) | keep_touching(mask, edges)


def keep_touching(mask: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The runs of True of ``mask (F,)`` that hold a frame of ``edges (F,)``."""
    return hysteresis(np.asarray(mask, dtype=bool) & edges, mask)


def hysteresis(strict: np.ndarray, loose: np.ndarray) -> np.ndarray:
    """Runs of ``loose (F,)`` that contain at least one frame of ``strict (F,)`` (which implies ``loose``)."""
    loose = np.asarray(loose, dtype=bool) | strict
    starts, stops = _runs(loose)
    hits = np.cumsum(np.concatenate(([0], np.asarray(strict, dtype=np.intp))))
    keep = hits[stops] - hits[starts] > 0
    return mask_from_intervals(zip(starts[keep], stops[keep]), len(loose))


def close_gaps(mask: np.ndarray, longest: int) -> np.ndarray:
    """``mask (F,)`` with its gaps of at most ``longest`` frames between two runs of True filled."""
    gaps_start, gaps_stop = _runs(~np.asarray(mask, dtype=bool))
    inner = (gaps_start > 0) & (gaps_stop < len(mask)) & (gaps_stop - gaps_start <= longest)
    filled = np.array(mask, dtype=bool)
    return filled | mask_from_intervals(zip(gaps_start[inner], gaps_stop[inner]), len(mask))


def drop_short(mask: np.ndarray, shortest: int) -> np.ndarray:
    """``mask (F,)`` without its runs of True shorter than ``shortest`` frames."""
    starts, stops = _runs(mask)
    keep = stops - starts >= shortest
    return mask_from_intervals(zip(starts[keep], stops[keep]), len(mask))


def read_contacts(path: str | os.PathLike, num_frames: int) -> Contacts:
    """Read user contacts for a clip of ``num_frames`` frames from a JSON or CSV file (module docstring).

    Raises ValueError naming the file and what is wrong (unknown point, bad interval, wrong frame count).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such contacts file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: cannot read the contacts file ({error})") from None
    if path.suffix.lower() == ".csv":
        return _contacts_from_csv(text, num_frames, str(path))
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error}); expected contacts as in docs/contacts.md") from None
    return contacts_from_dict(data, num_frames, str(path))


def contacts_from_dict(data: dict, num_frames: int, source: str = "contacts") -> Contacts:
    """Contacts from the JSON form ``{point or foot: [[start, stop], ...], "frames": F}`` (module docstring)."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: expected an object mapping contact points to [start, stop] intervals")
    if "frames" in data and data["frames"] != num_frames:
        raise ValueError(f"{source}: written for {data['frames']} frames, the clip has {num_frames}")
    masks = {name: np.zeros(num_frames, dtype=bool) for name in CONTACT_POINTS}
    for key, spans in data.items():
        if key == "frames":
            continue
        if key not in CONTACT_POINTS and key not in FEET:
            raise ValueError(
                f"{source}: unknown contact point {key!r} (expected {', '.join(CONTACT_POINTS + tuple(FEET))})"
            )
        if not isinstance(spans, list):
            raise ValueError(f"{source}: {key}: expected a list of [start, stop] intervals")
        for span in spans:
            valid = (
                isinstance(span, list) and len(span) == 2
                and all(isinstance(v, int) and not isinstance(v, bool) for v in span)
            )
            if not valid:
                raise ValueError(f"{source}: {key}: interval {span!r} is not [start, stop] in whole frames")
            start, stop = span
            if not 0 <= start < stop <= num_frames:
                raise ValueError(
                    f"{source}: {key}: interval [{start}, {stop}] must satisfy 0 <= start < stop <= {num_frames}"
                )
            for name in FEET.get(key, (key,)):
                masks[name][start:stop] = True
    return Contacts(**masks)


_TRUE = {"1", "true", "yes", "y", "t"}
_FALSE = {"0", "false", "no", "n", "f", ""}


def _contacts_from_csv(text: str, num_frames: int, source: str) -> Contacts:
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ValueError(f"{source}: empty contacts file")
    header = [h.strip() for h in rows[0]]
    if "frame" not in header:
        raise ValueError(f"{source}: the header must name a 'frame' column and contact points")
    columns = [h for h in header if h != "frame"]
    for name in columns:
        if name not in CONTACT_POINTS and name not in FEET:
            raise ValueError(
                f"{source}: unknown column {name!r} (expected frame, {', '.join(CONTACT_POINTS + tuple(FEET))})"
            )
    body = [r for r in rows[1:] if any(cell.strip() for cell in r)]
    if len(body) != num_frames:
        raise ValueError(f"{source}: {len(body)} frame rows, the clip has {num_frames} frames")
    masks = {name: np.zeros(num_frames, dtype=bool) for name in CONTACT_POINTS}
    seen = np.zeros(num_frames, dtype=bool)
    for line, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ValueError(f"{source}: line {line}: {len(row)} values, the header has {len(header)}")
        values = dict(zip(header, (cell.strip().lower() for cell in row)))
        try:
            frame = int(values["frame"])
        except ValueError:
            raise ValueError(f"{source}: line {line}: frame {values['frame']!r} is not a whole number") from None
        if not 0 <= frame < num_frames or seen[frame]:
            raise ValueError(f"{source}: line {line}: frame {frame} is out of range 0..{num_frames - 1} or repeated")
        seen[frame] = True
        for name in columns:
            if values[name] not in _TRUE | _FALSE:
                raise ValueError(f"{source}: line {line}: {name} = {values[name]!r}, expected 0 or 1")
            if values[name] in _TRUE:
                for point in FEET.get(name, (name,)):
                    masks[point][frame] = True
    return Contacts(**masks)


def write_contacts(contacts: Contacts, path: str | os.PathLike, inputs=()) -> None:
    """Write contacts as JSON intervals or, for a ``.csv`` path, one row per frame (module docstring)."""
    path = Path(path)
    with atomic_write(path, inputs=inputs, newline="") as handle:
        if path.suffix.lower() == ".csv":
            writer = csv.writer(handle, lineterminator="\n")
            writer.writerow(("frame",) + CONTACT_POINTS)
            for frame, row in enumerate(contacts.array.astype(int)):
                writer.writerow((frame, *row))
        else:
            handle.write(json.dumps(contacts.as_dict()) + "\n")

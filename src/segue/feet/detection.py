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
  floor at frame ``k`` is the lowest height of any *slow* foot point within ``floor_window`` seconds (:class:`segue.feet.settings.ContactSettings`) of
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

Sole contacts
-------------
:func:`sole_contacts` reads the soles (:mod:`segue.character.sole`) instead of the ankle and toe joints: per
foot, the heel pad and the forefoot each touch the ground when the part's lowest point is near the local floor
and its slowest point is slow (:class:`segue.feet.settings.SoleContactSettings`, with hysteresis). The local floor
is the median over ±1 s of the lowest slow sole point; a part's resting height is its 5th percentile above it
while slow, but no more than the other foot's same part's plus the contact height (a foot held up through a
whole clip does not make its height its rest); a flat foot (both parts at one height) with one part down has
both down (feet that sink through the floor as they stand). These are the contacts the balance measure's
support polygons are made of: the heel pad for a heel contact, the forefoot for a toe contact
(``docs/balance.md`` compares them with :func:`detect_contacts`, which misses double support, heel strikes and
toe-offs).

The files users write to give contacts instead are read in :mod:`segue.io.contact_files`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..character.bodymap import BodyMap, contact_point_indices, foot_points
from ..character.character import Character, character_of
from ..character.scene import Scene
from ..character.sole import HEEL_PART, TOE_PART
from ..kinematics.derivatives import savgol_derivative
from ..kinematics.forward import WorldPose, point_positions
from ..kinematics.smoothing import running_extreme
from ..model.contacts import CONTACT_POINTS, Contacts
from ..model.intervals import close_gaps, drop_short, hysteresis, keep_touching
from ..model.motion import Motion
from .settings import ContactSettings, SoleContactSettings, with_overrides


@dataclass(frozen=True)
class FootSignals:
    """What contact detection looks at, per contact point (columns in :data:`CONTACT_POINTS` order).

    Attributes
    ----------
    clearance : numpy.ndarray, shape (F, 4)
        Height above the local floor minus the point's resting height, body heights.
    speed : numpy.ndarray, shape (F, 4)
        Horizontal speed, body heights per second.
    present : numpy.ndarray, shape (4,)
        Which points the body map has (a leg without a toe point has no toe contact), bool.
    level : numpy.ndarray, shape (F, 4)
        Height above the scene's floor of each point's resting level (the local floor plus the point's resting
        height), body heights: a point's height is ``clearance + level``.
    """

    clearance: np.ndarray
    speed: np.ndarray
    present: np.ndarray
    level: np.ndarray

    def measured_from(self, reference: FootSignals) -> FootSignals:
        """These points' signals with their clearance measured from another clip's floor and resting levels.

        Parameters
        ----------
        reference : FootSignals
            The signals of the source of an edit (the same frames and points).

        Returns
        -------
        FootSignals
            Clearance ``clearance + level − reference.level``: an edit that lowers a toe by 1 cm reads 1 cm
            lower than its source, not "at its new resting level"; speeds as they are.
        """
        if reference.level.shape != self.level.shape:
            raise ValueError(f"reference signals cover {reference.level.shape[0]} frames, these {self.level.shape[0]}")
        return FootSignals(self.clearance + self.level - reference.level, self.speed, self.present, reference.level)


def foot_signals(
    motion: Motion,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    character: Character | None = None,
    pose: WorldPose | None = None,
    positions: np.ndarray | None = None,
    settings: ContactSettings | None = None,
    slow: float | None = None,
    floor_window: float | None = None,
    smoothing: float | None = None,
    breaks: Sequence[int] = (),
) -> FootSignals:
    """Clearance and horizontal speed of the four foot points (see the module docstring).

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames at ``motion.fps``.
    body, scene : BodyMap, Scene, optional
        Its body map and scene, found from ``motion`` when left out (or taken from ``character``).
    character : Character, optional
        The character of ``motion``'s skeleton: its body map and scene, instead of ``body`` and ``scene``.
    pose : WorldPose, optional
        The forward kinematics of ``motion``, if already computed.
    positions : numpy.ndarray, shape (F, J + E, 3), optional
        World positions of the joints and End Sites (``pose.points``), file units, if already computed.
    settings : ContactSettings, optional
        The detection settings (default :class:`ContactSettings`); ``speed`` is the speed below which a point
        counts as slow when its resting height is estimated.
    slow, floor_window, smoothing : float, optional
        Override ``settings.speed`` (body heights per second), ``settings.floor_window`` and
        ``settings.smoothing`` (seconds).
    breaks : sequence of int
        Frames that start a new piece (module docstring): speeds are computed within each piece.

    Returns
    -------
    FootSignals
        ``(F, 4)`` clearance (body heights) and speed (body heights per second), and which points exist.
    """
    character = character_of(motion, character, body, scene)
    settings = with_overrides(ContactSettings, settings, speed=slow, floor_window=floor_window, smoothing=smoothing)
    feet = _contact_positions(motion, character, pose, positions)
    return _signals(character, feet, motion.fps, settings, breaks)


def _contact_positions(motion: Motion, character: Character, pose: WorldPose | None,
                       positions: np.ndarray | None) -> np.ndarray:
    """World positions ``(F, 4, 3)`` of the contact points: from the points given, or the forward kinematics of
    the legs alone (:func:`segue.kinematics.forward.point_positions`, the same values)."""
    points = contact_point_indices(character.body("contact detection"))
    if positions is not None or pose is not None:
        return (pose.points if positions is None else positions)[:, points]
    return point_positions(motion.skeleton, motion.rotations, motion.translations, points)


def _signals(character: Character, feet: np.ndarray, fps: float, settings: ContactSettings,
             breaks: Sequence[int]) -> FootSignals:
    """:func:`foot_signals` of the world positions ``(F, 4, 3)`` of a clip's contact points at ``fps`` of
    ``character``."""
    scene = character.scene
    present = np.array([point is not None for point in foot_points(character.body("contact detection")).values()])
    heights = scene.height_of(feet) / scene.height
    ground = scene.ground(feet)
    speed = np.concatenate([_ground_speed(ground[a:b], fps, settings.smoothing)
                            for a, b in _pieces(breaks, len(ground))]) / scene.height
    is_slow = (speed < settings.speed) & present
    # The local floor: the lowest slow foot point within the window (a fast point, such as the T-pose frame
    # that opens many CMU files, says nothing about the ground); the scene's floor where none is slow.
    window = max(1, int(round(settings.floor_window * fps)))
    resting_heights = np.where(is_slow, heights, np.inf).min(axis=1)
    floor = running_extreme(resting_heights, window)
    floor[~np.isfinite(floor)] = 0.0
    above = heights - floor[:, None]
    resting = np.empty(len(CONTACT_POINTS))
    for k in range(len(CONTACT_POINTS)):
        sample = above[is_slow[:, k], k] if is_slow[:, k].sum() >= 3 else above[:, k]
        resting[k] = np.percentile(sample, 5)
    return FootSignals(above - resting, speed, present, floor[:, None] + resting)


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
        velocity = savgol_derivative(ground, length, polyorder=2, deriv=1, delta=1.0 / fps)
    return np.linalg.norm(velocity, axis=-1)


def detect_contacts(
    motion: Motion,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    character: Character | None = None,
    settings: ContactSettings | None = None,
    height: float | None = None,
    height_exit: float | None = None,
    speed: float | None = None,
    speed_exit: float | None = None,
    min_duration: float | None = None,
    max_gap: float | None = None,
    pose: WorldPose | None = None,
    positions: np.ndarray | None = None,
    signals: FootSignals | None = None,
    breaks: Sequence[int] = (),
) -> Contacts:
    """Detect the contacts of heels and toes (see the module docstring for the method).

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames.
    body, scene : BodyMap, Scene, optional
        Its body map and scene, found from ``motion`` when left out (or taken from ``character``).
    character : Character, optional
        The character of ``motion``'s skeleton, instead of ``body`` and ``scene``.
    settings : ContactSettings, optional
        Thresholds and windows (default :class:`ContactSettings`).
    height, height_exit, speed, speed_exit, min_duration, max_gap : float, optional
        Override the field of ``settings`` of that name: clearances in body heights, speeds in body heights
        per second, durations in seconds.
    pose : WorldPose, optional
        The forward kinematics of ``motion``, if already computed.
    positions : numpy.ndarray, shape (F, J + E, 3), optional
        World positions of the joints and End Sites (``pose.points``), file units, if already computed.
    signals : FootSignals, optional
        The :func:`foot_signals`, if already computed (with the same ``breaks``).
    breaks : sequence of int
        Frames that start a new piece of frames not consecutive in time with the one before (module
        docstring).

    Returns
    -------
    Contacts
        The ``(F,)`` masks of the four contact points.
    """
    settings = with_overrides(ContactSettings, settings, height=height, height_exit=height_exit, speed=speed,
                              speed_exit=speed_exit, min_duration=min_duration, max_gap=max_gap)
    if signals is None:
        character = character_of(motion, character, body, scene)
        signals = _signals(character, _contact_positions(motion, character, pose, positions), motion.fps, settings,
                           breaks)
    return contacts_from_signals(signals, motion.fps, settings, breaks)


def contacts_from_signals(signals: FootSignals, fps: float, settings: ContactSettings,
                          breaks: Sequence[int] = ()) -> Contacts:
    """The contacts of foot signals: hysteresis on the thresholds, then gaps closed and short runs dropped.

    Parameters
    ----------
    signals : FootSignals
        Clearance and speed ``(F, 4)`` of the four points.
    fps : float
        Frames per second of the clip.
    settings : ContactSettings
        Thresholds and windows.
    breaks : sequence of int
        Frames that start a new piece: hysteresis, closing and dropping stay within each piece, and a contact
        reaching a break is kept however short.

    Returns
    -------
    Contacts
        The ``(F,)`` masks of the four contact points.
    """
    strict = (signals.clearance < settings.height) & (signals.speed < settings.speed) & signals.present
    loose = (signals.clearance < settings.height_exit) & (signals.speed < settings.speed_exit) & signals.present
    masks = np.empty_like(strict)
    pieces = _pieces(breaks, len(strict))
    for k in range(len(CONTACT_POINTS)):
        for first, stop in pieces:
            mask = hysteresis(strict[first:stop, k], loose[first:stop, k])
            # A contact reaching a break goes on beyond its piece: kept however short.
            edges = np.zeros(len(mask), dtype=bool)
            edges[0] |= first > 0
            edges[-1] |= stop < len(strict)
            masks[first:stop, k] = clean_runs(mask, fps, edges, settings.min_duration, settings.max_gap)
    return Contacts.from_array(masks)


def clean_runs(mask: np.ndarray, fps: float, edges: np.ndarray, min_duration: float = ContactSettings.min_duration,
               max_gap: float = ContactSettings.max_gap) -> np.ndarray:
    """A contact mask with its short gaps closed, then its short runs dropped, except runs reaching ``edges``.

    Parameters
    ----------
    mask : numpy.ndarray, shape (F,)
        Contact frames, bool.
    fps : float
        Frames per second.
    edges : numpy.ndarray, shape (F,)
        Frames where a contact goes on beyond the frames seen, bool: a run holding one is kept however short.
    min_duration : float
        Runs shorter than this are dropped, seconds.
    max_gap : float
        Gaps shorter than this between two runs are closed, seconds.

    Returns
    -------
    numpy.ndarray, shape (F,)
        The cleaned mask, bool.
    """
    mask = close_gaps(mask, int(np.floor(max_gap * fps + 1e-9)))
    return drop_short(mask, int(np.ceil(min_duration * fps - 1e-9))) | keep_touching(mask, edges)


def sole_contacts(
    motion: Motion,
    *,
    character: Character | None = None,
    pose: WorldPose | None = None,
    settings: SoleContactSettings = SoleContactSettings(),
) -> Contacts:
    """Heel-pad and forefoot contacts of both feet from their soles (module docstring, *Sole contacts*).

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames at ``motion.fps``.
    character : Character, optional
        The character of ``motion``'s skeleton (its scene and soles); found from ``motion`` when None.
    pose : WorldPose, optional
        The forward kinematics of ``motion``, if already computed.
    settings : SoleContactSettings
        Thresholds and windows.

    Returns
    -------
    Contacts
        ``left_heel``/``right_heel``: the heel pads, ``left_toe``/``right_toe``: the forefeet.
    """
    character = character_of(motion, character)
    pose = WorldPose.of(motion) if pose is None else pose
    points = character.soles("sole contacts").points(pose)
    clearance, speed, lowest = _sole_signals(character.scene, points, motion.fps, settings)
    strict = (clearance < settings.height) & (speed < settings.speed)
    loose = (clearance < settings.height_exit) & (speed < settings.speed_exit)
    contact = np.empty_like(strict)
    for side, part in itertools.product(range(2), range(2)):
        contact[:, side, part] = hysteresis(strict[:, side, part], loose[:, side, part])
    flat = (np.abs(lowest[..., 1] - lowest[..., 0]) < settings.flat)[..., None]
    contact |= contact[..., ::-1] & flat & (speed < settings.speed_exit)
    shortest = int(np.ceil(settings.min_duration * motion.fps - 1e-9))
    for side, part in itertools.product(range(2), range(2)):
        contact[:, side, part] = drop_short(contact[:, side, part], shortest)
    return Contacts.from_array(contact.reshape(len(contact), 4))


def _sole_signals(scene: Scene, points: np.ndarray, fps: float, settings: SoleContactSettings
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clearance and speed of each sole part ``(F, 2, 2)`` (feet, then heel pad and forefoot), body heights and
    body heights per second, and the parts' lowest heights ``(F, 2, 2)`` above the scene's floor, body heights,
    from the sole points ``(F, 2, K, 3)``."""
    frames, height = len(points), scene.height
    heights = scene.height_of(points) / height
    point_speed = _ground_speed(scene.ground(points).reshape(frames, -1, 2), fps, settings.smoothing)
    point_speed = point_speed.reshape(heights.shape) / height
    parts = (HEEL_PART, TOE_PART)
    speed = np.stack([point_speed[..., part].min(axis=-1) for part in parts], axis=-1)
    lowest = np.stack([heights[..., part].min(axis=-1) for part in parts], axis=-1)
    slow = speed < settings.speed
    floor = _local_floor(np.where(slow, lowest, np.nan).reshape(frames, -1), fps, settings.floor_window)
    above = lowest - floor[:, None, None]
    resting = np.array([[np.percentile(above[slow[:, s, p], s, p], 5) if slow[:, s, p].sum() >= 3 else 0.0
                         for p in range(2)] for s in range(2)])
    resting = np.minimum(resting, resting[::-1] + settings.height)
    return above - resting, speed, lowest


def _local_floor(heights: np.ndarray, fps: float, window: float) -> np.ndarray:
    """The floor's height ``(F,)`` near each frame: the median, over the frames within ``window`` seconds, of the
    lowest of ``heights (F, P)`` (NaN where a point says nothing: it moves fast); 0 (the scene's floor) where no
    height is known in the window."""
    lowest = np.min(np.where(np.isnan(heights), np.inf, heights), axis=1)
    lowest = np.where(np.isfinite(lowest), lowest, np.nan)
    span = max(1, round(window * fps))
    padded = np.concatenate((np.full(span, np.nan), lowest, np.full(span, np.nan)))
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * span + 1)
    known = np.isfinite(windows).any(axis=1)
    floor = np.zeros(len(lowest))
    if known.any():
        floor[known] = np.nanmedian(windows[known], axis=1)
    return floor

"""Footskate cleanup (Kovar, Schreiner, Gleicher 2002): pin planted feet, solve the legs with the limb IK.

:func:`plant_feet` is the reusable core — "hold these feet at these world goals on these frames, blend in and
out" — which :func:`cleanup` runs with goals taken from the clip's own contacts, and which transitions and
balance call with goals of their own (:class:`FootTargets`). ``docs/contacts.md`` gives the why and the
measured effect.

Goals of a plant (:func:`pin_targets`)
--------------------------------------
A *plant* of a foot is a run of frames where its heel or its toe touches the ground (:mod:`segue.feet.detection`).
The contact detector lets a contact last until its point is 0.035 H up, so a plant runs on while the captured
heel rolls off and the toe comes down: holding the whole foot there flattens a rolling foot and lowers it,
and its release skids low over the floor. So, with the clip's foot signals (its points' clearances above
their resting levels), a plant holds what slides and lets the rest be as captured:

* **Ground position and heading.** Where the heel touches, the ankle's ground position is held; where only the
  toe does, or where the foot stands on its toe (:func:`on_toe`: the heel ``roll_clearance`` above the toe, as
  it rolls off at the plant's end or turns on the toe) however long the heel's contact lasts, the toe's — where the held foot put it
  at the heel frames around: the resting toe is the pivot and the heel rises. The foot's heading (ankle to toe
  on the ground) is held too, the turn eased to at most ``max_turn`` (``tanh``) so that a foot pivoting on the
  floor goes on pivoting. The held pose is the source's a share ``α`` along the foot's path over the plant
  (:func:`anchor_fractions`): the plant's slide has to be made up in the swings around it, ``α`` of it before
  and ``1 − α`` after, as they travel in the air (a shuffling swing gets less, one reaching the clip's edge,
  where nothing is released, all). A plant that turns on its toe (:func:`turns_on_toe`: the heel, hovering with a
  flickering contact, travels far more than the toe) holds the toe on every frame and lets the heel swing.
* **Height, pitch and roll** are held only as far as the foot lies flat: a hold ``w`` (:func:`flat_weights`,
  1 below ``flat_clearance[0]``, 0 above ``flat_clearance[1]``, faded in and out over ``tilt_taper`` at the
  plant's released ends) slerps the orientation towards the plant's steady pose and moves the ankle's height
  as far towards its median, each frame keeping its eased heading. At a plant's released ends the foot is as
  captured but for its ground position and heading, so a release lowers nothing.

Without foot signals — the support feet of new frames, whose blend has no captured foot under it — a plant
holds the whole foot pose over its frames: the ankle at the **median** of its positions (the point nearest
all of them, which splits a slide between the plant's ends) and the mean of its orientations.

Blending (:func:`spread_corrections`)
-------------------------------------
On planted frames the correction of a foot is the move from the source ankle to its goal (a vector, and a
rotation vector for the orientation). Off the plants it decays to zero over ``L = min(blend_frames + 1, gap)``
frames along the quintic that starts with the correction's value and slope at the plant's end (one-sided
differences inside the plant) and ends at zero with zero slope and curvature — so the foot leaves and
reaches its plant without a jump in position or velocity. Between two plants closer than that the decay
from one and the rise to the next add up; frames farther than ``blend_frames`` from every plant keep their
goals (the source's). The weight of a goal (1 on planted frames) fades with the smootherstep
``S(u) = 6u⁵ − 15u⁴ + 10u³`` over the same frames; it decides how far the body moves for the goal.

Releases (:func:`spread_over_swing`)
------------------------------------
The goals of a foot whose targets carry a swing clock (:func:`swing_clock`: the pins of a clip's contacts)
are spread differently: a released correction is made up across the swing to the foot's next plant (at most
``swing_seconds``), as the clock runs — by the source ankle's ground step times how far its lowest point is
lifted (full from ``lifted``, ``floor_rate`` on the floor) — so the catch-up happens in the air, never as a
low fast slide. Only the ground part of the correction's slope is carried out of the plant (the quintic with
zero value over the blend), so the foot's ground velocity stays continuous and a landing foot is not pulled
down.

Root and legs (:func:`plant_feet`)
----------------------------------
The body (:func:`segue.character.bodymap.body_root`, the joint nearest the pelvis whose position channels carry it,
so the skeleton and channel layout stay as they are) moves only where a goal comes near or beyond the leg's
reach. Per leg and frame the goal may lie as far from the hip as the source's ankle did; farther than that,
in a band of ``reach_softness`` of the leg's length below ``(1 − reach_margin)`` of it (settings), the body is pulled
towards the goal by what exceeds an eased distance (``tanh``, C²), so the knee straightens gradually instead
of locking. The pull is weighted by the goal's weight and smoothed over time with a Gaussian of
``blend_frames / 2`` frames (so changes reach ``2.5 · blend_frames`` frames beyond a plant); planted goals
still beyond the limit (two legs pulling apart) are then covered by further smoothed steps. A planted leg
that is straight in the source and whose plant moves its foot is kept ``straight_margin`` (:class:`segue.feet.settings.PlantSettings`) short of full
extension, where the knee angle would swing with every fraction of a millimetre of its goal; the margin
grows with the plant's largest correction (in full from ``straight_margin`` of the leg's length on, one
value per plant so the knee does not wiggle where the correction passes through zero). So a goal no farther
from the hip than the source's ankle, in particular a foot already at its goal, is never eased and never
moves the body, and the leg solver gives such a leg back as it was (:mod:`segue.feet.ik`, *which side*): a plant
that asks nothing changes nothing. A foot that does not wholly hold its goal (blending, or swinging) follows
the body's move in proportion to ``1 − weight`` in the ground plane only — not its dip, which would bring a
landing foot in lower than captured — and its goal is eased into reach (it is not planted, so it may give).
Each leg is then solved on its solved frames (a weight, a goal that differs from the source, or a body move)
in closed form with :func:`segue.feet.ik.solve_limb` (swivel as in the source; the solver's own soft limit off,
since the goals arrive eased).
"""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from ..character.bodymap import BodyMap, Limb
from ..character.character import Character, character_of
from ..character.limbs import LimbChain
from ..character.scene import Scene
from ..kinematics.forward import WorldPose
from ..kinematics.smoothing import gaussian_frames
from ..model.contacts import FEET, Contacts, expect_contacts
from ..model.intervals import intervals, label_runs
from ..model.motion import Motion, expect_motion
from ..model.rotation import (
    quat_conj,
    quat_from_rotvec,
    quat_mean,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
    quat_to_rotvec,
)
from .detection import FootSignals, foot_signals
from .ik import JointLimits, limb_chain, solve_limb
from .settings import LimbSettings, PlantSettings, with_overrides

#: the default of :attr:`PlantSettings.blend_seconds`, for the layers above that do not take the settings yet.
BLEND_SECONDS = PlantSettings.blend_seconds


@dataclass(frozen=True, eq=False)
class FootTargets:
    """World goals of one foot's ankle on its planted frames.

    Attributes
    ----------
    planted : numpy.ndarray, shape (F,)
        Bool, the frames on which the goals hold exactly.
    positions : numpy.ndarray, shape (F, 3)
        World positions of the ankle point (``Limb.end``), file units; read on planted frames only.
    orientations : numpy.ndarray, shape (F, 4), or None
        World rotations of the ankle joint (unit quaternions), read on planted frames only; None to keep the
        ankle's local rotation (the foot then turns with the shin).
    clock : numpy.ndarray, shape (F,), or None
        The foot's swing clock (:func:`swing_clock`, non-decreasing): a released correction is made up across
        the swing as the clock runs, where the source foot is lifted and moving (:func:`spread_over_swing`).
        None: corrections fade over the blend in plain time (:func:`spread_corrections`), as for goals of
        one's own.
    """

    planted: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray | None = None
    clock: np.ndarray | None = None

    def __post_init__(self) -> None:
        planted = np.asarray(self.planted, dtype=bool).reshape(-1)
        positions = np.asarray(self.positions, dtype=float)
        if positions.shape != (len(planted), 3):
            raise ValueError(f"foot targets: positions must be shaped ({len(planted)}, 3), got {positions.shape}")
        if self.orientations is not None:
            orientations = np.asarray(self.orientations, dtype=float)
            if orientations.shape != (len(planted), 4):
                raise ValueError(
                    f"foot targets: orientations must be shaped ({len(planted)}, 4), got {orientations.shape}"
                )
            object.__setattr__(self, "orientations", orientations)
        if self.clock is not None:
            clock = np.asarray(self.clock, dtype=float)
            if clock.shape != planted.shape:
                raise ValueError(f"foot targets: the clock must be shaped ({len(planted)},), got {clock.shape}")
            object.__setattr__(self, "clock", clock)
        object.__setattr__(self, "planted", planted)
        object.__setattr__(self, "positions", positions)


@dataclass(frozen=True, eq=False)
class PlantResult:
    """What :func:`plant_feet` returns.

    Attributes
    ----------
    motion : Motion
        The motion with the legs solved and the root moved where needed.
    solved : numpy.ndarray, shape (F, 2)
        Bool, frames on which the left / right leg was solved (planted or blending).
    root_offset : numpy.ndarray, shape (F, 3)
        World translation added to the body, file units (zero where not needed).
    unreachable : numpy.ndarray, shape (F, 2)
        Bool, frames where a leg's goal stayed out of reach (met as closely as the solver's soft limit allows).
    """

    motion: Motion
    solved: np.ndarray
    root_offset: np.ndarray
    unreachable: np.ndarray


def smootherstep(u: np.ndarray) -> np.ndarray:
    """``6u⁵ − 15u⁴ + 10u³`` of ``u`` clipped to ``[0, 1]``: 0 → 1 with zero slope and curvature at both ends.

    Parameters
    ----------
    u : array_like, any shape
        The parameter.

    Returns
    -------
    numpy.ndarray, same shape
        In ``[0, 1]``.
    """
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def quintic_decay(u: np.ndarray, value: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """The quintic ``x(u)``, ``u ∈ [0, 1]``, with ``x, x', x''`` = ``value, slope, 0`` at 0 and ``0, 0, 0`` at 1.

    Parameters
    ----------
    u : array_like, shape (N,)
        The parameter, clipped to ``[0, 1]``.
    value : array_like, shape (N, D)
        Values at ``u = 0``.
    slope : array_like, shape (N, D)
        Slopes at ``u = 0``, with respect to ``u``.

    Returns
    -------
    numpy.ndarray, shape (N, D)
    """
    u = np.clip(u, 0.0, 1.0)[:, None]
    u2, u3 = u * u, u * u * u
    return value * (1.0 - u3 * (10.0 - 15.0 * u + 6.0 * u2)) + slope * offset_decay(u)


def offset_decay(u: np.ndarray) -> np.ndarray:
    """The slope part of :func:`quintic_decay`, ``u − 6u³ + 8u⁴ − 3u⁵ = u (1 + 3u) (1 − u)³``: value 0, unit slope
    and zero curvature at ``u = 0``; value, slope and curvature 0 at ``u >= 1`` (Bollo's inertialization decay
    of an offset's velocity).

    Parameters
    ----------
    u : array_like, any shape
        The parameter, clipped to ``[0, 1]``.

    Returns
    -------
    numpy.ndarray, same shape
    """
    u = np.clip(u, 0.0, 1.0)
    return u - u * u * u * (6.0 - 8.0 * u + 3.0 * (u * u))


class _Runs(NamedTuple):
    """Per frame ``(F,)``, the planted runs around it: the last planted frame before or at it (``previous``,
    -1 if none), the first at or after it (``following``, ``F`` if none), whether there are such, the frames
    between them (``gap``, the largest integer where one is missing) and both clipped into the clip (``after``,
    ``before``: the frames whose values a spread reads)."""

    frame: np.ndarray
    previous: np.ndarray
    following: np.ndarray
    has_previous: np.ndarray
    has_following: np.ndarray
    gap: np.ndarray
    after: np.ndarray
    before: np.ndarray


def _runs(planted: np.ndarray) -> _Runs:
    """The :class:`_Runs` of ``planted (F,)``."""
    count = len(planted)
    frame = np.arange(count)
    previous = np.maximum.accumulate(np.where(planted, frame, -1))
    following = np.minimum.accumulate(np.where(planted, frame, count)[::-1])[::-1]
    has_previous, has_following = previous >= 0, following < count
    gap = np.where(has_previous & has_following, following - previous, np.iinfo(np.intp).max)
    return _Runs(frame, previous, following, has_previous, has_following, gap, np.clip(previous, 0, count - 1),
                 np.clip(following, 0, count - 1))


def _quintic_fades(values: np.ndarray, slopes_of: np.ndarray, planted: np.ndarray, runs: _Runs, length: np.ndarray,
                   continued: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The quintics (:func:`quintic_decay`) out of each plant's end and into each plant's start, ``(F, D)`` each,
    over ``length (F,)`` frames: from ``values (F, D)`` at the plant's frame, with the slope of ``slopes_of (F, D)``
    inside the plant (one-sided differences; zero for a one-frame run) projected by ``continued (D, D)``. Zero
    where there is no plant on that side."""
    slope_end = _inner_difference(slopes_of, planted)
    slope_start = -_inner_difference(slopes_of[::-1], planted[::-1])[::-1]
    if continued is not None:
        slope_end, slope_start = slope_end @ continued.T, slope_start @ continued.T
    scale = length[:, None]
    fade_out = quintic_decay((runs.frame - runs.previous) / length, values[runs.after], slope_end[runs.after] * scale)
    fade_in = quintic_decay((runs.following - runs.frame) / length, values[runs.before],
                            -slope_start[runs.before] * scale)
    return np.where(runs.has_previous[:, None], fade_out, 0.0), np.where(runs.has_following[:, None], fade_in, 0.0)


def spread_corrections(values: np.ndarray, planted: np.ndarray, blend_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Corrections on every frame from those on planted frames (module docstring, *Blending*).

    Parameters
    ----------
    values : array_like, shape (F, D)
        Corrections, read on planted frames.
    planted : array_like, shape (F,)
        Bool.
    blend_frames : int
        Frames over which a correction fades in or out (>= 0).

    Returns
    -------
    spread : numpy.ndarray, shape (F, D)
        The given corrections on planted frames, zero far from every plant.
    weights : numpy.ndarray, shape (F,)
        In ``[0, 1]``: 1 on planted frames, the summed smootherstep fades on blending frames, 0 elsewhere.
    """
    values = np.asarray(values, dtype=float)
    planted = np.asarray(planted, dtype=bool)
    runs = _runs(planted)
    length = np.maximum(np.minimum(blend_frames + 1, runs.gap), 1).astype(float)
    fade_out, fade_in = _quintic_fades(values, values, planted, runs, length)
    spread = fade_out + fade_in
    spread[planted] = values[planted]
    weight_out = np.where(runs.has_previous, smootherstep(1.0 - (runs.frame - runs.previous) / length), 0.0)
    weight_in = np.where(runs.has_following, smootherstep(1.0 - (runs.following - runs.frame) / length), 0.0)
    return spread, np.where(planted, 1.0, weight_out + weight_in)


def spread_over_swing(values: np.ndarray, planted: np.ndarray, clock: np.ndarray, blend_frames: int,
                      swing_frames: int, continued: np.ndarray | None = None) -> np.ndarray:
    """Corrections on every frame from those on planted frames, made up across the swings on a clock (module
    docstring, *Releases*).

    Off the plants a correction is the sum of two parts, from the plant before and from the one after:

    * its **value** at the plant's end (start) fades out (in) as ``1 − S(σ)``, ``S`` the smootherstep and ``σ``
      the progress of ``clock`` over the ``L = min(swing_frames, gap)`` frames after the plant's last frame
      (before its first), ``gap`` the distance to the other plant: between two plants closer than
      ``swing_frames`` that is ``v_end (1 − S(σ)) + v_start S(σ)``, one move across the swing. Before the first
      plant and after the last, where the clip's edge lies within ``swing_frames``, the value holds to the edge
      (there is nothing to meet there);
    * its **slope** inside the plant, projected by ``continued``, decays along :func:`quintic_decay` with zero
      value over ``min(blend_frames + 1, gap)`` frames: the foot's velocity along what the projection keeps
      (its ground components) stays continuous at the plant's ends. A vertical slope is not carried on: the
      source still settles on a plant's first frames, and carrying that out would lower a landing foot.

    Parameters
    ----------
    values : array_like, shape (F, D)
        Corrections, read on planted frames.
    planted : array_like, shape (F,)
        Bool.
    clock : array_like, shape (F,)
        Non-decreasing (:func:`swing_clock`; ``np.arange(F)`` spreads in plain time).
    blend_frames : int
        Frames over which the slope decays (>= 0).
    swing_frames : int
        Longest spread of a value, frames (>= 1).
    continued : array_like, shape (D, D), optional
        The projection of the slopes (:func:`ground_projection`); None keeps them whole.

    Returns
    -------
    numpy.ndarray, shape (F, D)
        The given values on planted frames; zero farther than ``swing_frames`` from every plant but towards a
        near edge of the clip.
    """
    values = np.asarray(values, dtype=float)
    planted = np.asarray(planted, dtype=bool)
    clock = np.asarray(clock, dtype=float)
    runs, count = _runs(planted), len(planted)
    span = np.maximum(np.minimum(swing_frames, runs.gap), 1)
    out_end, in_start = np.clip(runs.after + span, 0, count - 1), np.clip(runs.before - span, 0, count - 1)
    progress_out = (clock - clock[runs.after]) / np.maximum(clock[out_end] - clock[runs.after], 1e-300)
    progress_in = (clock[runs.before] - clock) / np.maximum(clock[runs.before] - clock[in_start], 1e-300)
    progress_out = np.where(runs.frame - runs.previous >= span, 1.0, progress_out)
    progress_in = np.where(runs.following - runs.frame >= span, 1.0, progress_in)
    progress_in = np.where(~runs.has_previous & (runs.following < swing_frames), 0.0, progress_in)
    progress_out = np.where(~runs.has_following & (runs.previous >= count - swing_frames), 0.0, progress_out)
    held_out = np.where(runs.has_previous[:, None], values[runs.after] * (1.0 - smootherstep(progress_out))[:, None], 0.0)
    held_in = np.where(runs.has_following[:, None], values[runs.before] * (1.0 - smootherstep(progress_in))[:, None], 0.0)
    length = np.maximum(np.minimum(blend_frames + 1, runs.gap), 1).astype(float)
    slope_out, slope_in = _quintic_fades(np.zeros_like(values), values, planted, runs, length, continued)
    spread = held_out + held_in + slope_out + slope_in
    spread[planted] = values[planted]
    return spread


def ground_projection(scene: Scene, size: int) -> np.ndarray:
    """The projection of a correction onto its ground part: the horizontal components of its position and the
    up component of its rotation vector (its change of heading).

    Parameters
    ----------
    scene : Scene
        The up axis.
    size : int
        3 (a position) or 6 (a position, then a rotation vector).

    Returns
    -------
    numpy.ndarray, shape (size, size)
    """
    vertical = np.diag(scene.vertical(np.ones(3)) ** 2)
    blocks = [np.eye(3) - vertical] + ([vertical] if size == 6 else [])
    projection = np.zeros((size, size))
    for k, block in enumerate(blocks):
        projection[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = block
    return projection


def _inner_difference(values: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Per frame, the backward difference ``(F, D)`` of ``values`` where it and the frame before are planted."""
    difference = np.zeros_like(values)
    inside = planted[1:] & planted[:-1]
    difference[1:][inside] = (values[1:] - values[:-1])[inside]
    return difference


def pin_targets(
    motion: Motion,
    contacts: Contacts,
    body: BodyMap | None = None,
    blend_frames: int | None = None,
    *,
    character: Character | None = None,
    pose: WorldPose | None = None,
    signals: FootSignals | None = None,
    settings: PlantSettings | None = None,
) -> dict[str, FootTargets]:
    """The goals of every plant of both feet, from the motion's own foot poses (module docstring, *Goals*).

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames.
    contacts : Contacts
        Its contacts (``F`` frames): each run where a foot's heel or toe touches is a plant.
    body : BodyMap, optional
        Its body map, found from the joint names when left out (or taken from ``character``).
    blend_frames : int, optional
        Frames over which a plant's hold of the foot's height and tilt fades in after its first frame and out
        before its last; default ``settings.tilt_taper`` seconds.
    character : Character, optional
        The character of ``motion``'s skeleton (its legs and scene), instead of ``body``.
    pose : WorldPose, optional
        World rotations and points of ``motion``'s frames, if the caller has them.
    signals : FootSignals, optional
        The clearances of the contact points (:func:`segue.feet.detection.foot_signals` of ``motion``): with
        them a plant holds what slides and lets the foot roll and lift as captured, and its targets carry the
        foot's swing clock (the cleanup's plants); without, it holds the whole foot pose over its frames and
        fades over the blend (the support feet of new frames, whose blend has no captured foot to follow).
    settings : PlantSettings, optional
        What a plant holds and how it is released (default :class:`segue.feet.settings.PlantSettings`).

    Returns
    -------
    dict
        ``{"left": FootTargets, "right": FootTargets}``: world goals of each ankle ``(F, 3)`` (file units) and
        its orientation ``(F, 4)`` (None for an End Site ankle), planted on the contact frames, and the foot's
        swing clock where ``signals`` are given.
    """
    character = character_of(motion, character, body)
    settings = with_overrides(PlantSettings, settings)
    pose = WorldPose.of(motion) if pose is None else pose
    taper = _frames(motion.fps, blend_frames, settings.tilt_taper)
    return _pin(pose, character, contacts, signals, motion.fps, taper, settings)


def _pin(pose: WorldPose, character: Character, contacts: Contacts, signals: FootSignals | None, fps: float,
         taper: int, settings: PlantSettings) -> dict[str, FootTargets]:
    """:func:`pin_targets` of a pose at ``fps``, the hold tapered over ``taper`` frames (whole poses without
    ``signals``): the loop runs over feet and plants (a few per second), each step vectorised."""
    count = len(pose.points)
    if contacts.num_frames != count or (signals is not None and len(signals.clearance) != count):
        given = "" if signals is None else f" and foot signals {len(signals.clearance)}"
        raise ValueError(f"contacts cover {contacts.num_frames} frames{given}, the motion has {count}")
    scene = character.scene
    swing = _frames(fps, None, settings.swing_seconds)
    targets = {}
    for side, (foot, leg) in enumerate(zip(FEET, character.body("planting feet").legs)):
        heel, toe = contacts.foot_points(side).T
        ankle = pose.points[:, leg.end]
        turns = None if leg.end >= pose.num_joints else pose.rotations[:, leg.end]
        if signals is None:
            targets[foot] = _held_whole(ankle, turns, heel | toe)
            continue
        clearance = signals.clearance[:, 2 * side : 2 * side + 2]  # heel, toe
        lifted = lifted_steps(ankle, clearance.min(axis=1), scene, settings, 0.0)
        fractions = anchor_fractions(heel | toe, lifted, swing)
        clock = swing_clock(ankle, clearance.min(axis=1), scene, settings)
        if turns is None or leg.tip is None:
            targets[foot] = _held_point(ankle, heel | toe, fractions, scene, turns, clock)
        else:
            targets[foot] = _held_foot(pose, leg, (heel, toe), clearance, fractions, taper, scene, settings, clock)
    return targets


def _held_whole(ankle: np.ndarray, orientations: np.ndarray | None, planted: np.ndarray) -> FootTargets:
    """The goals of plants without foot signals: each holds the whole foot pose over its frames, the ankle at
    the median of its positions ``(F, 3)`` (the point nearest all of them, which splits a slide between the
    plant's ends) and the mean of its world ``orientations (F, 4)`` (None for an End Site ankle)."""
    positions = ankle.copy()
    orientations = None if orientations is None else orientations.copy()
    for start, stop in intervals(planted):
        positions[start:stop] = np.median(ankle[start:stop], axis=0)
        if orientations is not None:
            orientations[start:stop] = quat_mean(orientations[start:stop])
    return FootTargets(planted, positions, orientations)


def lifted_steps(ankle: np.ndarray, lowest: np.ndarray, scene: Scene, settings: PlantSettings,
                 floor_rate: float) -> np.ndarray:
    """How far a foot travels in the air from each frame to the next.

    Parameters
    ----------
    ankle : numpy.ndarray, shape (F, 3)
        The source ankle's world positions, file units.
    lowest : numpy.ndarray, shape (F,)
        The clearance of the foot's lowest contact point, body heights.
    scene : Scene
        The up axis and body height.
    settings : PlantSettings
        ``lifted``: the clearance from which the foot counts as wholly in the air.
    floor_rate : float
        How much of a step on the floor counts (0: none).

    Returns
    -------
    numpy.ndarray, shape (F − 1,)
        The ankle's horizontal step, body heights, times ``r + (1 − r) S(c / lifted)`` averaged over the step's
        two frames (``S`` the smootherstep, ``c`` the clearance, ``r`` the floor rate).
    """
    step = np.linalg.norm(np.diff(scene.horizontal(ankle), axis=0), axis=-1) / scene.height
    lifted = floor_rate + (1.0 - floor_rate) * smootherstep(lowest / settings.lifted)
    return step * 0.5 * (lifted[1:] + lifted[:-1])


def swing_clock(ankle: np.ndarray, lowest: np.ndarray, scene: Scene, settings: PlantSettings) -> np.ndarray:
    """A foot's swing clock: it runs where the source foot is lifted and moving, so that a correction spread on
    it (:func:`spread_over_swing`) is made up in the air.

    Parameters
    ----------
    ankle : numpy.ndarray, shape (F, 3)
        The source ankle's world positions, file units.
    lowest : numpy.ndarray, shape (F,)
        The clearance of the foot's lowest contact point, body heights.
    scene : Scene
        The up axis and body height.
    settings : PlantSettings
        ``lifted`` and ``floor_rate`` (:func:`lifted_steps`).

    Returns
    -------
    numpy.ndarray, shape (F,)
        0 at the first frame, then the cumulative :func:`lifted_steps` at the floor rate, plus ``1e-6`` per
        frame so that it always advances (a foot standing still spreads in plain time).
    """
    steps = lifted_steps(ankle, lowest, scene, settings, settings.floor_rate)
    return np.concatenate(([0.0], np.cumsum(steps + 1e-6)))


def anchor_fractions(planted: np.ndarray, lifted: np.ndarray, swing_frames: int) -> list[float]:
    """Per plant, the share ``α`` of the source's slide during it that the swing before makes up.

    ``α = b / (b + a)``, ``b`` and ``a`` the travel in the air (``lifted``) over the swings before and after,
    each within ``swing_frames`` of the plant; a side reaching the clip's edge within ``swing_frames`` takes it
    all, since a correction holds to the edge there (``α = 1`` for a first plant near the clip's start, 0 for a
    last one near its end); ½ for a plant with both, or two swings that never lift.

    Parameters
    ----------
    planted : numpy.ndarray, shape (F,)
        Bool: the runs are the plants.
    lifted : numpy.ndarray, shape (F − 1,)
        How far the foot travels in the air from each frame to the next (:func:`lifted_steps`).
    swing_frames : int
        How far a correction is spread (:attr:`PlantSettings.swing_seconds`), frames.

    Returns
    -------
    list of float
        One ``α`` in ``[0, 1]`` per plant, in order.
    """
    runs = intervals(planted)
    count = len(planted)
    fractions = []
    for k, (start, stop) in enumerate(runs):
        first = runs[k - 1][1] if k > 0 else 0
        last = runs[k + 1][0] if k + 1 < len(runs) else count
        # lifted[j] runs from frame j to j + 1: a swing's steps from its plant's last frame to the next's first.
        before = np.inf if k == 0 and start < swing_frames else lifted[max(first - 1, start - swing_frames, 0):start].sum()
        after = (np.inf if k + 1 == len(runs) and stop > count - swing_frames
                 else lifted[stop - 1 : min(last, stop - 1 + swing_frames)].sum())
        if (np.isinf(before) and np.isinf(after)) or before + after < 1e-9:
            fractions.append(0.5)
        else:
            fractions.append(1.0 if np.isinf(before) else 0.0 if np.isinf(after) else float(before / (before + after)))
    return fractions


def path_point(points: np.ndarray, fraction: float) -> float:
    """The fractional index at which a path has covered a share of its length.

    Parameters
    ----------
    points : numpy.ndarray, shape (N, D)
        The path's points.
    fraction : float
        In ``[0, 1]``.

    Returns
    -------
    float
        In ``[0, N − 1]``, linear between points; ``fraction · (N − 1)`` where the path has no length.
    """
    steps = np.linalg.norm(np.diff(points, axis=0), axis=-1)
    total = steps.sum()
    if len(points) < 2 or total < 1e-12:
        return fraction * max(len(points) - 1, 0)
    return float(np.interp(fraction * total, np.concatenate(([0.0], np.cumsum(steps))), np.arange(len(points))))


def _at(values: np.ndarray, index: float) -> np.ndarray:
    """``values (N, ...)`` at a fractional index, linear between frames."""
    low = int(np.floor(index))
    high = min(low + 1, len(values) - 1)
    return values[low] + (index - low) * (values[high] - values[low])


def flat_weights(clearance: np.ndarray, flat_clearance: tuple[float, float]) -> np.ndarray:
    """How flat a foot lies, from the clearances of its heel and toe.

    Parameters
    ----------
    clearance : numpy.ndarray, shape (F, 2)
        Body heights.
    flat_clearance : tuple of float
        ``(c0, c1)``, :attr:`PlantSettings.flat_clearance`.

    Returns
    -------
    numpy.ndarray, shape (F,)
        ``1 − S((c − c0) / (c1 − c0))``, ``c`` the higher of the two clearances: 1 flat, 0 rolling.
    """
    low, high = flat_clearance
    return 1.0 - smootherstep((clearance.max(axis=1) - low) / (high - low))


def on_toe(clearance: np.ndarray, roll_clearance: float) -> np.ndarray:
    """Where a foot stands on its toe: its heel more than ``roll_clearance`` higher than its toe (both relative to
    their resting levels).

    Parameters
    ----------
    clearance : numpy.ndarray, shape (N, 2)
        Heel and toe clearances, body heights.
    roll_clearance : float
        :attr:`PlantSettings.roll_clearance`.

    Returns
    -------
    numpy.ndarray, shape (N,)
        Bool. There a plant holds the toe, which rests, however long the heel's contact lasts (the detector lets
        it last until the heel is 6 cm up): a heel rolling off at a plant's end, or a foot turning on its toe
        with the heel up in the middle of one.
    """
    return clearance[:, 0] - clearance[:, 1] > roll_clearance


def _held_point(ankle: np.ndarray, planted: np.ndarray, fractions: list[float], scene: Scene,
                orientations: np.ndarray | None, clock: np.ndarray) -> FootTargets:
    """The goals of an ankle ``(F, 3)`` without a toe to turn the foot by (an End Site ankle, or a leg without a
    toe point): each plant holds its ground position ``α`` along its path, its height and the world
    ``orientations (F, 4)`` as captured (None for an End Site)."""
    positions = ankle.copy()
    for (start, stop), alpha in zip(intervals(planted), fractions):
        ground = scene.horizontal(ankle[start:stop])
        positions[start:stop] = _at(ground, path_point(ground, alpha)) + scene.vertical(ankle[start:stop])
    return FootTargets(planted, positions, orientations, clock)


def _held_foot(pose: WorldPose, leg: Limb, points: tuple[np.ndarray, np.ndarray], clearance: np.ndarray,
               fractions: list[float], taper: int, scene: Scene, settings: PlantSettings,
               clock: np.ndarray) -> FootTargets:
    """The goals of a foot whose ankle is a joint (module docstring, *Goals*): per plant, the hold ``w`` is the
    flat weight faded in and out over ``taper`` frames at the ends the plant is released at (not the clip's);
    ``points``: the heel and toe contact frames ``(F,)``, ``clearance (F, 2)`` their clearances."""
    heel, toe = points
    planted = heel | toe
    ankle, rotation, tip = pose.points[:, leg.end], pose.rotations[:, leg.end], pose.points[:, leg.tip]
    flat = flat_weights(clearance, settings.flat_clearance)
    positions, orientations = ankle.copy(), rotation.copy()
    count = len(planted)
    for (start, stop), alpha in zip(intervals(planted), fractions):
        span, inside = slice(start, stop), np.arange(stop - start)
        since = inside if start > 0 else np.full(stop - start, taper)
        until = inside[::-1] if stop < count else np.full(stop - start, taper)
        hold = flat[span] * smootherstep(np.minimum(since, until) / max(taper, 1))
        on_heel = heel[span] & ~on_toe(clearance[span], settings.roll_clearance)
        if turns_on_toe(ankle[span], tip[span], (on_heel, toe[span]), scene, settings):
            on_heel = np.zeros_like(on_heel)
        positions[span], orientations[span] = _hold_plant(ankle[span], rotation[span], tip[span], (on_heel, toe[span]),
                                                          hold, alpha, scene, settings.max_turn)
    return FootTargets(planted, positions, orientations, clock)


def turns_on_toe(ankle: np.ndarray, tip: np.ndarray, points: tuple[np.ndarray, np.ndarray], scene: Scene,
                 settings: PlantSettings) -> bool:
    """Whether a plant pivots on its toe while its heel counts as held: over the frames where both are held, the
    source heel's ground path is ``pivot_ratio`` times the toe's and longer than ``pivot_travel`` (a foot turning
    far on its ball with the heel hovering near the floor, its contact flickering between heel and toe frames).
    Such a plant holds its toe on every frame and lets the heel swing about it, as captured.

    Parameters
    ----------
    ankle, tip : numpy.ndarray, shape (N, 3)
        The source ankle and toe over the plant, file units.
    points : tuple of numpy.ndarray, shape (N,) each
        The frames where the heel is held and where the toe touches.
    scene : Scene
        The up axis and body height.
    settings : PlantSettings
        ``pivot_ratio`` and ``pivot_travel``.

    Returns
    -------
    bool
    """
    both = points[0] & points[1]
    if both.sum() < 2:
        return False
    paths = [np.linalg.norm(np.diff(scene.horizontal(track[both]), axis=0), axis=-1).sum() / scene.height
             for track in (ankle, tip)]
    return bool(paths[0] > settings.pivot_travel and paths[0] > settings.pivot_ratio * paths[1])


def _hold_plant(ankle: np.ndarray, rotation: np.ndarray, tip: np.ndarray, points: tuple[np.ndarray, np.ndarray],
                hold: np.ndarray, alpha: float, scene: Scene, max_turn: float) -> tuple[np.ndarray, np.ndarray]:
    """The ankle goals ``(N, 3)`` and world orientations ``(N, 4)`` of one plant.

    ``ankle``, ``tip`` ``(N, 3)`` and ``rotation`` ``(N, 4)``: the source's ankle, toe and ankle rotation over
    the plant; ``points``: where the ankle (the heel) is held — not where the foot rolls onto its toe — and where
    the toe touches, ``(N,)`` each; ``hold (N,)`` how much of the height and tilt is held; ``alpha`` where along
    the pivot's ground path the plant is anchored (:func:`anchor_fractions`). The pivot is the ankle where the
    heel is held, else the toe, at the position the held foot puts it at the heel frames around (:func:`_pivot_toe`).
    """
    heel, toe = points
    local_toe = quat_rotate(quat_conj(rotation), tip - ankle)  # the toe in the ankle's frame
    chosen = heel & toe if (heel & toe).any() else heel if heel.any() else np.ones(len(heel), dtype=bool)
    ground = scene.horizontal((ankle if heel.any() else tip)[chosen])
    anchor = path_point(ground, alpha)
    spot = _at(ground, anchor)
    orientations, height = _held_tilt(rotation, local_toe, (chosen, anchor), hold, scene.vertical(ankle), scene,
                                      max_turn)
    foot = quat_rotate(orientations, local_toe)  # ankle to toe
    if not heel.any():
        return spot - scene.horizontal(foot) + scene.vertical(tip - foot), orientations
    goals = np.empty_like(ankle)
    goals[heel] = spot + height[heel]
    toe_only = np.flatnonzero(~heel)
    goals[toe_only] = (spot + scene.horizontal(_pivot_toe(foot, heel)[toe_only] - foot[toe_only])
                       + scene.vertical(tip[toe_only] - foot[toe_only]))
    return goals, orientations


def _pivot_toe(foot: np.ndarray, heel: np.ndarray) -> np.ndarray:
    """Where the held toe lies from the held heel on each frame, ``(N, 3)``: ``foot (N, 3)`` (ankle to toe) at
    the heel frames (``heel (N,)``, some true); between two heel frames the smootherstep from the one before to
    the one after (a foot re-planting its heel about the toe turns it once, not in a jump where the nearest heel
    frame changes); before the first and after the last, theirs."""
    frames = np.arange(len(heel))
    heel_frames = np.flatnonzero(heel)
    before = heel_frames[np.clip(np.searchsorted(heel_frames, frames, side="right") - 1, 0, None)]
    after = heel_frames[np.clip(np.searchsorted(heel_frames, frames), None, len(heel_frames) - 1)]
    share = smootherstep(np.where(after > before, (frames - before) / np.maximum(after - before, 1), 0.0))
    return foot[before] + share[:, None] * (foot[after] - foot[before])


def _held_tilt(rotation: np.ndarray, local_toe: np.ndarray, anchor: tuple[np.ndarray, float], hold: np.ndarray,
               height: np.ndarray, scene: Scene, max_turn: float) -> tuple[np.ndarray, np.ndarray]:
    """The orientations ``(N, 4)`` and the ankle's up components ``(N, 3)`` a plant holds.

    The source's ``rotation (N, 4)`` turned about up to the foot's heading (the ground direction of the toe,
    ``local_toe (N, 3)`` in the ankle's frame) at the plant's anchor (``anchor``: the frames its path runs over,
    the fractional index along them), the turn eased to at most ``max_turn`` (``tanh``); then slerped by ``hold
    (N,)`` towards the mean of those turned orientations where the hold is at least half its peak, turned about
    up to each frame's heading — the hold levels the foot, it does not turn it (a foot pivoting farther than
    ``max_turn`` keeps its eased heading however its hold varies) — and the source's ``height (N, 3)`` moved as
    far towards their median.
    """
    chosen, index = anchor
    heading = np.unwrap(scene.headings(quat_rotate(rotation, local_toe)))
    turn = max_turn * np.tanh((_at(heading[chosen], index) - heading) / max_turn)
    turned = quat_mul(scene.yaw(turn), rotation)
    if hold.max() <= 1e-6:
        return turned, height
    steady = hold >= 0.5 * hold.max()
    mean = quat_mean(turned[steady])
    mean_heading = scene.headings(quat_rotate(mean, local_toe[steady].mean(axis=0)))
    held = quat_mul(scene.yaw(heading + turn - mean_heading), np.broadcast_to(mean, turned.shape))
    level = np.median(height[steady], axis=0)
    return quat_slerp(turned, held, hold), hold[:, None] * level + (1.0 - hold)[:, None] * height


def _frames(fps: float, frames: int | None, seconds: float) -> int:
    """``frames``, checked to be >= 0, or ``seconds`` at ``fps`` (at least one frame)."""
    if frames is None:
        return max(1, int(round(seconds * fps)))
    if frames < 0:
        raise ValueError(f"blend_frames must be >= 0, got {frames}")
    return int(frames)


def soft_reach(distance: np.ndarray, start: np.ndarray, width: np.ndarray) -> np.ndarray:
    """A distance eased below a limit: itself up to ``start``; beyond, ``start + width · tanh((distance − start) /
    width)`` (C², below ``start + width``).

    Parameters
    ----------
    distance, start, width : array_like, broadcast
        Lengths, any one unit.

    Returns
    -------
    numpy.ndarray
        The eased distances.
    """
    width = np.maximum(width, 1e-300)
    return np.where(distance > start, start + width * np.tanh((distance - start) / width), distance)


def _reach_band(lengths: np.ndarray, sources: np.ndarray, weights: np.ndarray, corrections: np.ndarray,
                settings: PlantSettings) -> tuple[np.ndarray, np.ndarray]:
    """Per leg and frame ``(F, 2)``: where easing starts and the distance a goal must not pass.

    With ``m``, ``s``, ``σ`` the settings' reach margin, reach softness and straight margin: the limit is
    ``(1 − m)·length``, or the source's own distance where that is larger — a source leg straighter than the
    margin may stay nearly as straight, up to ``1 − weight · u · σ`` of its length, ``u`` the smootherstep of
    the plant's correction ``corrections (F, 2)`` (its largest foot move, spread over the blends) over
    ``σ · length``. Easing starts at the source's distance, but no nearer than ``s·length`` below the limit: a
    goal no farther from the hip than the source's ankle is never eased and never moves the body.
    """
    margin, straight = settings.reach_margin, settings.straight_margin
    straighten = weights * smootherstep(corrections / (straight * np.maximum(lengths, 1e-300)))
    limit = np.maximum((1.0 - margin) * lengths, np.minimum(sources, (1.0 - straighten * straight) * lengths))
    return np.clip(sources, limit - settings.reach_softness * lengths, limit), limit


def _root_offset(goals: np.ndarray, hips: np.ndarray, weights: np.ndarray, start: np.ndarray, limit: np.ndarray,
                 sigma: float) -> np.ndarray:
    """The body's translation ``(F, 3)`` that brings the goals within reach (module docstring, *Root*).

    Args:
        goals, hips: ``(F, 2, 3)`` ankle goals and hip positions of both legs.
        weights: ``(F, 2)`` how much each leg holds its goal (1 planted, fading to 0 over the blends); a
            leg that holds its goal with weight ``w`` follows a body translation ``δ`` by ``(1 − w) δ``.
        start, limit: ``(F, 2)`` the reach band (:func:`_reach_band`).
        sigma: Gaussian smoothing over frames, in frames.
    """

    def smooth(values: np.ndarray) -> np.ndarray:
        return gaussian_frames(values, sigma, truncate=3.0) if sigma > 0 else values

    def reach(offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        vectors = goals - hips - weights[..., None] * offset[:, None]
        return vectors, np.linalg.norm(vectors, axis=-1)

    # Ease: each leg pulls the body towards its goal by what exceeds the eased reach.
    vectors, distance = reach(np.zeros(goals.shape[::2]))
    excess = weights * (distance - soft_reach(distance, start, limit - start))
    offset = smooth((excess / np.maximum(distance, 1e-300))[..., None] * vectors).sum(axis=1)
    # Cover: where a planted goal is still beyond the limit (two legs pulling apart, smoothing), add the rest.
    planted = weights >= 1.0
    for _ in range(64):
        vectors, distance = reach(offset)
        excess = np.where(planted, np.maximum(distance - limit, 0.0), 0.0)
        if not excess.any():
            break
        offset = offset + smooth(((excess / np.maximum(distance, 1e-300))[..., None] * vectors).sum(axis=1))
    return offset


def plant_feet(
    motion: Motion,
    contacts: Contacts | None = None,
    body: BodyMap | None = None,
    *,
    targets: dict[str, FootTargets] | None = None,
    blend_frames: int | None = None,
    move_root: bool = True,
    reach_margin: float | None = None,
    reach_softness: float | None = None,
    limits: JointLimits | None = None,
    character: Character | None = None,
    pose: WorldPose | None = None,
    signals: FootSignals | None = None,
    chains: Sequence[LimbChain] | None = None,
    settings: PlantSettings | None = None,
) -> PlantResult:
    """Hold the feet at world goals on their planted frames, blending in and out (module docstring).

    Parameters
    ----------
    motion : Motion
        The motion to change, ``F`` frames.
    contacts : Contacts, optional
        Contacts whose plants give the goals (:func:`pin_targets`) of the feet not in ``targets``.
    body : BodyMap, optional
        Its body map, found from the joint names when left out (or taken from ``character``).
    targets : dict, optional
        ``{"left" | "right": FootTargets}``, goals of one's own for either foot (``F`` frames).
    blend_frames : int, optional
        Frames over which corrections fade in and out; default ``settings.blend_seconds``.
    move_root : bool
        Move the body where a goal is out of reach (else the solver meets it as closely as it can).
    reach_margin, reach_softness : float, optional
        Override the settings' fields of these names (fractions of the leg's length).
    limits : JointLimits, optional
        Joint limits for the solver (:class:`segue.feet.ik.JointLimits`).
    character : Character, optional
        The character of ``motion``'s skeleton (its legs and the joint that moves the body), instead of
        ``body``.
    pose : WorldPose, optional
        The forward kinematics of ``motion``, on which the goals and the legs' reach are measured, if already
        computed.
    signals : FootSignals, optional
        The clearances of ``motion``'s contact points (:func:`segue.feet.detection.foot_signals`, computed
        when left out), on which the plants of ``contacts`` hold what slides and release in the air
        (:func:`pin_targets`).
    chains : sequence of LimbChain, optional
        The left and the right leg with their hinge axes and swivel references (:func:`segue.feet.ik.limb_chain`
        from frames where the knees bend: a motion whose knees are straight gives a hinge that points anywhere);
        estimated from ``motion`` when left out.
    settings : PlantSettings, optional
        Blend time, reach margin and softness, straight margin, the leg solver's settings, what a plant holds
        and how it is released (default :class:`segue.feet.settings.PlantSettings`).

    Returns
    -------
    PlantResult
        Only the legs' hip, knee and ankle rotations change, and the body's position where needed; frames
        farther than ``2.5 · blend_frames`` from every planted frame — and, for a foot with a swing clock,
        than ``settings.swing_seconds`` but towards an edge of the clip that near — keep their values.
    """
    expect_contacts(contacts, expect_motion(motion).num_frames)
    character = character_of(motion, character, body)
    settings = with_overrides(PlantSettings, settings, reach_margin=reach_margin, reach_softness=reach_softness)
    blend_frames = _frames(motion.fps, blend_frames, settings.blend_seconds)
    pose = WorldPose.of(motion) if pose is None else pose
    targets = _every_target(motion, contacts, targets, character, pose, signals, settings)
    legs = character.body("planting feet").legs
    ankles = pose.points[:, [leg.end for leg in legs]]
    swing = _frames(motion.fps, None, settings.swing_seconds)
    goals, weights, plant_moves, orientations, solved = _leg_goals(pose, legs, ankles, targets,
                                                                   (blend_frames, swing), character.scene)
    mover = character.mover if move_root else None
    offset = np.zeros((motion.num_frames, 3))
    if mover is not None and solved.any():
        hips = pose.positions[:, [leg.upper for leg in legs]]
        knees = pose.positions[:, [leg.middle for leg in legs]]
        lengths = np.linalg.norm(knees - hips, axis=-1) + np.linalg.norm(ankles - knees, axis=-1)
        sources = np.linalg.norm(ankles - hips, axis=-1)
        start, limit = _reach_band(lengths, sources, weights, plant_moves, settings)
        offset = _root_offset(goals, hips, weights, start, limit, blend_frames / 2.0)
        solved = solved | np.any(offset != 0.0, axis=1)[:, None]
        goals = _follow_body(goals, hips, offset, weights, (start, limit), solved, character.scene)
    if chains is None:
        chains = [limb_chain(motion.skeleton, leg, motion, pose=pose) for leg in legs]
    body_moved = shift_body(motion, mover, offset, pose.rotations) if np.any(offset) else motion
    moved, unreachable = _solve_legs(body_moved, chains, goals, orientations, solved, limits, settings.limb,
                                     pose if body_moved is motion else None)
    return PlantResult(moved, solved, offset, unreachable)


def _every_target(motion: Motion, contacts: Contacts | None, targets: dict[str, FootTargets] | None,
                  character: Character, pose: WorldPose, signals: FootSignals | None,
                  settings: PlantSettings) -> dict[str, FootTargets]:
    """The goals of both feet: the given ``targets``, and those the plants of ``contacts`` pin for the others
    (:func:`pin_targets`, on ``signals`` or the motion's own); checked to name the feet and to cover the
    motion's frames."""
    targets = dict(targets or {})
    missing = [foot for foot in FEET if foot not in targets]
    unknown = [foot for foot in targets if foot not in FEET]
    if unknown:
        raise ValueError(f"foot targets for {', '.join(map(repr, unknown))}: expected 'left' and/or 'right'")
    if missing:
        if contacts is None:
            raise ValueError(f"no contacts or targets for the {' and '.join(missing)} foot")
        if signals is None:
            signals = foot_signals(motion, character=character, pose=pose)
        pinned = _pin(pose, character, contacts, signals, motion.fps,
                      _frames(motion.fps, None, settings.tilt_taper), settings)
        targets.update({foot: pinned[foot] for foot in missing})
    for foot, goal in targets.items():
        if len(goal.planted) != motion.num_frames:
            raise ValueError(
                f"{foot} foot targets cover {len(goal.planted)} frames, the motion has {motion.num_frames}"
            )
    return targets


class _LegGoals(NamedTuple):
    """The goals of both legs on every frame (:func:`_leg_goals`): ankle goals ``(F, 2, 3)``, their weights
    ``(F, 2)`` (1 planted, fading to 0 over the blends), each frame's largest foot move of its plant spread like
    the weights ``(F, 2)``, per leg the wished world orientations of the ankle ``(F, 4)`` (None: an End Site
    ankle, or targets without orientations), and the frames to solve ``(F, 2)`` (a weight, or a goal that
    differs from the source)."""

    goals: np.ndarray
    weights: np.ndarray
    plant_moves: np.ndarray
    orientations: list[np.ndarray | None]
    solved: np.ndarray


def _leg_goals(pose: WorldPose, legs: tuple[Limb, Limb], ankles: np.ndarray, targets: dict[str, FootTargets],
               frames: tuple[int, int], scene: Scene) -> _LegGoals:
    """The goals of both legs on every frame, the planted corrections spread (module docstring, *Blending*,
    *Releases*): over the swings on a foot's clock where its targets have one, over the blend otherwise;
    ``frames``: the blend's and the longest swing's."""
    blend_frames, swing_frames = frames
    count = len(ankles)
    goals = np.zeros((count, 2, 3))
    weights = np.zeros((count, 2))
    plant_moves = np.zeros((count, 2))
    solved = np.zeros((count, 2), dtype=bool)
    orientations: list[np.ndarray | None] = []
    for k, (foot, leg) in enumerate(zip(FEET, legs)):
        goal = targets[foot]
        planted = goal.planted
        oriented = goal.orientations is not None and leg.end < pose.num_joints
        corrections = np.zeros((count, 6 if oriented else 3))
        corrections[planted, :3] = goal.positions[planted] - ankles[planted, k]
        source = pose.rotations[:, leg.end] if oriented else None
        if oriented:
            wished = quat_normalize(goal.orientations[planted])
            corrections[planted, 3:] = quat_to_rotvec(quat_mul(wished, quat_conj(source[planted])))
        if not np.isfinite(corrections).all():
            frame = int(np.flatnonzero(~np.isfinite(corrections).all(axis=1))[0])
            raise ValueError(f"{foot} foot targets: frame {frame} is not finite")
        spread, weights[:, k] = spread_corrections(corrections, planted, blend_frames)
        if goal.clock is not None:
            spread = spread_over_swing(corrections, planted, goal.clock, blend_frames, swing_frames,
                                       ground_projection(scene, corrections.shape[1]))
        solved[:, k] = (weights[:, k] > 0) | np.any(spread != 0.0, axis=1)
        peaks = _plant_peaks(corrections[:, :3], planted)
        plant_moves[:, k] = spread_corrections(peaks, planted, blend_frames)[0][:, 0]
        goals[:, k] = ankles[:, k] + spread[:, :3]
        orientations.append(quat_mul(quat_from_rotvec(spread[:, 3:]), source) if oriented else None)
    return _LegGoals(goals, weights, plant_moves, orientations, solved)


def _follow_body(goals: np.ndarray, hips: np.ndarray, offset: np.ndarray, weights: np.ndarray,
                 band: tuple[np.ndarray, np.ndarray], solved: np.ndarray, scene: Scene) -> np.ndarray:
    """The ankle goals ``(F, 2, 3)`` once the body moves by ``offset (F, 3)`` (module docstring, *Root*).

    Where a leg only partly holds its goal (blending, or off its plants), its foot follows the body's move in
    the ground plane in proportion to ``1 − weight``, on the ``solved (F, 2)`` frames — not its dip, which would
    lower a swinging foot below its captured height; and, not being planted, its goal is eased into reach
    (:func:`soft_reach` over the ``band`` ``(start, limit)``, ``(F, 2)`` each) rather than left to the solver's
    last-resort pull.
    """
    start, limit = band
    follow = scene.horizontal(offset)
    goals = goals + ((1.0 - weights)[..., None] * follow[:, None]) * solved[..., None]
    vectors = goals - hips - offset[:, None]
    distance = np.linalg.norm(vectors, axis=-1)
    eased = soft_reach(distance, start, limit - start)
    blending = solved & (weights < 1.0)
    scale = np.where(blending, eased / np.maximum(distance, 1e-300), 1.0)
    return hips + offset[:, None] + vectors * scale[..., None]


def _plant_peaks(moves: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Per frame ``(F, 1)``: on planted frames the largest length of ``moves (F, 3)`` over the frame's plant (its
    run of planted frames), 0 elsewhere."""
    label, plants = label_runs(planted)
    peaks = np.zeros(plants + 1)
    np.maximum.at(peaks, label, np.linalg.norm(moves, axis=-1))
    peaks[0] = 0.0
    return peaks[label][:, None]


def _solve_legs(motion: Motion, chains: list, goals: np.ndarray, orientations: list[np.ndarray | None],
                solved: np.ndarray, limits: JointLimits | None, settings: LimbSettings,
                pose: WorldPose | None = None) -> tuple[Motion, np.ndarray]:
    """Solve both legs of ``motion`` (of world pose ``pose``, if known) for their goals ``(F, 2, 3)`` on their
    solved frames ``(F, 2)``: the motion and the unreachable frames ``(F, 2)``.

    The solver's own soft limit is off (``softness=0``): goals come here already eased into reach. One leg's
    solve leaves the other leg's joints and the body where they are, so ``motion``'s pose serves both.
    """
    current = motion
    unreachable = np.zeros(solved.shape, dtype=bool)
    for k, chain in enumerate(chains):
        if not solved[:, k].any():
            continue
        result = solve_limb(current, chain, goals[:, k], orientations[k], frames=solved[:, k], limits=limits,
                            softness=0.0, settings=settings, pose=pose)
        current = result.motion
        unreachable[:, k] = result.unreachable
    return current, unreachable


def shift_body(motion: Motion, mover: int | None, offset: np.ndarray, world_rot: np.ndarray) -> Motion:
    """The motion with the body moved by a world translation, on the joint that carries it.

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames.
    mover : int or None
        The joint whose translation moves the body (:attr:`segue.character.Character.mover`); None leaves the
        motion as it is.
    offset : numpy.ndarray, shape (F, 3)
        World translation of every frame, file units.
    world_rot : numpy.ndarray, shape (F, J, 4)
        World rotations of ``motion``'s joints: the offset is added to the mover's local translation, in its
        parent's frame.

    Returns
    -------
    Motion
        The same skeleton and channel layout; only the mover's translations change.
    """
    if mover is None:
        return motion
    parent = motion.skeleton.parents[mover]
    local = offset if parent < 0 else quat_rotate(quat_conj(world_rot[:, parent]), offset)
    translations = motion.translations.copy()
    translations[:, mover] += local
    return motion.with_arrays(translations=translations)

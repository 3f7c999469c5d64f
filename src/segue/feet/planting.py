"""Footskate cleanup (Kovar, Schreiner, Gleicher 2002): pin planted feet, solve the legs with the limb IK.

:func:`plant_feet` is the reusable core — "hold these feet at these world goals on these frames, blend in and
out" — which :func:`cleanup` runs with goals taken from the clip's own contacts, and which transitions and
balance call with goals of their own (:class:`FootTargets`).

Goals of a plant (:func:`pin_targets`)
--------------------------------------
A *plant* of a foot is a run of frames where its heel or its toe touches the ground (:mod:`segue.feet.detection`);
its *flat* span runs from the first to the last frame where both do. The plant holds the foot at one world
pose over the flat span: the ankle at the **median** of its source positions on the flat frames, the foot at
the mean of its source orientations there. The median is the point nearest all of those positions (in the
L1 sense) and shrugs off the slide at either end, so the corrections at the two ends of the plant stay
balanced and the leg changes least; the position at the plant's start would instead put the whole slide into
the end of the plant, where the foot must then catch up. Before and after the flat span (heel strike,
toe-off) the held orientation hands over to the source's own roll with the same fades as below, and the
contacting point stays put: the ankle while the heel is down, the toe — held at ``ankle + orientation · toe
offset`` of the flat pose — while only the toe is. A plant without flat frames keeps the source's orientation
and holds its heel at the median of its heel frames or its toe at the median of its toe frames.

Blending (:func:`spread_corrections`)
-------------------------------------
On planted frames the correction of a foot is the move from the source ankle to its goal (a vector, and a
rotation vector for the orientation). Off the plants it decays to zero over ``L = min(blend_frames + 1, gap)``
frames along the quintic that starts with the correction's value and slope at the plant's end (one-sided
differences inside the plant) and ends at zero with zero slope and curvature — so the foot leaves and
reaches its plant without a jump in position or velocity. Between two plants closer than that the decay
from one and the rise to the next add up; frames farther than ``blend_frames`` from every plant keep their
goals (the source's). The weight of a goal (1 on planted frames) fades with the smootherstep
``S(u) = 6u⁵ − 15u⁴ + 10u³`` over the same frames.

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
that asks nothing changes nothing. A blending foot follows the body in proportion to ``1 − weight``, and its
goal is eased into reach (it is not planted, so it may give). Each leg is then solved on its solved frames
in closed form with :func:`segue.feet.ik.solve_limb` (swivel as in the source; the solver's own soft limit off,
since the goals arrive eased).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..character.bodymap import BodyMap, Limb
from ..character.character import Character, character_of
from ..kinematics.forward import WorldPose
from ..model.contacts import FEET, Contacts, expect_contacts
from ..model.intervals import intervals
from ..model.motion import Motion, expect_motion
from ..model.rotation import (
    quat_conj,
    quat_from_rotvec,
    quat_mean,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_to_rotvec,
)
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
    """

    planted: np.ndarray
    positions: np.ndarray
    orientations: np.ndarray | None = None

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
    return value * (1.0 - u3 * (10.0 - 15.0 * u + 6.0 * u2)) + slope * (u - u3 * (6.0 - 8.0 * u + 3.0 * u2))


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
    count = len(planted)
    frame = np.arange(count)
    previous = np.maximum.accumulate(np.where(planted, frame, -1))
    following = np.minimum.accumulate(np.where(planted, frame, count)[::-1])[::-1]
    has_previous, has_following = previous >= 0, following < count
    gap = np.where(has_previous & has_following, following - previous, np.iinfo(np.intp).max)
    length = np.maximum(np.minimum(blend_frames + 1, gap), 1).astype(float)
    after = np.clip(previous, 0, count - 1)
    before = np.clip(following, 0, count - 1)
    # The slope at each run's ends: one-sided differences inside the run (zero for a one-frame run).
    slope_end = _inner_difference(values, planted)
    slope_start = -_inner_difference(values[::-1], planted[::-1])[::-1]
    u_out = (frame - previous) / length
    u_in = (following - frame) / length
    scale = length[:, None]
    fade_out = quintic_decay(u_out, values[after], slope_end[after] * scale)
    fade_in = quintic_decay(u_in, values[before], -slope_start[before] * scale)
    spread = np.where(has_previous[:, None], fade_out, 0.0) + np.where(has_following[:, None], fade_in, 0.0)
    spread[planted] = values[planted]
    weight_out = np.where(has_previous, smootherstep(1.0 - u_out), 0.0)
    weight_in = np.where(has_following, smootherstep(1.0 - u_in), 0.0)
    return spread, np.where(planted, 1.0, weight_out + weight_in)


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
    settings: PlantSettings | None = None,
) -> dict[str, FootTargets]:
    """The goals of every plant of both feet, from the motion's own foot poses (module docstring).

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames.
    contacts : Contacts
        Its contacts (``F`` frames): each run where a foot's heel or toe touches is a plant.
    body : BodyMap, optional
        Its body map, found from the joint names when left out (or taken from ``character``).
    blend_frames : int, optional
        How fast, in frames, the foot's held orientation hands over to the source's roll around the flat
        frames; default ``settings.blend_seconds``.
    character : Character, optional
        The character of ``motion``'s skeleton (its legs), instead of ``body``.
    pose : WorldPose, optional
        World rotations and points of ``motion``'s frames, if the caller has them.
    settings : PlantSettings, optional
        Its ``blend_seconds`` gives the default ``blend_frames`` (default
        :class:`segue.feet.settings.PlantSettings`).

    Returns
    -------
    dict
        ``{"left": FootTargets, "right": FootTargets}``: world goals of each ankle ``(F, 3)`` (file units) and
        its orientation ``(F, 4)`` (None for an End Site ankle), planted on the contact frames.
    """
    character = character_of(motion, character, body)
    blend_frames = _blend_frames(motion.fps, blend_frames, with_overrides(PlantSettings, settings))
    return _pin(WorldPose.of(motion) if pose is None else pose, character, contacts, blend_frames)


def _pin(pose: WorldPose, character: Character, contacts: Contacts, blend_frames: int) -> dict[str, FootTargets]:
    """:func:`pin_targets` of a pose: the loop runs over feet and plants (a few per second), each step vectorised."""
    if contacts.num_frames != len(pose.points):
        raise ValueError(f"contacts cover {contacts.num_frames} frames, the motion has {len(pose.points)}")
    targets = {}
    for side, (foot, leg) in enumerate(zip(FEET, character.body("planting feet").legs)):
        heel, toe = contacts.foot_points(side).T
        if leg.end >= character.skeleton.num_joints:
            targets[foot] = _held_position(pose.points[:, leg.end], heel | toe)
        else:
            targets[foot] = _held_foot(pose, leg, heel, toe, blend_frames)
    return targets


def _held_position(ankle: np.ndarray, planted: np.ndarray) -> FootTargets:
    """The goals of an End Site ankle ``(F, 3)``: no rotation of its own to prescribe, its position only (the
    median of each plant)."""
    positions = ankle.copy()
    for start, stop in intervals(planted):
        positions[start:stop] = np.median(ankle[start:stop], axis=0)
    return FootTargets(planted, positions)


def _held_foot(pose: WorldPose, leg: Limb, heel: np.ndarray, toe: np.ndarray, blend_frames: int) -> FootTargets:
    """The goals of a foot whose ankle is a joint: held flat at its plant's median pose, rolling on the heel or
    the toe before and after (module docstring). ``heel``, ``toe``: the point's contact frames ``(F,)``."""
    planted = heel | toe
    ankle = pose.points[:, leg.end]
    rotation = pose.rotations[:, leg.end]
    tip = pose.points[:, leg.tip] if leg.tip is not None else ankle
    toe_offset = quat_rotate(quat_conj(rotation), tip - ankle)  # the toe in the ankle's frame
    flat = heel & toe
    held_ankle = np.zeros((len(planted), 3))
    held_toe = np.zeros((len(planted), 3))
    held_turn = np.zeros((len(planted), 3))
    on_ankle = heel.copy()
    for start, stop in intervals(planted):
        span = slice(start, stop)
        inside = flat[span]
        if inside.any():
            first, last = np.flatnonzero(inside)[[0, -1]]
            centre = np.median(ankle[span][inside], axis=0)
            held = quat_mean(rotation[span][inside])
            held_ankle[span] = centre
            held_toe[span] = centre + quat_rotate(held, toe_offset[span][inside].mean(axis=0))
            # The foot is held flat from the first to the last flat frame, the ankle on its spot.
            flat[start + first : start + last + 1] = True
            on_ankle[start + first : start + last + 1] = True
            held_turn[span] = quat_to_rotvec(quat_mul(held, quat_conj(rotation[span])))
        else:
            if heel[span].any():
                held_ankle[span] = np.median(ankle[span][heel[span]], axis=0)
            if (~heel[span]).any():
                held_toe[span] = np.median(tip[span][~heel[span]], axis=0)
    # Around the flat frames the foot's held orientation hands over smoothly to the source's roll.
    turn, _ = spread_corrections(held_turn, flat, blend_frames)
    orientations = quat_mul(quat_from_rotvec(turn), rotation)
    positions = ankle.copy()
    positions[planted & on_ankle] = held_ankle[planted & on_ankle]
    on_toe = planted & ~on_ankle
    positions[on_toe] = held_toe[on_toe] - quat_rotate(orientations[on_toe], toe_offset[on_toe])
    return FootTargets(planted, positions, orientations)


def _blend_frames(fps: float, blend_frames: int | None, settings: PlantSettings) -> int:
    """``blend_frames``, or ``settings.blend_seconds`` at ``fps`` (at least one frame); checked to be >= 0."""
    if blend_frames is None:
        return max(1, int(round(settings.blend_seconds * fps)))
    if blend_frames < 0:
        raise ValueError(f"blend_frames must be >= 0, got {blend_frames}")
    return int(blend_frames)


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

    from scipy.ndimage import gaussian_filter1d

    def smooth(values: np.ndarray) -> np.ndarray:
        return gaussian_filter1d(values, sigma, axis=0, mode="nearest", truncate=3.0) if sigma > 0 else values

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
    settings : PlantSettings, optional
        Blend time, reach margin and softness, straight margin and the leg solver's settings (default
        :class:`segue.feet.settings.PlantSettings`).

    Returns
    -------
    PlantResult
        Only the legs' hip, knee and ankle rotations change, and the body's position where needed; frames
        farther than ``2.5 · blend_frames`` from every planted frame keep their values.
    """
    expect_contacts(contacts, expect_motion(motion).num_frames)
    character = character_of(motion, character, body)
    settings = with_overrides(PlantSettings, settings, reach_margin=reach_margin, reach_softness=reach_softness)
    blend_frames = _blend_frames(motion.fps, blend_frames, settings)
    pose = WorldPose.of(motion) if pose is None else pose
    targets = _every_target(motion, contacts, targets, character, pose, blend_frames)
    legs = character.body("planting feet").legs
    ankles = pose.points[:, [leg.end for leg in legs]]
    goals, weights, plant_moves, orientations = _leg_goals(pose, legs, ankles, targets, blend_frames)
    solved = weights > 0
    mover = character.mover if move_root else None
    offset = np.zeros((motion.num_frames, 3))
    if mover is not None and solved.any():
        hips = pose.positions[:, [leg.upper for leg in legs]]
        knees = pose.positions[:, [leg.middle for leg in legs]]
        lengths = np.linalg.norm(knees - hips, axis=-1) + np.linalg.norm(ankles - knees, axis=-1)
        sources = np.linalg.norm(ankles - hips, axis=-1)
        start, limit = _reach_band(lengths, sources, weights, plant_moves, settings)
        offset = _root_offset(goals, hips, weights, start, limit, blend_frames / 2.0)
        goals = _follow_body(goals, hips, offset, weights, start, limit)
    chains = [limb_chain(motion.skeleton, leg, motion) for leg in legs]
    body_moved = shift_body(motion, mover, offset, pose.rotations) if np.any(offset) else motion
    moved, unreachable = _solve_legs(body_moved, chains, goals, orientations, solved, limits, settings.limb)
    return PlantResult(moved, solved, offset, unreachable)


def _every_target(motion: Motion, contacts: Contacts | None, targets: dict[str, FootTargets] | None,
                  character: Character, pose: WorldPose, blend_frames: int) -> dict[str, FootTargets]:
    """The goals of both feet: the given ``targets``, and those the plants of ``contacts`` pin for the others;
    checked to name the feet and to cover the motion's frames."""
    targets = dict(targets or {})
    missing = [foot for foot in FEET if foot not in targets]
    unknown = [foot for foot in targets if foot not in FEET]
    if unknown:
        raise ValueError(f"foot targets for {', '.join(map(repr, unknown))}: expected 'left' and/or 'right'")
    if missing:
        if contacts is None:
            raise ValueError(f"no contacts or targets for the {' and '.join(missing)} foot")
        pinned = _pin(pose, character, contacts, blend_frames)
        targets.update({foot: pinned[foot] for foot in missing})
    for foot, goal in targets.items():
        if len(goal.planted) != motion.num_frames:
            raise ValueError(
                f"{foot} foot targets cover {len(goal.planted)} frames, the motion has {motion.num_frames}"
            )
    return targets


def _leg_goals(pose: WorldPose, legs: tuple[Limb, Limb], ankles: np.ndarray, targets: dict[str, FootTargets],
               blend_frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray | None]]:
    """The goals of both legs on every frame, the planted corrections spread over the blends (*Blending*).

    Returns the ankle goals ``(F, 2, 3)``, the weights ``(F, 2)`` of the goals (1 planted, fading to 0), each
    frame's largest foot move of its plant spread like the corrections ``(F, 2)``, and per leg the wished world
    orientations of the ankle ``(F, 4)`` (None: an End Site ankle, or targets without orientations).
    """
    count = len(ankles)
    goals = np.zeros((count, 2, 3))
    weights = np.zeros((count, 2))
    plant_moves = np.zeros((count, 2))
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
        peaks = _plant_peaks(corrections[:, :3], planted)
        plant_moves[:, k] = spread_corrections(peaks, planted, blend_frames)[0][:, 0]
        goals[:, k] = ankles[:, k] + spread[:, :3]
        orientations.append(quat_mul(quat_from_rotvec(spread[:, 3:]), source) if oriented else None)
    return goals, weights, plant_moves, orientations


def _follow_body(goals: np.ndarray, hips: np.ndarray, offset: np.ndarray, weights: np.ndarray, start: np.ndarray,
                 limit: np.ndarray) -> np.ndarray:
    """The ankle goals ``(F, 2, 3)`` once the body moves by ``offset (F, 3)`` (module docstring, *Root*).

    Where a leg only partly holds its goal (blending), its foot partly moves with the body, so the solved
    frames join the unsolved ones without a jump; and, not being planted, its goal is eased into reach
    (:func:`soft_reach` over the band ``start``, ``limit`` ``(F, 2)``) rather than left to the solver's
    last-resort pull.
    """
    solved = weights > 0
    goals = goals + ((1.0 - weights)[..., None] * offset[:, None]) * solved[..., None]
    vectors = goals - hips - offset[:, None]
    distance = np.linalg.norm(vectors, axis=-1)
    eased = soft_reach(distance, start, limit - start)
    blending = solved & (weights < 1.0)
    scale = np.where(blending, eased / np.maximum(distance, 1e-300), 1.0)
    return hips + offset[:, None] + vectors * scale[..., None]


def _plant_peaks(moves: np.ndarray, planted: np.ndarray) -> np.ndarray:
    """Per frame ``(F, 1)``: on planted frames the largest length of ``moves (F, 3)`` over the frame's plant (its
    run of planted frames), 0 elsewhere."""
    from scipy.ndimage import label as label_runs

    label, plants = label_runs(planted)
    peaks = np.zeros(plants + 1)
    np.maximum.at(peaks, label, np.linalg.norm(moves, axis=-1))
    peaks[0] = 0.0
    return peaks[label][:, None]


def _solve_legs(motion: Motion, chains: list, goals: np.ndarray, orientations: list[np.ndarray | None],
                solved: np.ndarray, limits: JointLimits | None,
                settings: LimbSettings) -> tuple[Motion, np.ndarray]:
    """Solve both legs of ``motion`` for their goals ``(F, 2, 3)`` on their solved frames ``(F, 2)``: the motion
    and the unreachable frames ``(F, 2)``.

    The solver's own soft limit is off (``softness=0``): goals come here already eased into reach.
    """
    current = motion
    unreachable = np.zeros(solved.shape, dtype=bool)
    for k, chain in enumerate(chains):
        if not solved[:, k].any():
            continue
        result = solve_limb(current, chain, goals[:, k], orientations[k], frames=solved[:, k], limits=limits,
                            softness=0.0, settings=settings)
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

"""Putting the support feet back after balancing: the body kept within the legs' reach, the legs re-solved by the
limb IK, and what is left loose.

The displacement of a balance pass may carry a hip farther from its support foot's place than the leg reaches
(the COM shifted over the stance foot straightens the stance leg). Before the legs are solved, the body is
lowered just enough that every supporting leg's hip lies within ``(1 − reach_margin)`` of the leg's reach of its
goal (or within the source's own distance, where the source's leg is straighter): the knees bend instead of a
foot sliding, and the ground projection of the COM does not move. The drop is spread over ``spread`` seconds on
either side (a maximum filter, then a Gaussian of half that width truncated there, so that no frame gets less
than it needs: a straight leg's knee is hypersensitive near full extension, and a drop that comes and goes
quickly bends it with a jerk) and tapered to zero at the window's held ends by a smootherstep over ``taper``
seconds (the window still joins the rest with C2 continuity). The limb IK then meets every goal exactly
(:func:`segue.feet.ik.solve_limb`).
"""

from __future__ import annotations

import numpy as np

from ..character.bodymap import BodyMap
from ..character.character import Character
from ..feet.ik import limb_chain, limb_reach
from ..feet.planting import BLEND_SECONDS, FootTargets, plant_feet, shift_body, smootherstep
from ..kinematics.forward import WorldPose
from ..kinematics.smoothing import gaussian_frames, running_extreme
from ..model.contacts import FEET, Contacts
from ..model.intervals import widen
from ..model.motion import Motion
from .support import as_contacts


def loose_feet(
    character: Character, before: WorldPose, after: WorldPose, contacts: Contacts, window: slice, foot_exact: float
) -> tuple[tuple[int, str, float], ...]:
    """The supported frames where balancing left a supporting ankle off its place.

    Parameters
    ----------
    character : Character
        The skeleton's character (its legs and body height).
    before, after : WorldPose
        World transforms of the frames before and after balancing.
    contacts : Contacts
        Foot contacts of the frames.
    window : slice
        The frames to look at.
    foot_exact : float
        How far an ankle may be from its place, body heights.

    Returns
    -------
    tuple of (int, str, float)
        ``(frame, side, distance)``: the frame, ``'left'`` or ``'right'`` and the ankle's distance from its place
        in ``before``, body heights, where it is more than ``foot_exact``.
    """
    height = character.scene.height
    moves = _ankle_moves(before.points, after.points, contacts, character.body("support feet"))
    frames = np.arange(len(before.points))[window]
    return tuple(
        (int(frame), side, float(moves[frame, k] / height))
        for k, side in enumerate(FEET)
        for frame in frames[moves[window, k] > foot_exact * height]
    )


def _ankle_moves(before: np.ndarray, after: np.ndarray, contacts: Contacts, body: BodyMap) -> np.ndarray:
    """Per frame and leg (left, right), the move ``(F, 2)`` of the ankle between two point arrays ``(F, P, 3)``
    where that foot supports (0 elsewhere)."""
    supporting = contacts.feet
    return np.stack(
        [
            np.where(supporting[:, side], np.linalg.norm(after[:, leg.end] - before[:, leg.end], axis=-1), 0.0)
            for side, leg in enumerate(body.legs)
        ],
        axis=1,
    )


def sliding_frames(before: np.ndarray, after: np.ndarray, contacts: Contacts, body: BodyMap) -> np.ndarray:
    """How far the supporting ankles moved, per frame.

    Parameters
    ----------
    before, after : ndarray, shape (F, J + E, 3)
        World points (:attr:`segue.kinematics.WorldPose.points`), file units.
    contacts : Contacts
        Foot contacts of the ``F`` frames.
    body : BodyMap
        The legs.

    Returns
    -------
    ndarray, shape (F,)
        The largest move of the ankle of a supporting foot, file units (0 where no foot supports).
    """
    return _ankle_moves(before, after, contacts, body).max(axis=1)


def restore_support_feet(
    source: Motion,
    motion: Motion,
    contacts: Contacts | np.ndarray,
    character: Character,
    start: int,
    stop: int,
    held: tuple[bool, bool] = (True, True),
) -> Motion:
    """``motion`` with each supporting foot's ankle back at its position and orientation in ``source``.

    On the frames of the window ``[start, stop]`` where a foot supports, by the leg IK of
    :func:`segue.feet.planting.plant_feet`, which blends the correction in and out and leaves a leg whose foot
    has not moved as it is. The root does not move: the balance pose put it where it should be. Where a goal
    (planted, or blending in or out) is out of the displaced hip's reach the solver stops the leg straight, a
    jump from the bent leg around it, so the frames within two blend times of those are left to the
    displacement.

    Parameters
    ----------
    source : Motion
        The motion whose feet are the goals.
    motion : Motion
        The motion to correct (same skeleton and frames).
    contacts : Contacts or array_like
        Foot contacts of the frames (or a bool array ``(F, 4)``, :data:`segue.model.contacts.CONTACT_POINTS`
        order).
    character : Character
        The skeleton's character (its legs).
    start, stop : int
        The window, both included.
    held : tuple of bool
        Whether the window's first and last frame are held as they are (the seams of a displacement).

    Returns
    -------
    Motion
        The corrected motion: frames outside the window, and its held ends, are ``source``'s.
    """
    contacts = as_contacts(contacts, motion.num_frames)
    return restore_support_feet_from(source, WorldPose.of(source), motion, contacts, character, start, stop, held)


def restore_support_feet_from(
    source: Motion,
    source_pose: WorldPose,
    motion: Motion,
    contacts: Contacts,
    character: Character,
    start: int,
    stop: int,
    held: tuple[bool, bool],
    reach_margin: float = 0.005,
    spread: float = 0.4,
    taper: float = 0.2,
) -> Motion:
    """:func:`restore_support_feet` with the source's world transforms computed (the balance passes compute
    them once), the body first lowered into the legs' reach (module docstring).

    Parameters
    ----------
    source : Motion
        The motion whose feet are the goals.
    source_pose : WorldPose
        Its world transforms (``rotations (F, J, 4)``, ``points (F, J + E, 3)``).
    motion, contacts, character, start, stop, held
        As for :func:`restore_support_feet` (``contacts`` a :class:`segue.model.contacts.Contacts`).
    reach_margin : float
        The hips are kept within ``1 − reach_margin`` of the legs' reach of their goals.
    spread : float
        Seconds over which the body's drop is spread (:func:`within_reach`) …
    taper : float
        … and over which it is tapered to zero at the held ends.

    Returns
    -------
    Motion
    """
    body = character.body("support feet")
    inside = np.zeros(motion.num_frames, dtype=bool)
    inside[start + held[0] : stop + 1 - held[1]] = True
    width = max(1, int(round(spread * motion.fps)))
    ends = smootherstep(_distance_to_held(motion.num_frames, start, stop, held) / max(1.0, taper * motion.fps))
    blend = max(1, int(round(BLEND_SECONDS * motion.fps)))
    # The feet are held on their supporting frames and blend in and out around them: the hips must reach both.
    held_feet = widen(contacts.feet, blend) & inside[:, None]
    motion = within_reach(source_pose, motion, held_feet, character, reach_margin, width, ends)
    targets = _source_feet(source_pose, contacts, body, inside, motion.skeleton.num_joints)
    result = plant_feet(motion, character=character, targets=targets, move_root=False)
    unreachable = result.unreachable & inside[:, None]  # the frames outside are the source's again below
    if unreachable.any():
        reach = 2 * blend
        away = _away_from(targets, unreachable, reach)
        result = plant_feet(motion, character=character, targets=away, move_root=False)
    rotations, translations = result.motion.rotations.copy(), result.motion.translations.copy()
    outside = ~inside
    rotations[outside] = source.rotations[outside]
    translations[outside] = source.translations[outside]
    return motion.with_arrays(rotations=rotations, translations=translations)


def within_reach(source_pose: WorldPose, motion: Motion, supporting: np.ndarray, character: Character,
                 reach_margin: float, width: int, taper: np.ndarray | None = None) -> Motion:
    """``motion`` with the body lowered where a supporting leg's hip is out of reach of its ankle's place in the
    source (module docstring).

    Parameters
    ----------
    source_pose : WorldPose
        World transforms of the source, whose ankles are the goals.
    motion : Motion
        The motion to lower (same skeleton and frames).
    supporting : numpy.ndarray, shape (F, 2)
        Bool: the frames where the left and the right foot are held.
    character : Character
        The skeleton's character (its legs and the joint that carries the body).
    reach_margin : float
        The hips are kept within ``1 − reach_margin`` of the leg's reach, or of the source's own distance where
        that is larger.
    width : int
        Frames over which the drop is spread on either side.
    taper : numpy.ndarray, shape (F,), optional
        Factors in ``[0, 1]`` the smoothed drop is multiplied by (0 at the held ends of a window).

    Returns
    -------
    Motion
        Only the body's translation changes, downwards, by a smooth drop never less than a frame needs (where
        ``taper`` is 1).
    """
    if character.mover is None or not supporting.any():
        return motion
    pose, up = WorldPose.of(motion), character.scene.up
    drop = np.zeros(motion.num_frames)
    for side, leg in enumerate(character.body("support feet").legs):
        reach = limb_reach(motion, limb_chain(motion.skeleton, leg, motion))
        goal = source_pose.points[:, leg.end]
        source = np.linalg.norm(source_pose.positions[:, leg.upper] - goal, axis=-1)
        allowed = np.maximum((1.0 - reach_margin) * reach, source)
        needed = _drop_into_reach(pose.positions[:, leg.upper] - goal, allowed, up)
        drop = np.maximum(drop, np.where(supporting[:, side], needed, 0.0))
    if not drop.any():
        return motion
    # A maximum filter then a Gaussian truncated at its width: smooth, and nowhere below what a frame needs.
    drop = gaussian_frames(running_extreme(drop, width, largest=True), width / 2.0, truncate=2.0)
    if taper is not None:
        drop = drop * taper
    return shift_body(motion, character.mover, -drop[:, None] * up, pose.rotations)


def _distance_to_held(frames: int, start: int, stop: int, held: tuple[bool, bool]) -> np.ndarray:
    """Frames ``(F,)`` from each frame to the nearer held end of the window ``[start, stop]`` (infinite without
    one; 0 at and beyond a held end)."""
    index = np.arange(frames, dtype=float)
    distance = np.full(frames, np.inf)
    if held[0]:
        distance = np.minimum(distance, np.maximum(index - start, 0.0))
    if held[1]:
        distance = np.minimum(distance, np.maximum(stop - index, 0.0))
    return distance


def _drop_into_reach(hip: np.ndarray, allowed: np.ndarray, up: np.ndarray) -> np.ndarray:
    """How far ``(F,)`` the hips at ``hip (F, 3)`` from their goals must go down for the goals to lie within
    ``allowed (F,)`` of them: the smallest ``δ ≥ 0`` with ``|hip − δ up| ≤ allowed``; 0 where lowering cannot
    bring a goal within reach (farther than ``allowed`` over the ground)."""
    above = hip @ up
    distance2 = np.sum(hip**2, axis=-1)
    room = allowed**2 - (distance2 - above**2)
    drop = np.where(room >= 0.0, np.maximum(above - np.sqrt(np.maximum(room, 0.0)), 0.0), 0.0)
    return np.where(distance2 > allowed**2 * (1.0 + 1e-12), drop, 0.0)


def _source_feet(
    pose: WorldPose, contacts: Contacts, body: BodyMap, inside: np.ndarray, joints: int
) -> dict[str, FootTargets]:
    """Each foot's goals: its ankle's world place and (for an ankle joint) orientation in ``pose``, planted on
    the frames ``inside (F,)`` where it supports."""
    supporting = contacts.feet
    targets = {}
    for side, (foot, leg) in enumerate(zip(FEET, body.legs)):
        orientations = pose.rotations[:, leg.end] if leg.end < joints else None
        targets[foot] = FootTargets(inside & supporting[:, side], pose.points[:, leg.end], orientations)
    return targets


def _away_from(targets: dict[str, FootTargets], unreachable: np.ndarray, reach: int) -> dict[str, FootTargets]:
    """The targets with the planted frames within ``reach`` frames of where the solver met a goal (planted or
    blending) out of reach ``(F, 2)`` released."""
    released = {}
    for side, foot in enumerate(FEET):
        out = widen(unreachable[:, side], reach)
        target = targets[foot]
        released[foot] = FootTargets(target.planted & ~out, target.positions, target.orientations)
    return released

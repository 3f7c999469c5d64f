"""Lifting feet that move fast low over the floor: the new frames' feet leave and meet the ground as captured
feet do, rising before they travel (``docs/transitions.md``, *Support feet*).

A blend drags a foot from one place to the next over the floor, and a support foot let go at the end of its plant
catches up with the body: both move fast a few centimetres above the floor, which is what Guided Motion
Diffusion's skating ratio counts (:mod:`segue.metrics.skating`) and a viewer sees as a skid. A captured foot moves
fast only once it is off the floor (toe-off is vertical first, landing comes down onto a still spot).

:func:`lift_low_feet` finds, per foot, the frames where its toe (the skating ratio's point) moves faster than
:attr:`~segue.feet.settings.LiftSettings.speed` below :attr:`~segue.feet.settings.LiftSettings.height` above its
resting level (:func:`segue.feet.detection.foot_signals`), that speed's moving average over
:attr:`~segue.feet.settings.LiftSettings.average_seconds` too (as the skating ratio reads it), and raises the whole foot there to that height: the
lift needed at each such frame spreads to the frames around it under a smootherstep bump
:attr:`~segue.feet.settings.LiftSettings.rise_seconds` wide on either side (the envelope of the bumps, so the
foot rises quickly before the fast frames and comes down after them with no jump in velocity), and the legs follow
through the limb IK (:func:`segue.feet.planting.plant_feet`, the ankle's world orientation kept, the body left
where it is). Near those frames the foot also rises at least to the height the seams around the liftable
frames ask for (:func:`seam_heights`, capped at the lift's height): a blend's toe leaves and meets the floor more
slowly than its seams say, and that curve joins the seams without a jolt where the lift's own cap (zero at a seam) keeps a
short gap's bump low. A lift changes the clearances it is measured by (a raised slow frame raises the resting
level), so it runs again on its result, up to :attr:`~segue.feet.settings.LiftSettings.passes` times. A leg whose knee the
source bends backwards (more than the solver's backward slack, :class:`~segue.feet.settings.LimbSettings`) is not
lifted on those frames: the knee would turn to the anatomical side there and back where the lift ends.
"""

from __future__ import annotations

import numpy as np
from ..character.character import Character
from ..kinematics.forward import WorldPose
from ..kinematics.smoothing import running_mean
from ..model.intervals import intervals
from ..model.motion import Motion
from .detection import foot_signals
from .ik import limb_chain, limb_flexion
from .planting import FootTargets, plant_feet, smootherstep
from .settings import ContactSettings, LiftSettings, PlantSettings


def lift_envelope(need: np.ndarray, width: int) -> np.ndarray:
    """The smallest smooth lift over every frame's need: the upper envelope of smootherstep bumps.

    Parameters
    ----------
    need : numpy.ndarray, shape (F,)
        The lift each frame needs (≥ 0, any unit).
    width : int
        Frames over which a bump falls from its frame's need to zero on either side (≥ 1).

    Returns
    -------
    numpy.ndarray, shape (F,)
        ``max_g need[g] · S(1 − |f − g| / width)`` at every frame ``f`` (``S`` the smootherstep): at least
        ``need`` everywhere, zero farther than ``width`` frames from every frame that needs a lift.
    """
    # Only the frames within ``width`` of a frame reach it (the bump is zero beyond): O(F · width), not O(F²).
    envelope = np.zeros(len(need))
    for offset in range(-min(width, len(need) - 1), min(width, len(need) - 1) + 1):
        bump = smootherstep(1.0 - abs(offset) / width)
        target = slice(max(0, -offset), len(need) - max(0, offset))
        source = slice(max(0, offset), len(need) - max(0, -offset))
        np.maximum(envelope[target], need[source] * bump, out=envelope[target])
    return envelope


def lift_low_feet(motion: Motion, character: Character, liftable: np.ndarray, settings: LiftSettings,
                  contacts: ContactSettings, planting: PlantSettings, held: np.ndarray | None = None) -> Motion:
    """Raise each foot where it moves fast low over the floor (module docstring).

    Parameters
    ----------
    motion : Motion
        The clip, ``F`` frames.
    character : Character
        Its character (legs with toe points, scene).
    liftable : numpy.ndarray, shape (F, 2)
        Bool, per foot (left, right): the frames that may change; a lift fades to zero within them (it never
        reaches a frame that may not change).
    settings : LiftSettings
        The height, speed and rise time.
    contacts : ContactSettings
        How the clearances and speeds are measured (:func:`segue.feet.detection.foot_signals`).
    planting : PlantSettings
        How the legs are solved.
    held : numpy.ndarray, shape (F, 2), optional
        Bool, per foot: the frames it is held still on (support feet): never lifted, the lift fading to zero next
        to them over :attr:`~segue.feet.settings.LiftSettings.release_seconds`, the leg's rotations kept exactly.

    Returns
    -------
    Motion
        ``motion`` with the legs (hip, knee, ankle rotations) changed on the lifted frames only; ``motion`` itself
        where no foot needs a lift.
    """
    # A knee the source bends backwards would turn to the anatomical side to lift the foot, and back where the
    # lift ends (a pop): such frames keep theirs.
    legs = character.body("lifting feet").legs
    slack = planting.limb.backward_slack
    pose = WorldPose.of(motion)
    liftable = liftable & np.stack([limb_flexion(motion, limb_chain(motion.skeleton, leg, motion, pose=pose), pose)
                                    >= -slack for leg in legs], axis=1)
    held = np.zeros(liftable.shape, dtype=bool) if held is None else np.asarray(held, dtype=bool)
    lifted, raised = motion, np.zeros(liftable.shape)
    for index in range(settings.passes):
        if index:  # each pass measures the one before
            pose = WorldPose.of(lifted)
        goals = _lift_targets(lifted, pose, character, liftable & ~held, held, raised, settings, contacts)
        if goals is None:
            break
        targets, added = goals
        raised += added
        lifted = plant_feet(lifted, targets=targets, blend_frames=1, move_root=False, character=character,
                            settings=planting, pose=pose).motion
    if lifted is motion:
        return motion
    # The solver's blends reach a frame or two beyond the lifted ones: frames that may not change keep theirs.
    fixed = ~liftable.any(axis=1)
    rotations = lifted.rotations.copy()
    rotations[fixed] = motion.rotations[fixed]
    for side, leg in enumerate(legs):  # a held foot's leg stays exactly as it was
        joints = [j for j in (leg.upper, leg.middle, leg.end) if j < motion.skeleton.num_joints]
        rotations[np.ix_(held[:, side], joints)] = motion.rotations[np.ix_(held[:, side], joints)]
    return motion.with_arrays(rotations, motion.translations)


def _lift_targets(motion: Motion, pose: WorldPose, character: Character, liftable: np.ndarray, held: np.ndarray,
                  raised: np.ndarray, settings: LiftSettings,
                  contacts: ContactSettings) -> tuple[dict[str, FootTargets], np.ndarray] | None:
    """The ankle goals of one lifting pass (:func:`lift_low_feet`) on ``motion`` of world pose ``pose`` and the
    lift ``(F, 2)`` they add (H), the feet lifted ``raised`` (H) by the passes before and ``held`` still where
    given; None where no foot needs a lift."""
    signals = foot_signals(motion, character=character, pose=pose, settings=contacts)
    scene = character.scene
    width = max(1, round(settings.rise_seconds * motion.fps))
    seam = max(1.0, settings.seam_seconds * motion.fps)
    release = max(1, round(settings.release_seconds * motion.fps))
    average = 2 * round(0.5 * settings.average_seconds * motion.fps) + 1  # odd: centred
    targets, added = {}, np.zeros(liftable.shape)
    for side, (foot, leg) in enumerate(zip(("left", "right"), character.body("lifting feet").legs)):
        toe = 2 * side + 1  # the toe's column (CONTACT_POINTS): the skating ratio's point
        fast = signals.speed[:, toe] > settings.speed
        fast &= running_mean(signals.speed[:, toe], average) > settings.speed
        need = np.where(fast & liftable[:, side], np.maximum(settings.height - signals.clearance[:, toe], 0.0), 0.0)
        # The lift never reaches a frame that may not change: all passes together are capped by the distance
        # from one, eased in over seam_seconds so that the frames next to a seam join it without a jolt.
        cap = (2.0 * settings.height * smootherstep(_distance_to_fixed(liftable[:, side] | held[:, side]) / seam)
               * smootherstep(_distance_to_fixed(~held[:, side]) / release))
        lift = np.clip(np.minimum(lift_envelope(need, width), cap - raised[:, side]), 0.0, None)
        # Between two seams the foot rises at least as the seams' own heights and vertical speeds say (up to the
        # lift's height), near the fast frames: that curve joins the seams without a jolt, so it needs no cap.
        near_fast = lift_envelope((fast & liftable[:, side]).astype(float), width)
        seam_curve = np.minimum(seam_heights(signals.clearance[:, toe], liftable[:, side]), settings.height)
        release_fade = smootherstep(_distance_to_fixed(~held[:, side]) / release)
        follow = np.where(liftable[:, side] & ~held[:, side],
                          near_fast * release_fade * np.maximum(seam_curve - signals.clearance[:, toe], 0.0), 0.0)
        lift = np.maximum(lift, follow)
        added[:, side] = lift
        positions = pose.points[:, leg.end] + (lift * scene.height)[:, None] * scene.up
        targets[foot] = FootTargets(lift > 0.0, positions, None)
    return (targets, added) if any(goal.planted.any() for goal in targets.values()) else None


def seam_heights(clearance: np.ndarray, liftable: np.ndarray) -> np.ndarray:
    """The heights the seams of each run of liftable frames ask for: the cubic Hermite curve from the clearance
    and its slope at the fixed frame before the run to those at the fixed frame after it.

    Parameters
    ----------
    clearance : numpy.ndarray, shape (F,)
        A point's clearance, any unit.
    liftable : numpy.ndarray, shape (F,)
        Bool: the frames that may change.

    Returns
    -------
    numpy.ndarray, shape (F,)
        The curve on the liftable frames between two fixed frames (slopes one-sided across each seam, on the
        fixed side where it has two frames); the clearance itself elsewhere (a run reaching the clip's edge
        has no curve).
    """
    curve = np.array(clearance, dtype=float)
    count = len(clearance)
    for start, stop in intervals(liftable):
        before, after = start - 1, stop  # the fixed frames around the run
        if before < 0 or after >= count:
            continue
        slope_before = clearance[before] - clearance[before - 1] if before >= 1 and not liftable[before - 1] else 0.0
        slope_after = clearance[after + 1] - clearance[after] if after + 1 < count and not liftable[after + 1] else 0.0
        span = after - before
        t = (np.arange(start, stop) - before) / span
        h00, h10 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t
        h01, h11 = -2 * t**3 + 3 * t**2, t**3 - t**2
        curve[start:stop] = (h00 * clearance[before] + h10 * span * slope_before + h01 * clearance[after]
                             + h11 * span * slope_after)
    return curve


def _distance_to_fixed(liftable: np.ndarray) -> np.ndarray:
    """Frames ``(F,)`` from each frame to the nearest one that may not change (0 there; the clip's length where
    every frame may)."""
    frames = np.arange(len(liftable))
    if liftable.all():
        return np.full(len(liftable), float(len(liftable)))
    # The nearest fixed frame before and after each frame, by running extremes (linear in the frames).
    before = np.maximum.accumulate(np.where(~liftable, frames, -len(liftable) - 1))
    after = np.minimum.accumulate(np.where(~liftable, frames, 3 * len(liftable) + 1)[::-1])[::-1]
    return np.minimum(frames - before, after - frames).astype(float)

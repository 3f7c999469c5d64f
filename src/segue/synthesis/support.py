"""Support feet (the paper's spacetime constraints): planning the plants and steps of a gap's new frames and
holding them by the limb IK (``docs/transitions.md``, *Support feet*).

A gap's frames ``A..B`` (seams included) are a :class:`segue.synthesis.window.GapWindow`. Support the user gives
(:func:`parse_support`, :func:`support_masks`) is held as given (:func:`hold_given_support`). Where the body
travels over a blend, footsteps are planned and held (:func:`hold_planned_steps`, :mod:`segue.synthesis.steps`).
Elsewhere, support detected from the sources goes through pure steps (:func:`hold_detected_support`):

1. :func:`plan_detected_support`: the plants (the sources' contacts carried through the blend and those the
   new frames rest on), none within a blend of a seam where the source's foot moves; a plant over the whole gap
   with the foot apart at the seams crosses it (a glide or a quick step) or splits; one reaching a seam is cut
   where the foot drifts from the seam's pose.
2. :func:`detected_targets`: the plants pinned (at the seams' own poses where they reach a seam), the whole-gap
   crossings, the swings the blend slides over the floor made steps, and the frames out of the leg's reach let
   go.
3. :func:`solve_support`: the legs solved by :func:`segue.feet.planting.plant_feet`, a body shift the solver
   needs tapered to zero at the seams.
4. :func:`split_missed_plants`: a plant the body walks away from splits into two with a step between; back to 2.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ..character.bodymap import Limb
from ..character.character import Character
from ..character.scene import CM_PER_BODY_HEIGHT, Scene
from ..feet.detection import detect_contacts, foot_signals
from ..feet.planting import (
    FootTargets,
    PlantResult,
    pin_targets,
    plant_feet,
    shift_body,
    smootherstep,
    swing_clock,
)
from ..feet.lifting import lift_low_feet
from ..feet.settings import ContactSettings, LiftSettings
from ..kinematics.forward import WorldPose
from ..model.contacts import FEET, Contacts
from ..model.intervals import intervals
from ..model.motion import Motion
from ..model.rotation import quat_slerp
from .carried import CarriedContacts
from .settings import Settings, SupportSettings
from .steps import plan_gap_steps
from .window import GapWindow


def parse_support(support: str | Mapping[str, Sequence[tuple[int, int]]]) -> dict[str, list[tuple[int, int]]]:
    """Support intervals as the user writes them, checked and converted to :mod:`segue.model.intervals` form.

    Parameters
    ----------
    support : str or mapping
        ``"left:0-12,right:8-30"`` or ``{"left": [(0, 12)], "right": [(8, 30)]}``: per foot, the first and
        the last frame of each interval, both included (``left:5`` is one frame; a foot may appear several
        times).

    Returns
    -------
    dict of str to list of (int, int)
        Per foot, intervals ``(start, stop)`` with ``stop`` excluded.
    """
    if isinstance(support, str):
        support = _parse_support_text(support)
    parsed: dict[str, list[tuple[int, int]]] = {}
    for foot, spans in support.items():
        if foot not in FEET:
            raise ValueError(f"support for {foot!r}: expected 'left' or 'right'")
        for span in spans:
            first, last = (int(v) for v in span)
            if first > last:
                raise ValueError(f"support {foot}:{first}-{last}: the interval ends before it starts")
            parsed.setdefault(foot, []).append((first, last + 1))
    return parsed


def _parse_support_text(text: str) -> dict[str, list[tuple[int, int]]]:
    """``left:0-12,right:8-30`` as ``{"left": [(0, 12)], ...}`` (first and last frames, inclusive)."""
    support: dict[str, list[tuple[int, int]]] = {}
    for item in filter(None, (piece.strip() for piece in text.split(","))):
        foot, _, frames = item.partition(":")
        foot = foot.strip().lower()
        if foot not in FEET or not frames:
            raise ValueError(f"support {item!r}: expected left:A-B or right:A-B (frames of the transition)")
        first, _, last = frames.partition("-")
        try:
            span = (int(first), int(last) if last.strip() else int(first))
        except ValueError:
            raise ValueError(f"support {item!r}: expected whole frame numbers, as in left:0-12") from None
        support.setdefault(foot, []).append(span)
    if not support:
        raise ValueError(f"support {text!r}: no intervals (expected e.g. left:0-12,right:8-30)")
    return support


def support_masks(support: Mapping[str, Sequence[tuple[int, int]]], first: int, count: int, where: str) -> Contacts:
    """The frames ``first .. first + count - 1`` on which the support feet stand, heel and toe alike.

    Parameters
    ----------
    support : mapping of str to list of (int, int)
        Per foot, intervals ``(start, stop)`` (``stop`` excluded, :func:`parse_support`).
    first, count : int
        The frames covered.
    where : str
        What those frames are, for the error raised where an interval lies outside them.

    Returns
    -------
    Contacts
        ``count`` frames; a foot without intervals has none.
    """
    feet = np.zeros((count, len(FEET)), dtype=bool)
    for side, foot in enumerate(FEET):
        for start, stop in support.get(foot, ()):
            if start < first or stop > first + count:
                raise ValueError(f"support {foot}:{start}-{stop - 1} is out of range: {where}")
            feet[start - first : stop - first, side] = True
    return Contacts.from_feet(feet)


@dataclass(frozen=True, eq=False)
class SupportPlan:
    """The detected support of a gap.

    Attributes
    ----------
    plants : ndarray of bool, shape (N, 2)
        Per foot (left, right), the frames of ``A..B`` it is planted on.
    crossings : tuple of (str or None)
        Per foot, how its one plant over the whole gap goes from seam pose to seam pose: ``"glide"`` or
        ``"step"`` (:func:`seam_to_seam_path`); None where it has no such plant.
    """

    plants: np.ndarray
    crossings: tuple[str | None, str | None]


def hold_gap_support(motion: Motion, start: int, end: int, support: Contacts | None, character: Character, *,
                     context: tuple[int, int], carried: CarriedContacts | None, settings: Settings,
                     steps: bool) -> tuple[Motion, Contacts]:
    """Hold the support feet still on the new frames strictly between seams ``start`` and ``end``.

    Parameters
    ----------
    motion : Motion
        The motion with the gap filled (its method's frames).
    start, end : int
        The seams ``A`` and ``B``.
    support : Contacts or None
        Given support over frames ``start..end`` (:func:`support_masks`), held as given
        (:func:`hold_given_support`); None plans it: footsteps where ``steps`` asks for them and the body travels
        (:func:`hold_planned_steps`), else from the sources (:func:`hold_detected_support`).
    character : Character
        The motion's character (with a body map: legs).
    context : tuple of int
        Frames ``(lo, hi)`` of ``motion`` (inclusive) around the gap on which contacts are detected where the
        sources do not know them (they hold the new frames).
    carried : CarriedContacts or None
        The sources' contacts carried through the blend (:mod:`segue.synthesis.carried`); None: nothing known,
        detection decides.
    settings : Settings
        ``support`` (how the support is planned), ``steps`` (the footsteps), ``contacts`` (detection) and
        ``planting`` (the legs).
    steps : bool
        Plan footsteps where the body travels (:func:`segue.synthesis.steps.plan_gap_steps`); False where the
        new frames are real motion (a matched segment's, whose own contacts are held) or where asked.

    Returns
    -------
    motion : Motion
        ``motion`` with only the frames strictly inside the gap changed.
    held : Contacts
        Over frames ``start..end``: the frames each foot is held still on (without the steps), heel and toe
        alike.
    """
    gap = GapWindow.of(motion, start, end, character, settings, context)
    stepped = hold_planned_steps(motion, gap, context, settings) if support is None and steps else None
    if support is not None:
        result, held = hold_given_support(gap, support.feet)
    elif stepped is not None:
        result, held = stepped
    else:
        carried = carried if carried is not None else CarriedContacts.nothing_known(gap.count)
        plan = plan_detected_support(motion, gap, context, carried, settings.support, settings.contacts)
        result, held = hold_detected_support(gap, plan, settings.support)
    return gap.spliced(motion, result.motion), Contacts.from_feet(held)


def lift_gap_feet(motion: Motion, start: int, end: int, character: Character, contacts: Contacts,
                  settings: Settings, lift: LiftSettings, in_place: bool = False) -> Motion:
    """Lift the feet of the new frames strictly between seams ``start`` and ``end`` where they still move fast low
    over the floor once the support feet are held and the body balanced (:func:`segue.feet.lifting.lift_low_feet`),
    measured on the gap and :attr:`~segue.feet.settings.LiftSettings.context_seconds` of the clip on either side,
    so that a foot's resting level, its speed at a seam and the legs' hinge axes are the clip's there.

    Parameters
    ----------
    motion : Motion
        The motion with the gap filled and its support feet held.
    start, end : int
        The seams ``A`` and ``B``.
    character : Character
        The motion's character.
    contacts : Contacts
        The motion's contacts with its support feet held (:func:`support_contacts`): a foot in contact is never
        lifted.
    settings : Settings
        ``contacts`` (the clearances) and ``planting`` (the legs).
    lift : LiftSettings
        How (``settings.support.lift`` in in-betweening, ``settings.support.transition_lift`` in transitions).
    in_place : bool
        Write the lifted frames into ``motion``'s rotations (a motion the caller owns) instead of a copy.

    Returns
    -------
    Motion
        ``motion`` with only the frames strictly inside the gap changed, the feet in contact exactly where they were.
    """
    reach = round(lift.context_seconds * motion.fps)
    first, stop = max(0, start - reach), min(motion.num_frames, end + reach + 1)
    frame = np.arange(first, stop)
    liftable = np.repeat(((frame > start) & (frame < end))[:, None], len(FEET), axis=1)
    part = motion[first:stop]
    lifted = lift_low_feet(part, character, liftable, lift, settings.contacts, settings.planting,
                           held=contacts.feet[first:stop])
    if lifted is part:
        return motion
    rotations = motion.rotations if in_place else motion.rotations.copy()
    rotations[first:stop] = lifted.rotations
    return motion.with_arrays(rotations, motion.translations)


def hold_planned_steps(motion: Motion, gap: GapWindow, context: tuple[int, int],
                       settings: Settings) -> tuple[PlantResult, np.ndarray] | None:
    """Plan the footsteps of a gap (:func:`segue.synthesis.steps.plan_gap_steps`) and hold them: the body moved by
    their pelvis's bob, the legs solved for their goals (:func:`solve_support`); None where the planner declines
    or the legs would move the body farther than :attr:`~segue.synthesis.settings.StepSettings.body_shift` to
    reach the planned feet (the body would sink or lurch).

    Parameters
    ----------
    motion : Motion
        The motion with the gap filled (its method's frames).
    gap : GapWindow
        The gap.
    context : tuple of int
        The known frames ``(lo, hi)`` around the gap (inclusive) the planner reads the seams' gait on.
    settings : Settings
        ``steps``, ``contacts`` (detection on the known frames) and ``planting`` (the legs).

    Returns
    -------
    result : PlantResult
        The legs solved (frames of the window).
    held : ndarray of bool, shape (N, 2)
        The frames each foot rests on.
    """
    steps = plan_gap_steps(motion, gap, context, settings.steps, settings.contacts)
    if steps is None:
        return None
    # The planned swings are lifted paths already, and a foot is let go only next to a seam: no swing clock.
    moved = replace(gap.shifted(steps.body_offset), contacts=None)
    result = solve_support(moved, steps.targets)
    pelvis = gap.body.pelvis
    shift = np.linalg.norm(WorldPose.of(result.motion).positions[:, pelvis] - moved.pose.positions[:, pelvis], axis=-1)
    return None if shift.max() > settings.steps.body_shift * gap.scene.height else (result, steps.contacts)


def hold_given_support(gap: GapWindow, plants: np.ndarray) -> tuple[PlantResult, np.ndarray]:
    """Hold the support the user gave: each interval pinned (at the seam's own pose where it touches a seam,
    else at the median of its poses, :func:`pinned_targets`), the legs solved once (:func:`solve_support`); a
    warning names the frames where a foot stays out of the leg's reach.

    Parameters
    ----------
    gap : GapWindow
        The gap.
    plants : ndarray of bool, shape (N, 2)
        Per foot (left, right), the frames of ``A..B`` it supports on.

    Returns
    -------
    result : PlantResult
        The legs solved (frames of the window).
    held : ndarray of bool, shape (N, 2)
        The frames held still.
    """
    for side, (foot, leg) in enumerate(zip(FEET, gap.legs)):
        apart = np.linalg.norm(gap.pose.points[0, leg.end] - gap.pose.points[-1, leg.end]) / gap.scene.height
        if plants[:, side].all() and apart > 1e-6:
            raise ValueError(f"the {foot} foot cannot stay still over the whole transition: it stands "
                             f"{apart * CM_PER_BODY_HEIGHT:.1f} cm (for a 1.7 m person) apart at the two seams")
    targets = pinned_targets(gap, plants, (None, None))
    result = solve_support(gap, targets)
    # Frames blending in or out of a given plant may be out of reach; the plant's own frames are what was asked.
    out_of_reach = result.unreachable & plants
    if out_of_reach[1:-1].any():
        frames = np.flatnonzero(out_of_reach[1:-1].any(axis=1)) + gap.start + 1
        # stacklevel: the caller of transition or inbetween_result.
        warnings.warn(f"a support foot is out of the leg's reach on {len(frames)} frame(s) from {frames[0]}: "
                      "held as closely as the leg allows", stacklevel=5)
    return result, plants & np.stack([targets[foot].planted for foot in FEET], axis=1)


def hold_detected_support(gap: GapWindow, plan: SupportPlan,
                          settings: SupportSettings) -> tuple[PlantResult, np.ndarray]:
    """Hold the detected support: targets (:func:`detected_targets`), solve (:func:`solve_support`), and split
    the plants the body walks away from (:func:`split_missed_plants`: its pose beyond the leg's reach at some
    frame, or met only as closely as the solver's soft reach allows), up to
    :attr:`SupportSettings.max_plant_splits` times, each part pinned where the foot is over its own frames; a
    plant too short to split lets go where its pose is out of reach.

    Parameters
    ----------
    gap : GapWindow
        The gap.
    plan : SupportPlan
        Its detected support (:func:`plan_detected_support`).
    settings : SupportSettings
        How plants are held, stepped and split.

    Returns
    -------
    result : PlantResult
        The legs solved (frames of the window).
    held : ndarray of bool, shape (N, 2)
        The planted frames each foot is held still on, without the steps.
    """
    plants = plan.plants
    for attempt in range(settings.max_plant_splits + 1):
        targets, far, stepping = detected_targets(gap, SupportPlan(plants, plan.crossings), settings)
        result = solve_support(gap, targets)
        if attempt == settings.max_plant_splits:
            break
        plants, split = split_missed_plants(plants, plan.crossings, far | result.unreachable, gap.blend_frames)
        if not split:
            break
    planted = np.stack([targets[foot].planted for foot in FEET], axis=1)
    return result, plants & planted & ~stepping


def plan_detected_support(motion: Motion, gap: GapWindow, context: tuple[int, int], carried: CarriedContacts,
                          settings: SupportSettings, contacts: ContactSettings) -> SupportPlan:
    """The plants of a gap from the sources' contacts, adjusted so that a plant never fights the sources.

    A foot is planted where the ``carried`` contacts say so (the share they leave unknown detected on the
    ``context`` frames of ``motion``), and wherever the new frames rest it on the ground (the blend of a
    standing and a walking clip shuffles its feet over the floor, and a shuffle held becomes steps); no frame
    within a blend of a seam where the source's foot moves (faster than :attr:`SupportSettings.seam_rest_speed`,
    a toe-off right at the seam) is planted, so the foot rejoins the source at the source's speed. A plant over
    the whole gap with the seams' feet apart glides from one seam pose to the other if that is slower than
    :attr:`SupportSettings.glide_speed`, else splits in the middle (a step), or, where the gap is too short for
    two plants and a step with their blends, takes a quick step (:func:`seam_to_seam_path`); one reaching a
    seam is cut where the foot drifts farther than :attr:`SupportSettings.plant_drift` from the seam's pose.

    Parameters
    ----------
    motion : Motion
        The whole motion with the gap filled.
    gap : GapWindow
        The gap.
    context : tuple of int
        Frames ``(lo, hi)`` of ``motion`` (inclusive) contacts are detected on.
    carried : CarriedContacts
        The sources' contacts carried into the gap.
    settings : SupportSettings
        The rules' thresholds.
    contacts : ContactSettings
        How contacts are detected.

    Returns
    -------
    SupportPlan
    """
    plants = _sources_plants(motion, gap, context, carried, settings, contacts)
    crossings: list[str | None] = [None, None]
    points, scene, count = gap.pose.points, gap.scene, gap.count
    for side, leg in enumerate(gap.legs):
        if plants[:, side].all():
            apart = np.linalg.norm(points[0, leg.end] - points[-1, leg.end]) / scene.height
            room = count - 2 >= 3 * gap.blend_frames  # a plant, a step and a plant
            fast = apart * gap.motion.fps / (count - 1) > settings.glide_speed
            if room and fast:
                plants[:, side] = _split_at_middle(plants[:, side], gap.blend_frames)
            else:
                crossings[side] = "step" if fast else "glide"
        if crossings[side] is None:
            drift = [np.linalg.norm(scene.horizontal(points[:, leg.end] - points[k, leg.end]), axis=-1) / scene.height
                     for k in (0, count - 1)]
            plants[:, side] = _split_drifting(plants[:, side], drift, gap.blend_frames, settings.plant_drift)
    return SupportPlan(plants, (crossings[0], crossings[1]))


def _sources_plants(motion: Motion, gap: GapWindow, context: tuple[int, int], carried: CarriedContacts,
                    settings: SupportSettings, contacts: ContactSettings) -> np.ndarray:
    """Foot contacts ``(N, 2)`` over the gap's frames from the ``carried`` contacts (the share they leave
    unknown detected on frames ``context`` of ``motion``), joined by those detected on the new frames
    themselves; none within a blend of a seam where the source's foot moves."""
    (lo, hi), start, end = context, gap.start, gap.start + gap.count - 1
    found = detect_contacts(motion[lo : hi + 1], character=gap.character, settings=contacts)
    detected = found.feet[start - lo : end - lo + 1]
    plants = carried.feet(detected, motion.fps, settings.contact_evidence, contacts) | detected
    speeds = _seam_foot_speeds(motion[[max(lo, start - 1), start, end, min(hi, end + 1)]], gap.legs, gap.scene)
    for side in range(len(FEET)):
        if plants[0, side] and speeds[side, 0] > settings.seam_rest_speed:
            plants[: gap.blend_frames + 1, side] = False
        if plants[-1, side] and speeds[side, 1] > settings.seam_rest_speed:
            plants[-(gap.blend_frames + 1) :, side] = False
    return plants


def _seam_foot_speeds(frames: Motion, legs: Sequence[Limb], scene: Scene) -> np.ndarray:
    """Ankle ground speeds ``(2, 2)`` (body heights / s) of the source, per foot (left, right) at the two seams,
    from four frames: the one before seam A (or A itself), A, B and the one after B (or B itself)."""
    positions = WorldPose.of(frames).points
    speeds = np.zeros((len(legs), 2))
    for side, leg in enumerate(legs):
        ground = scene.ground(positions[:, leg.end])
        speeds[side] = np.linalg.norm(ground[[1, 3]] - ground[[0, 2]], axis=-1) * frames.fps / scene.height
    return speeds


def _split_drifting(mask: np.ndarray, drift: Sequence[np.ndarray], handover: int, limit: float) -> np.ndarray:
    """``mask (N,)`` with a plant reaching a seam cut where the foot of the new frames has drifted farther than
    ``limit`` from its seam pose (``drift``: the distances ``(N,)`` from the pose at the first and at the last
    frame, body heights), ``handover`` frames cleared there: the part beyond becomes a plant of its own (a step
    between them) rather than be dragged to the seam's pose."""
    cut = mask.copy()
    for first, stop in intervals(mask):
        for touching, away, distance in ((first == 0, 1, drift[0]), (stop == len(mask), -1, drift[1])):
            if not touching:
                continue
            frames = np.arange(first, stop)[::away]
            beyond = frames[distance[frames] > limit]
            if len(beyond):
                edge = int(beyond[0])
                lo, hi = (edge, edge + handover) if away > 0 else (edge - handover + 1, edge + 1)
                cut[max(first, lo) : min(stop, hi)] = False
    return cut


def _split_at_middle(mask: np.ndarray, handover: int) -> np.ndarray:
    """``mask`` (True at both ends) with ``handover`` frames around its middle cleared, leaving both ends."""
    count = len(mask)
    lo = max(1, count // 2 - handover // 2)
    cleared = mask.copy()
    cleared[lo : min(count - 1, lo + max(handover, 1))] = False
    return cleared


def split_missed_plants(plants: np.ndarray, crossings: tuple[str | None, str | None], missed: np.ndarray,
                        blend_frames: int) -> tuple[np.ndarray, bool]:
    """Each plant (but a whole-gap crossing) that misses its pose on some frame and lasts at least three blends,
    split in the middle (:func:`_split_at_middle`).

    Parameters
    ----------
    plants : ndarray of bool, shape (N, 2)
        The plants per foot.
    crossings : tuple of (str or None)
        Per foot, its whole-gap crossing (never split).
    missed : ndarray of bool, shape (N, 2)
        Frames where a foot's pose is out of reach or met only as closely as the solver allows.
    blend_frames : int
        The blend: a plant splits only if it lasts three, and the split clears one.

    Returns
    -------
    plants : ndarray of bool, shape (N, 2)
        A new array.
    split : bool
        Whether any plant was split.
    """
    plants = plants.copy()
    split = False
    for side in range(len(FEET)):
        for first, stop in intervals(plants[:, side]):
            if crossings[side] is None and missed[first:stop, side].any() and stop - first >= 3 * blend_frames:
                plants[first:stop, side] = _split_at_middle(plants[first:stop, side], blend_frames)
                split = True
    return plants, split


def step_path(count: int, first: int, steps: int, settings: SupportSettings) -> tuple[np.ndarray, np.ndarray]:
    """How a foot steps over frames ``first .. first + steps`` of ``count``.

    Of the step's phase ``u`` (0 → 1), the foot first only rises (``u <`` :attr:`SupportSettings.step_hold`),
    then moves on with a smootherstep while in the air, and only lowers at the end, as a captured foot lifts
    off and touches down; the lift rises over :attr:`SupportSettings.step_rise` of the phase and falls back the
    same way. Both are smootherstep pieces: no jump in velocity or acceleration anywhere.

    Parameters
    ----------
    count, first, steps : int
        Frames in all, the frame the step starts on and its length in frames.
    settings : SupportSettings
        ``step_hold`` and ``step_rise``.

    Returns
    -------
    progress : ndarray, shape (N,)
        Along the ground: 0 before the step, 1 after.
    lift : ndarray, shape (N,)
        0 on the ground, 1 at the step's height.
    """
    phase = np.clip((np.arange(count, dtype=float) - first) / steps, 0.0, 1.0)
    progress = smootherstep((phase - settings.step_hold) / (1.0 - 2.0 * settings.step_hold))
    lift = np.minimum(smootherstep(phase / settings.step_rise), smootherstep((1.0 - phase) / settings.step_rise))
    return progress, lift


def stepped_positions(start: np.ndarray, end: np.ndarray, progress: np.ndarray, lift: np.ndarray, scene: Scene,
                      settings: SupportSettings) -> np.ndarray:
    """Ankle positions along a step (:func:`step_path`).

    Parameters
    ----------
    start, end : ndarray, shape (3,)
        The ankle's world positions before and after the step (file units).
    progress, lift : ndarray, shape (N,)
        From :func:`step_path` (or :func:`seam_to_seam_path`).
    scene : Scene
        Up axis and body height.
    settings : SupportSettings
        The step's height: ``step_lift`` of the horizontal distance, at most ``step_lift_max`` body heights.

    Returns
    -------
    ndarray, shape (N, 3)
        World positions, file units.
    """
    distance = np.linalg.norm(scene.horizontal(end - start))
    height = min(settings.step_lift * distance, settings.step_lift_max * scene.height)
    return (1.0 - progress[:, None]) * start + progress[:, None] * end + (height * lift)[:, None] * scene.up


def seam_to_seam_path(count: int, fps: float, step: bool, settings: SupportSettings,
                      first_away: np.ndarray | None = None,
                      last_away: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """How a foot planted over a whole gap goes from the first seam's pose to the last's.

    A glide (``step=False``) progresses uniformly on the ground. A quick step holds the first seam's pose,
    steps over :attr:`SupportSettings.step_s` (at least two frames) in the middle of the gap (:func:`step_path`),
    and holds the last seam's pose: the foot leaves the ground and lands rather than slide, as a captured foot
    does between two places. Where a seam's pose is out of the leg's reach, the step leaves before the first
    such frame or lands after the last one.

    Parameters
    ----------
    count : int
        Frames of the gap, seams included.
    fps : float
        Frame rate.
    step : bool
        A quick step (else a glide).
    settings : SupportSettings
        ``step_s`` and the step's shape.
    first_away, last_away : ndarray of bool, shape (N,), optional
        The frames where the first and the last seam's pose is out of reach (their seam frames are ignored).

    Returns
    -------
    progress, lift : ndarray, shape (N,)
        As :func:`step_path` gives them.
    """
    if not step:
        return np.arange(count) / (count - 1), np.zeros(count)
    steps = int(np.clip(round(settings.step_s * fps), 2, count - 1))
    first, end = (count - steps) // 2, (count - steps) // 2 + steps
    if first_away is not None and first_away[1:-1].any():
        first = min(first, int(np.flatnonzero(first_away[1:-1])[0]))
    if last_away is not None and last_away[1:-1].any():
        end = max(end, int(np.flatnonzero(last_away[1:-1])[-1]) + 2)
    return step_path(count, first, end - first, settings)


class _Path(NamedTuple):
    """A foot's way from one seam's pose to the other's: progress ``(N,)`` (0 → 1) and ankle positions ``(N, 3)``."""

    progress: np.ndarray
    positions: np.ndarray


def crossing_paths(gap: GapWindow, plan: SupportPlan, settings: SupportSettings) -> tuple[_Path | None, _Path | None]:
    """Per foot, the path of its whole-gap crossing (:func:`seam_to_seam_path`), None where it has none.

    A step leaves before and lands after the frames where the seam poses are out of reach
    (:attr:`GapWindow.reach`, :attr:`GapWindow.arriving` more for the last seam's).

    Parameters
    ----------
    gap : GapWindow
        The gap.
    plan : SupportPlan
        Its crossings.
    settings : SupportSettings
        The step's shape.

    Returns
    -------
    tuple of (_Path or None)
        Per foot (left, right): progress ``(N,)`` and ankle positions ``(N, 3)``.
    """
    paths = []
    for side, (leg, crossing) in enumerate(zip(gap.legs, plan.crossings)):
        if crossing is None:
            paths.append(None)
            continue
        hip = gap.pose.positions[:, leg.upper]
        first, last = gap.pose.points[0, leg.end], gap.pose.points[gap.count - 1, leg.end]
        progress, lift = seam_to_seam_path(gap.count, gap.motion.fps, crossing == "step", settings,
                                           _out_of_reach(first, hip, gap.reach[:, side]),
                                           _out_of_reach(last, hip, gap.reach[:, side] + gap.arriving))
        paths.append(_Path(progress, stepped_positions(first, last, progress, lift, gap.scene, settings)))
    return paths[0], paths[1]


def pinned_targets(gap: GapWindow, plants: np.ndarray,
                   paths: tuple[_Path | None, _Path | None]) -> dict[str, FootTargets]:
    """The goals of the plants: each pins the ankle (position and world orientation) at one pose — the seam's
    own where it touches a seam, so that the foot leaves or joins the source without a jump, else the median of
    its positions and the mean of its orientations (:func:`segue.feet.planting.pin_targets`); a foot with a
    whole-gap crossing follows its path (``paths``, :func:`crossing_paths`); the seams hold their own poses.

    Parameters
    ----------
    gap : GapWindow
        The gap.
    plants : ndarray of bool, shape (N, 2)
        Per foot (left, right), its planted frames.
    paths : tuple of (_Path or None)
        Per foot, its crossing's path.

    Returns
    -------
    dict of str to FootTargets
        Per foot, planted on its plants and at both seams.
    """
    targets = pin_targets(gap.motion, Contacts.from_feet(plants), blend_frames=gap.blend_frames,
                          character=gap.character, pose=gap.pose)
    count, points, world_rot = gap.count, gap.pose.points, gap.pose.rotations
    for side, (foot, leg) in enumerate(zip(FEET, gap.legs)):
        goal = targets[foot]
        positions = goal.positions.copy()
        orientations = None if goal.orientations is None else goal.orientations.copy()
        seam_poses = [(points[k, leg.end], None if orientations is None else world_rot[k, leg.end])
                      for k in (0, count - 1)]
        for first, stop in intervals(plants[:, side]):
            if first == 0 or stop == count:  # a plant reaching a seam is pinned at the seam's pose
                seam_pose = seam_poses[0 if first == 0 else 1]
                positions[first:stop] = seam_pose[0]
                if orientations is not None:
                    orientations[first:stop] = seam_pose[1]
        if paths[side] is not None:  # the one plant over the whole gap goes from seam pose to seam pose
            positions[:] = paths[side].positions
            if orientations is not None:
                orientations[:] = quat_slerp(seam_poses[0][1], seam_poses[1][1], paths[side].progress)
        planted = plants[:, side].copy()
        for k, seam in enumerate((0, count - 1)):  # the seams hold their own poses
            planted[seam] = True
            positions[seam] = seam_poses[k][0]
            if orientations is not None:
                orientations[seam] = seam_poses[k][1]
        targets[foot] = FootTargets(planted, positions, orientations)
    return targets


def detected_targets(gap: GapWindow, plan: SupportPlan,
                     settings: SupportSettings) -> tuple[dict[str, FootTargets], np.ndarray, np.ndarray]:
    """The goals of a detected support plan: the plants pinned and the crossings made
    (:func:`pinned_targets`), the swings the blend slides over the floor made steps (:func:`_step_over_slides`),
    the frames where a plant's pose lies beyond the leg's reach (:attr:`GapWindow.reach`, and
    :attr:`GapWindow.arriving` more for the plant reaching the last seam) let go, and a plant that would end (or
    start) within a blend of a seam it does not reach shortened (:func:`_clear_near_seams`).

    Parameters
    ----------
    gap : GapWindow
        The gap.
    plan : SupportPlan
        Its plants and crossings.
    settings : SupportSettings
        The steps' rules.

    Returns
    -------
    targets : dict of str to FootTargets
        Per foot.
    far : ndarray of bool, shape (N, 2)
        Frames where a plant's pose lies beyond the reach.
    stepping : ndarray of bool, shape (N, 2)
        Frames of the steps that replace sliding swings.
    """
    targets = pinned_targets(gap, plan.plants, crossing_paths(gap, plan, settings))
    targets, stepping = _step_over_slides(targets, plan.plants, gap, settings)
    count = gap.count
    far = np.zeros((count, len(FEET)), dtype=bool)
    for side, (foot, leg) in enumerate(zip(FEET, gap.legs)):
        goal = targets[foot]
        # The plant reaching the last seam is held as far as `arriving` beyond the reach.
        last = intervals(plan.plants[:, side])[-1] if plan.plants[-1, side] else (count, count)
        allowed = gap.reach[:, side] + np.where(np.arange(count) >= last[0], gap.arriving, 0.0)
        far[:, side] = _out_of_reach(goal.positions, gap.pose.positions[:, leg.upper], allowed)
        far[[0, -1], side] = False
        planted = _clear_near_seams(goal.planted & ~far[:, side], gap.blend_frames)
        targets[foot] = FootTargets(planted, goal.positions, goal.orientations)
    return targets, far, stepping


def _step_over_slides(targets: dict[str, FootTargets], plants: np.ndarray, gap: GapWindow,
                      settings: SupportSettings) -> tuple[dict[str, FootTargets], np.ndarray]:
    """``targets`` with every swing that slides over the floor made a step (``docs/transitions.md``), and the
    frames ``(N, 2)`` of the steps (left, right), taken from the plants where a step needed more.

    A swing is a run of frames between two plants of a foot (``plants (N, 2)``), where the foot is free. It
    slides where the blend carries the ankle (the window's world points) farther than ``slide_min`` between the
    two plants' poses without lifting it ``slide_lift`` above the straight path: a blend of standing and walking
    clips shuffles its feet over the floor too fast for a contact, which holding the contacts does not touch.
    Such a swing becomes a step from the first plant's pose to the second's (:func:`step_path`), followed
    exactly by the leg. A step lasts at least ``swing_s``: a shorter swing takes the frames it lacks from the
    plants on either side (at most half of each, never a seam, always leaving a plant a frame). It also leaves
    before the frames at the end of the first plant, and lands after those at the start of the second, where
    the plant's pose is out of the leg's reach (:attr:`GapWindow.reach`, :attr:`GapWindow.arriving` more for a
    plant reaching the last seam): a foot is set down where the body can stand on it, though not within a
    blend of the last seam (a leg that reaches its seam's pose only there lets the foot blend into it rather
    than land at the last moment)."""
    count, scene, points, hips = gap.count, gap.scene, gap.pose.points, gap.hips
    result = dict(targets)
    stepping = np.zeros((count, 2), dtype=bool)
    shortest = max(2, round(settings.swing_s * gap.motion.fps))
    for side, (foot, leg) in enumerate(zip(FEET, gap.legs)):
        goal = result[foot]
        positions, planted, orientations = goal.positions.copy(), goal.planted.copy(), goal.orientations
        orientations = None if orientations is None else orientations.copy()
        runs = intervals(plants[:, side])
        landed = 0  # the frame the last step landed on: the next one leaves after it
        for first, stop in intervals(~plants[:, side]):
            if first == 0 or stop == count:  # a swing into or out of a seam is the source's own
                continue
            start_pose, end_pose = positions[first - 1].copy(), positions[stop].copy()
            s = (np.arange(first, stop) - first + 1) / (stop - first + 1)
            straight = (1.0 - s) * scene.height_of(start_pose) + s * scene.height_of(end_pose)
            lifted = np.max(scene.height_of(points[first:stop, leg.end]) - straight)
            if (np.linalg.norm(scene.horizontal(end_pose - start_pose)) < settings.slide_min * scene.height
                    or lifted >= settings.slide_lift * scene.height):
                continue
            before = next(b - a for a, b in runs if b == first)
            after = next(b - a for a, b in runs if a == stop)
            lacking = max(0, shortest - (stop - first))
            lo = first - min(lacking // 2, (before - 1) // 2, first - 1)
            hi = stop + min(lacking - (first - lo), (after - 1) // 2, count - 2 - stop)
            # Out of reach at the end of the first plant, or at the start of the second: step there too, over the
            # run of such frames next to the swing (never a plant's outermost frame, seam A, or the last blend).
            earliest = max(1, first - before + 1)
            latest = max(hi, min(count - 1 - gap.blend_frames, stop + after - 1))
            leaving = _out_of_reach(start_pose, hips[:, side], gap.reach[:, side])
            lo -= int(np.logical_and.accumulate(leaving[earliest:lo][::-1]).sum())
            last_plant = stop + after == count
            landing = _out_of_reach(end_pose, hips[:, side], gap.reach[:, side] + (gap.arriving if last_plant else 0.0))
            hi += int(np.logical_and.accumulate(landing[hi:latest]).sum())
            # A plant between two steps keeps a frame of its own: the last step's landing.
            lo = max(lo, landed + 1)
            landed = hi
            progress, lift = step_path(count, lo - 1, hi - lo + 1, settings)
            span = slice(lo, hi)
            positions[span] = stepped_positions(start_pose, end_pose, progress[span], lift[span], scene, settings)
            planted[span] = True
            stepping[span, side] = True
            if orientations is not None:
                orientations[span] = quat_slerp(orientations[first - 1].copy(), orientations[stop].copy(),
                                                progress[span])
        result[foot] = FootTargets(planted, positions, orientations)
    return result, stepping


def _clear_near_seams(planted: np.ndarray, blend_frames: int) -> np.ndarray:
    """``planted (N,)`` (True at both seams, the first and last frame) with the frames cleared that leave
    fewer than ``blend_frames`` free frames between a plant and a seam it does not reach: a foot let go
    there would have to rejoin the source's within a blend's time."""
    cleared = planted.copy()
    count = len(planted)
    for first, stop in intervals(planted[1:-1]):
        first, stop = first + 1, stop + 1
        if first > 1 and first - 1 < blend_frames:
            cleared[first : min(stop, blend_frames + 1)] = False
        if stop < count - 1 and count - 1 - stop < blend_frames:
            cleared[max(first, count - 1 - blend_frames) : stop] = False
    return cleared


def _out_of_reach(pose: np.ndarray, hips: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """Frames ``(N,)`` where an ankle at ``pose (3,)`` lies farther from the hip ``hips (N, 3)`` than ``reach (N,)``."""
    return np.linalg.norm(pose - hips, axis=-1) > reach * (1.0 + 1e-9)


def solve_support(gap: GapWindow, targets: dict[str, FootTargets]) -> PlantResult:
    """The legs of the window solved for ``targets``.

    :func:`segue.feet.planting.plant_feet` (analytic limb IK with swivel continuity, corrections made up across the
    swings as the foot lifts, :func:`released_in_the_air`); a body shift the solver needs is tapered to zero at the
    seams, and the legs solved again under it, so the seams keep their values.

    Parameters
    ----------
    gap : GapWindow
        The gap.
    targets : dict of str to FootTargets
        Per foot, its goals over the window.

    Returns
    -------
    PlantResult
        Frames of the window.
    """
    window, character, count, blend_frames = gap.motion, gap.character, gap.count, gap.blend_frames
    targets = released_in_the_air(gap, targets)
    solved = plant_feet(window, targets=targets, blend_frames=blend_frames, character=character, pose=gap.pose,
                        chains=gap.chains, settings=gap.planting)
    if np.abs(solved.root_offset[[0, -1]]).max() > 1e-9 * gap.scene.height:
        frame = np.arange(count)
        taper = smootherstep(np.minimum(frame, count - 1 - frame) / max(1, blend_frames))
        shifted = shift_body(window, character.mover, solved.root_offset * taper[:, None], gap.pose.rotations)
        solved = plant_feet(shifted, targets=targets, blend_frames=blend_frames, move_root=False, character=character,
                            chains=gap.chains, settings=gap.planting)
    return solved


def released_in_the_air(gap: GapWindow, targets: dict[str, FootTargets]) -> dict[str, FootTargets]:
    """``targets`` with each foot's swing clock on the window's frames, so that where a plant ends its correction
    is made up across the swing as the new frames' foot lifts and moves — the cleanup's rule
    (:func:`segue.feet.planting.swing_clock`, :func:`segue.feet.planting.spread_over_swing`), never a low fast
    slide; within a blend of a seam the clock eases to its mean rate (plain time), so the new frames leave and
    join the source's without a jolt. Unchanged where the window measures no clearances
    (:attr:`GapWindow.contacts` None).

    Parameters
    ----------
    gap : GapWindow
        The gap: its pose, and the contact settings its foot clearances are measured with
        (:func:`segue.feet.detection.foot_signals` on the window).
    targets : dict of str to FootTargets
        Per foot, its goals over the window; a clock already given is kept.

    Returns
    -------
    dict of str to FootTargets
    """
    if gap.contacts is None or all(goal.clock is not None for goal in targets.values()):
        return targets
    signals = foot_signals(gap.motion, character=gap.character, pose=gap.pose, settings=gap.contacts)
    released = dict(targets)
    for side, (foot, leg) in enumerate(zip(FEET, gap.legs)):
        goal = targets[foot]
        if goal.clock is None:
            lowest = signals.clearance[:, 2 * side : 2 * side + 2].min(axis=1)  # heel, toe
            steps = np.diff(swing_clock(gap.pose.points[:, leg.end], lowest, gap.scene, gap.planting))
            # Within a blend of a seam the clock runs at its mean rate: the frames beyond the seam are the
            # source's, which a clock racing there (a foot swinging at the seam) would meet with a jolt.
            frame = np.arange(1, gap.count) - 0.5
            near = smootherstep(np.minimum(frame, gap.count - 1 - frame) / gap.blend_frames)
            steps = near * steps + (1.0 - near) * steps.mean()
            clock = np.concatenate(([0.0], np.cumsum(steps)))
            released[foot] = FootTargets(goal.planted, goal.positions, goal.orientations, clock)
    return released


def gap_contacts(motion: Motion, start: int, end: int, held: Contacts | None, character: Character, reach: int,
                 settings: ContactSettings = ContactSettings()) -> Contacts:
    """:func:`support_contacts` of a motion with one filled gap ``(start, end)``, on the frames a caller reads:
    the gap and ``reach`` frames on either side, detected on those and the detection's floor window
    (:attr:`~segue.feet.settings.ContactSettings.floor_window`) beyond them, so that a transition's balance and
    lift cost what its new frames cost, not what the clips do.

    Returns
    -------
    Contacts
        Over the motion's frames: the detected contacts within ``reach`` frames of the gap's seams, no contact
        farther away (frames these callers never read).
    """
    margin = reach + round(settings.floor_window * motion.fps)
    first, stop = max(0, start - margin), min(motion.num_frames, end + margin + 1)
    local = support_contacts(motion[first:stop], [(start - first, end - first)], [held], character, settings).array
    shown = np.zeros((motion.num_frames, local.shape[1]), dtype=bool)
    lo, hi = max(0, start - reach), min(motion.num_frames, end + reach + 1)
    shown[lo:hi] = local[lo - first : hi - first]
    return Contacts.from_array(shown)


def support_contacts(motion: Motion, gaps: Sequence[tuple[int, int]], held: Sequence[Contacts | None],
                     character: Character, settings: ContactSettings = ContactSettings()) -> Contacts:
    """The foot contacts of a motion with filled gaps.

    Detected (:func:`segue.feet.detection.detect_contacts`) on the motion, and on the frames ``A..B`` of each
    gap whose support feet were held, also the frames they were held on. (A foot the IK left alone, such as
    one under a straight leg, still counts where it rests on the ground.)

    Parameters
    ----------
    motion : Motion
        The motion.
    gaps : sequence of (int, int)
        Its gaps ``(A, B)``.
    held : sequence of (Contacts or None)
        Per gap, the support held over its frames ``A..B`` (:func:`hold_gap_support`), or None.
    character : Character
        The motion's character (with a body map).
    settings : ContactSettings
        How contacts are detected.

    Returns
    -------
    Contacts
        Over the motion's frames.
    """
    contacts = detect_contacts(motion, character=character, settings=settings).array.copy()
    for (start, end), feet in zip(gaps, held):
        if feet is not None:
            contacts[start : end + 1] |= feet.array
    return Contacts.from_array(contacts)


"""Footsteps of the new frames of a gap the body travels over (``docs/transitions.md``, *Footsteps*).

A blend of two poses with the root moving is a glide: the support feet then have nothing to hold. Where the method
blended (no matched segment's real motion), :func:`plan_gap_steps` plans the steps the body takes instead, and
:func:`segue.synthesis.support.hold_gap_support` holds them by the limb IK:

1. **The gait at each seam** (:class:`SeamGait`, :func:`seam_gait`) from the known frames on its side and their
   contacts detected on those frames only (:class:`KnownFrames`): which feet rest at the seam and where, the
   pelvis's ground speed and direction, the step length where the seam shows it, and the time since the latest
   touchdown where the frames show it.
2. **The gait phase** ``φ``, in steps: plant ``k`` touches down at ``φ = k``, the feet alternating, and rests
   until ``φ = k + D`` (:attr:`~segue.synthesis.settings.StepSettings.duty`). At a seam it comes from the
   touchdown the known frames show, else from the resting feet (:func:`seam_phase`); over the gap it advances at
   the cadence of a constant walk ratio (:func:`gait_rates`). The step count is the whole number of the parity
   the seams' feet ask for nearest that cadence among the counts whose plan is :func:`feasible`
   (:func:`plan_steps`).
3. **Where the feet land**: the seams' own plants, and the others on the method's pelvis path where the pelvis
   passes over them, to the foot's side, turned with the heading (:func:`build_plan`).
4. **Feet** (:func:`foot_goals`): every frame follows the captured gait cycle of walking
   (:data:`segue.feet.gait.WALKING`) from one anchor to the next — a flat plant, or the foot's own pose at a seam
   — the swing lifted by the stride (:func:`swing_height`).
5. **Pelvis** (:func:`pelvis_bob`): the vertical bob of walking, lowest at touchdown, faded in and out at the
   seams.

The planner declines (None: the support feet of the sources hold the gap as before) where the gap is too short,
a known frame next to a seam has no foot on the ground (a run's or a jump's flight), a seam runs, a seam has no foot
on the ground, the feet stay (both resting on the same plants at both seams: standing, sitting down, bowing),
the legs' ankles are not joints with a toe point, or no step count is feasible.

Ground coordinates ``(…, 2)`` are along :attr:`segue.character.scene.Scene.ground_axes`, in body heights ``H``;
headings are radians about the up axis (:func:`segue.synthesis.placement.yaw`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..character.character import Character
from ..character.scene import Scene
from ..feet.detection import contacts_from_signals, foot_signals
from ..feet.gait import WALKING, cycle_value, pitched
from ..feet.planting import FootTargets, smootherstep
from ..feet.settings import ContactSettings
from ..kinematics.forward import WorldPose
from ..model.contacts import FEET
from ..model.intervals import intervals
from ..model.motion import Motion
from ..model.rotation import quat_conj, quat_mul, quat_rotate, quat_slerp
from .placement import Facing, find_facing, yaw
from .settings import StepSettings
from .window import GapWindow


def _side(heading: np.ndarray) -> np.ndarray:
    """Ground unit vectors ``(…, 2)`` a quarter turn left of headings ``(…)``."""
    return np.stack([-np.sin(heading), np.cos(heading)], axis=-1)


@dataclass(frozen=True, eq=False)
class KnownFrames:
    """The known frames around a gap (``lo..A`` and ``B..hi``, in that order: ``K`` frames) and what the planner
    reads of them.

    Attributes
    ----------
    pose : WorldPose
        Their forward kinematics ``(K, ·)``.
    frames : ndarray of int, shape (K,)
        Their frame numbers in the motion.
    before : int
        How many of them lie before the gap (``lo..A``): row ``before - 1`` is seam ``A``, row ``before`` seam ``B``.
    contacts : ndarray of bool, shape (K, 2)
        Whole-foot contacts (left, right), detected on these frames only, the two sides apart; a seam where none
        is found stands on its lower foot when that is near its resting level.
    flat : ndarray of bool, shape (K, 2)
        Where both the heel and the toe of a foot are in contact.
    facing : Facing
        The body's facing, found on these frames (:func:`segue.synthesis.placement.find_facing`) ...
    headings : ndarray, shape (K,)
        ... and its headings on them.
    feet, pelvis : ndarray, shape (K, 2, 2) and (K, 2)
        Ground positions of the ankles and of the pelvis (H).
    """

    pose: WorldPose
    frames: np.ndarray
    before: int
    contacts: np.ndarray
    flat: np.ndarray
    facing: Facing
    headings: np.ndarray
    feet: np.ndarray
    pelvis: np.ndarray

    @classmethod
    def of(cls, motion: Motion, start: int, end: int, context: tuple[int, int], character: Character,
           contacts: ContactSettings, settings: StepSettings) -> KnownFrames:
        """The known frames ``context[0]..start`` and ``end..context[1]`` of ``motion``.

        Parameters
        ----------
        motion : Motion
            The motion with the gap filled (nothing inside the gap is read).
        start, end : int
            The seams ``A`` and ``B``.
        context : tuple of int
            The first and the last known frame ``(lo, hi)``, inclusive.
        character : Character
            The motion's character (with a body map).
        contacts : ContactSettings
            How contacts are detected.
        settings : StepSettings
            ``seam_clearance``: a seam's lower foot stands where detection finds no contact.
        """
        frames = np.r_[context[0] : start + 1, end : context[1] + 1]
        before = start - context[0] + 1
        known = motion[frames]
        pose = WorldPose.of(known)
        signals = foot_signals(known, character=character, pose=pose, settings=contacts, breaks=[before])
        points = contacts_from_signals(signals, motion.fps, contacts, breaks=[before]).array.reshape(-1, len(FEET), 2)
        found = points.any(axis=2)
        lowest = signals.clearance.reshape(-1, len(FEET), 2).min(axis=2)  # (K, 2): the lower of heel and toe
        for row in (before - 1, before):
            if not found[row].any() and lowest[row].min() < settings.seam_clearance:
                found[row, int(np.argmin(lowest[row]))] = True
        scene, body = character.scene, character.body("footsteps")
        ankles = pose.points[:, [leg.end for leg in body.legs]]
        facing = find_facing(known, character)
        return cls(pose, frames, before, found, points.all(axis=2), facing, facing.pose_headings(pose.rotations),
                   scene.ground(ankles) / scene.height, scene.ground(pose.positions[:, body.pelvis]) / scene.height)

    def flight_near_seams(self, frames: int) -> bool:
        """Whether a known frame among the ``frames`` next to either seam has no foot on the ground."""
        near = np.r_[max(0, self.before - frames) : self.before, self.before : self.before + frames]
        return not self.contacts[near[near < len(self.frames)]].any(axis=1).all()


@dataclass(frozen=True, eq=False)
class SeamGait:
    """The gait at one seam, from the known frames on its side (ground coordinates in H).

    Attributes
    ----------
    planted : ndarray of bool, shape (2,)
        Whether the left and the right foot are in contact at the seam.
    feet : ndarray, shape (2, 2)
        Ground positions of the ankles at the seam.
    pelvis : ndarray, shape (2,)
        Ground position of the pelvis at the seam.
    direction : ndarray, shape (2,)
        Unit direction of travel.
    speed : float
        Travel speed (H/s), NaN where the side shows none.
    step_length : float
        The step length the side shows (double support, or a plant of the other foot among its frames), NaN
        where it shows none.
    since_touchdown : float
        Before the gap: seconds from the latest touchdown of a resting foot to the seam, where the frames show
        it; NaN elsewhere.
    until_touchdown : float
        After the gap, in single support: seconds from the seam to the other foot's touchdown, where the frames
        show it; NaN elsewhere.
    """

    planted: np.ndarray
    feet: np.ndarray
    pelvis: np.ndarray
    direction: np.ndarray
    speed: float
    step_length: float
    since_touchdown: float = np.nan
    until_touchdown: float = np.nan


def seam_gait(feet: np.ndarray, pelvis: np.ndarray, contacts: np.ndarray, fps: float, after: bool,
              direction: np.ndarray | None = None, speed: float = np.nan) -> SeamGait:
    """The :class:`SeamGait` of one side of a gap.

    Parameters
    ----------
    feet : ndarray, shape (K, 2, 2)
        Ground positions (H) of the left and right ankle on the side's known frames, in time order (the seam
        last before the gap, first after it).
    pelvis : ndarray, shape (K, 2)
        Ground positions of the pelvis on the same frames.
    contacts : ndarray of bool, shape (K, 2)
        Whether each foot is in contact on those frames.
    fps : float
        Frame rate.
    after : bool
        True for the side after the gap.
    direction : ndarray, shape (2,), optional
        Travel direction to use where the side has a single frame (the method's, next to the seam) ...
    speed : float
        ... and travel speed (H/s).

    Returns
    -------
    SeamGait
    """
    count = len(feet)
    seam = 0 if after else count - 1
    if count > 1:
        span = min(count - 1, max(1, round(0.2 * fps)))
        reach = pelvis[seam + span] - pelvis[seam] if after else pelvis[seam] - pelvis[seam - span]
        moved = pelvis[1] - pelvis[0] if after else pelvis[seam] - pelvis[seam - 1]
        speed = float(np.linalg.norm(reach) * fps / span)
        heading = reach if np.linalg.norm(reach) > 1e-9 else moved
    else:
        heading = np.zeros(2) if direction is None else np.asarray(direction, dtype=float)
    norm = np.linalg.norm(heading)
    unit = heading / norm if norm > 1e-9 else np.array([1.0, 0.0])
    planted = contacts[seam].astype(bool)
    since = until = np.nan
    if planted.any() and not after:
        starts = [a for side in np.flatnonzero(planted) for a, b in intervals(contacts[:, side]) if a <= seam < b]
        if starts and max(starts) > 0:
            since = (seam - max(starts)) / fps
    elif planted.any() and not planted.all():
        later = np.flatnonzero(contacts[1:, 1 - int(np.flatnonzero(planted)[0])])
        if len(later):
            until = (later[0] + 1) / fps
    return SeamGait(planted, feet[seam], pelvis[seam], unit, speed, _step_length(feet, contacts, seam, unit, after),
                    since, until)


def _step_length(feet: np.ndarray, contacts: np.ndarray, seam: int, unit: np.ndarray, after: bool) -> float:
    """The step length (H) a side shows along the travel ``unit``: the seam's double support, else the distance
    from the seam's resting foot to the other foot's plant nearest the seam among the side's frames; NaN where
    neither shows."""
    planted = contacts[seam]
    if planted.all():
        return abs(float((feet[seam, 0] - feet[seam, 1]) @ unit))
    if not planted.any():
        return np.nan
    stance = int(np.flatnonzero(planted)[0])
    runs = [r for r in intervals(contacts[:, 1 - stance]) if (r[0] > seam if after else r[1] <= seam)]
    if not runs:
        return np.nan
    first, stop = runs[0] if after else runs[-1]
    return abs(float((feet[seam, stance] - np.median(feet[first:stop, 1 - stance], axis=0)) @ unit))


def seam_phase(gait: SeamGait, step_length: float, rate: float, settings: StepSettings,
               after: bool) -> tuple[float, int]:
    """The gait phase at a seam relative to its latest touchdown, and the foot of that touchdown.

    A plant touches down :attr:`~segue.synthesis.settings.StepSettings.touchdown_lead` step lengths ahead of the
    pelvis and the pelvis passes it one step length per step, so ``frac = lead + x / ℓ`` for ``x`` the distance
    the pelvis has passed the foot along the travel. Where the frames show the touchdown (before the gap) or
    the other foot's next touchdown (after it), the time to it times ``rate`` is used instead. A seam after the gap
    whose feet both rest less than half a step apart is a stance the walk comes to: it arrives there as early as
    double support allows (``D - 1``), as the walk leaves such a stance before the gap as late (``0``).

    Parameters
    ----------
    gait : SeamGait
        The seam's gait (at least one foot planted).
    step_length : float
        Step length at the seam (H).
    rate : float
        Steps per second at the seam.
    settings : StepSettings
        ``touchdown_lead`` and ``duty`` (``D``).
    after : bool
        True for the seam after the gap.

    Returns
    -------
    frac : float
        ``φ`` minus the index of the plant that touched down last: in ``[0, D - 1]`` in double support, in
        ``[D - 1, 1)`` in single support.
    foot : int
        0 (left) or 1 (right): the foot of that plant (the front one in double support).
    """
    lead, duty = settings.touchdown_lead, settings.duty
    ell = max(step_length, 0.05)
    passed = (gait.pelvis - gait.feet) @ gait.direction  # (2,), > 0 where the pelvis is past the foot
    seen = not after and np.isfinite(gait.since_touchdown)
    if gait.planted.all():
        front = int(np.argmin(passed))
        frac = rate * gait.since_touchdown if seen else lead + 0.5 * (passed[front] + passed[1 - front] - ell) / ell
        if after and gait.step_length < 0.5 * ell:  # a stance: the walk arrives in it as early as it can
            frac = duty - 1.0
        return float(np.clip(frac, 0.0, max(duty - 1.0, 0.0))), front
    stance = int(np.flatnonzero(gait.planted)[0])
    frac = rate * gait.since_touchdown if seen else lead + passed[stance] / ell
    if after and np.isfinite(gait.until_touchdown):
        frac = 1.0 - rate * gait.until_touchdown
    # Below 1: the next touchdown (of the foot in the air at the seam) lies strictly beyond the seam.
    return float(np.clip(frac, min(duty - 1.0, 0.99), 0.99)), stance


def gait_rates(pelvis: np.ndarray, headings: np.ndarray, fps: float, cadence: tuple[float, float],
               settings: StepSettings) -> np.ndarray:
    """Steps per second over each frame interval of a gap: the seams' cadences blended over it, times
    ``sqrt(v / walking_speed)`` where the travel speed ``v`` (the pelvis's ground speed plus ``turn_lever`` times
    the turning rate) is below :attr:`~segue.synthesis.settings.StepSettings.walking_speed` (a constant walk
    ratio: a body that stops stops stepping).

    Parameters
    ----------
    pelvis : ndarray, shape (N, 2)
        Ground positions of the pelvis over ``A..B`` (H).
    headings : ndarray, shape (N,)
        Headings (radians, unwrapped).
    fps : float
        Frame rate.
    cadence : tuple of float
        Steps per second of the walk at the two seams.
    settings : StepSettings
        ``walking_speed`` and ``turn_lever``.

    Returns
    -------
    ndarray, shape (N - 1,)
        Steps per second.
    """
    travel = np.linalg.norm(np.diff(pelvis, axis=0), axis=-1) + settings.turn_lever * np.abs(np.diff(headings))
    w = smootherstep((np.arange(len(travel)) + 0.5) / max(len(travel), 1))
    rate = (1.0 - w) * cadence[0] + w * cadence[1]
    return rate * np.sqrt(np.minimum(travel * fps / settings.walking_speed, 1.0))


@dataclass(frozen=True, eq=False)
class StepPlan:
    """The steps of a gap's frames ``A..B`` (``N`` frames) and its ``K`` plants.

    Attributes
    ----------
    phase : ndarray, shape (N,)
        Gait phase ``φ`` per frame (plant ``k`` touches down at ``φ = k``).
    index : ndarray of int, shape (K,)
        Plant indices ``k``, from -1 (before ``A``) to ``last + 1`` (after ``B``).
    foot : ndarray of int, shape (K,)
        0 (left) or 1 (right) per plant, alternating.
    ground : ndarray, shape (K, 2)
        Ground position of each plant (H); NaN for a plant outside the gap that only ends a swing.
    seam : ndarray of int, shape (K,)
        -1 for a plant that is seam ``A``'s own foot, +1 for seam ``B``'s, 0 for a planned one.
    heading : ndarray, shape (K,)
        The heading when the pelvis passes each plant (radians).
    duty : float
        The steps a plant rests.
    expected : float
        The steps the cadence alone predicts over the gap.
    """

    phase: np.ndarray
    index: np.ndarray
    foot: np.ndarray
    ground: np.ndarray
    seam: np.ndarray
    heading: np.ndarray
    duty: float
    expected: float

    @property
    def touchdowns(self) -> int:
        """Plants touching down inside the gap."""
        return int(np.sum((self.index >= 1) & (self.index <= np.floor(self.phase[-1]))))


@dataclass(frozen=True, eq=False)
class SeamSteps:
    """Where the gait is at both seams of a gap: what a plan must join.

    Attributes
    ----------
    start, end : SeamGait
        The gait at ``A`` and at ``B``.
    frac : tuple of float
        At each seam, ``φ`` minus the index of its latest plant (:func:`seam_phase`).
    foot : tuple of int
        At each seam, the foot of that plant.
    lengths : tuple of float
        The step length at each seam (H).
    """

    start: SeamGait
    end: SeamGait
    frac: tuple[float, float]
    foot: tuple[int, int]
    lengths: tuple[float, float]

    def plants(self, last: int) -> list[tuple[int, int, np.ndarray, int]]:
        """The plants the seams give a plan of ``last`` touchdowns: ``(index, foot, ground (2,), seam)``, seam
        ``A``'s first (index 0, and -1 in double support), then seam ``B``'s (``last``, and ``last - 1``)."""
        found = []
        for gait, k, foot, seam in ((self.start, 0, self.foot[0], -1), (self.end, last, self.foot[1], 1)):
            found.append((k, foot, gait.feet[foot], seam))
            if gait.planted.all():
                found.append((k - 1, 1 - foot, gait.feet[1 - foot], seam))
        return found

    def advance(self, last: int, duration: float, settings: StepSettings) -> float | None:
        """The phase advance over a gap of ``duration`` seconds with ``last`` touchdowns, or None where the seams'
        feet or plants, or the shortest swing, rule that count out."""
        if (last % 2 == 0) != (self.foot[1] == self.foot[0]):
            return None
        advance = last + self.frac[1] - self.frac[0]
        if advance <= 1e-6:
            return None
        given = {k: (foot, spot) for k, foot, spot, seam in self.plants(last) if seam < 0}
        for k, foot, spot, seam in self.plants(last):
            if seam < 0:
                continue
            if k in given and (given[k][0] != foot or np.linalg.norm(given[k][1] - spot) > settings.same_plant):
                return None
            if k not in given and k < 0:
                return None
        swing = (2.0 - settings.duty) * duration / advance if last >= 1 else np.inf
        return None if swing < settings.shortest_swing else advance


def seam_steps(pelvis: np.ndarray, headings: np.ndarray, fps: float, start: SeamGait, end: SeamGait,
               settings: StepSettings) -> tuple[SeamSteps, np.ndarray]:
    """The seams' gait phases and step lengths, and the cadence over the gap.

    Cadence and step length at each seam are measured where the seam shows a step at a walk, else the usual
    cadence and the step it makes at the seam's speed.

    Parameters
    ----------
    pelvis : ndarray, shape (N, 2)
        The method's pelvis ground positions over ``A..B`` (H).
    headings : ndarray, shape (N,)
        The method's headings (radians, unwrapped).
    fps : float
        Frame rate.
    start, end : SeamGait
        The gait at ``A`` and ``B`` (a foot planted at each).
    settings : StepSettings
        The cadence model.

    Returns
    -------
    seams : SeamSteps
    progress : ndarray, shape (N,)
        The steps the cadence takes from ``A`` to each frame (:func:`gait_rates`).
    """
    speeds = [g.speed if np.isfinite(g.speed) else np.linalg.norm(pelvis[-1] - pelvis[-2]) * fps for g in (start, end)]
    cadences, lengths, rates = [], [], []
    for gait, speed in zip((start, end), speeds):
        ell = gait.step_length
        shown = np.isfinite(ell) and ell > 0.05 and speed > settings.walking_speed / 2
        slowing = np.sqrt(min(max(speed, 1e-3) / settings.walking_speed, 1.0))  # the cadence's share at this speed
        cadence = settings.cadence
        if shown:
            cadence = float(np.clip(speed / ell / slowing, 0.6 * settings.cadence, 1.5 * settings.cadence))
        cadences.append(cadence)
        lengths.append(ell if shown else max(speed, 0.05) / (cadence * slowing))
        rates.append(cadence * np.sqrt(min(max(speed, 0.0) / settings.walking_speed, 1.0)))
    (frac_a, foot_a), (frac_b, foot_b) = (seam_phase(gait, ell, rate, settings, after)
                                          for gait, ell, rate, after in zip((start, end), lengths, rates, (False, True)))
    steps = gait_rates(pelvis, headings, fps, (cadences[0], cadences[1]), settings)
    progress = np.concatenate(([0.0], np.cumsum(steps / fps)))
    return SeamSteps(start, end, (frac_a, frac_b), (foot_a, foot_b), (lengths[0], lengths[1])), progress


def build_plan(last: int, phase: np.ndarray, seams: SeamSteps, pelvis: np.ndarray, headings: np.ndarray,
               lateral: np.ndarray, settings: StepSettings, expected: float) -> StepPlan:
    """The plan with ``last`` touchdowns and phase ``phase``: the seams' plants where they give them, the others
    on the pelvis's path where it passes over them (``φ = k + touchdown_lead``) to the foot's side
    (:func:`_path_plant`), a foot in the air at a seam landing near where its swing heads (:func:`_swing_plant`).

    Parameters
    ----------
    last : int
        Touchdowns inside the gap (plants ``1..last``).
    phase : ndarray, shape (N,)
        The gait phase per frame of ``A..B``.
    seams : SeamSteps
        The gait at both seams.
    pelvis : ndarray, shape (N, 2)
        The method's pelvis ground positions (H).
    headings : ndarray, shape (N,)
        The method's headings.
    lateral : ndarray, shape (2,)
        Signed distance of the left and right foot's plants to the side of the pelvis's path (H, positive to
        the left of the heading).
    settings : StepSettings
        ``touchdown_lead``, ``duty``.
    expected : float
        The steps the cadence predicts.

    Returns
    -------
    StepPlan
    """
    count = len(phase)
    index = np.arange(-1, last + 2)
    foot = np.where(index % 2 == 0, seams.foot[0], 1 - seams.foot[0])
    ground, seam = np.full((len(index), 2), np.nan), np.zeros(len(index), dtype=int)
    frames = np.arange(count, dtype=float)
    # The frame at which the pelvis passes each plant (beyond the seams: at the seams' phase rates).
    wanted = index + settings.touchdown_lead
    passing = np.interp(wanted, phase, frames)
    passing = np.where(wanted > phase[-1], count - 1 + (wanted - phase[-1]) / max(phase[-1] - phase[-2], 1e-9),
                       passing)
    passing = np.where(wanted < phase[0], (wanted - phase[0]) / max(phase[1] - phase[0], 1e-9), passing)
    heading = np.interp(passing, frames, headings)
    for k, _, spot, side in seams.plants(last):
        if seam[k + 1] == 0:
            ground[k + 1], seam[k + 1] = spot, side
    for row in np.flatnonzero((seam == 0) & (index >= 1) & (index <= last)):
        ground[row] = _path_plant(passing[row], pelvis) + lateral[foot[row]] * _side(heading[row])
    for gait, k, which in ((seams.start, 1, 0), (seams.end, last - 1, 1)):
        if not gait.planted.all() and seam[k + 1] == 0 and 1 <= k <= last:
            ground[k + 1] = _swing_plant(gait, ground[k + 1], seams.frac[which] + 1.0, seams.lengths[which],
                                         which == 1, settings)
    return StepPlan(phase, index, foot, ground, seam, heading, settings.duty, expected)


def _path_plant(passing: float, pelvis: np.ndarray) -> np.ndarray:
    """The pelvis's ground position ``(2,)`` at fractional frame ``passing`` of its path ``(N, 2)``, extrapolated
    at the seams' velocities beyond them."""
    edge = min(max(passing, 0.0), len(pelvis) - 1.0)
    frames = np.arange(len(pelvis), dtype=float)
    centre = np.array([np.interp(edge, frames, pelvis[:, 0]), np.interp(edge, frames, pelvis[:, 1])])
    return centre + (passing - edge) * (pelvis[-1] - pelvis[-2] if passing > edge else pelvis[1] - pelvis[0])


def _swing_plant(gait: SeamGait, planned: np.ndarray, cycle: float, step_length: float, after: bool,
                 settings: StepSettings) -> np.ndarray:
    """Where the foot in the air at a seam lands (seam ``A``) or left from (seam ``B``): between the ``planned``
    plant ``(2,)`` on the path and where its swing heads, the farther its swing has gone (cycle phase ``cycle``)
    the more its own position decides."""
    done = float(cycle_value(WALKING.progress, WALKING.template_phase(cycle, settings.duty)))
    spot = gait.feet[1 - int(np.flatnonzero(gait.planted)[0])]
    if after:
        aimed, weight = spot - gait.direction * done * 2.0 * step_length, 1.0 - done
    else:
        aimed, weight = spot + gait.direction * (1.0 - done) * 2.0 * step_length, done
    return (1.0 - weight) * planned + weight * aimed


def foot_anchors(plan: StepPlan, start: SeamGait, end: SeamGait, side: int) -> list[tuple[float, np.ndarray]]:
    """The places one foot goes through over a gap: ``[(phase, ground (2,)), ...]`` in time order — its pose at
    ``A``, its touchdowns inside the gap, its pose at ``B`` (H)."""
    phase = plan.phase
    anchors = [(float(phase[0]), start.feet[side])]
    for row in np.flatnonzero((plan.foot == side) & (plan.index > phase[0]) & (plan.index <= phase[-1])):
        anchors.append((float(plan.index[row]), plan.ground[row]))
    anchors.append((float(phase[-1]), end.feet[side]))
    return anchors


def feasible(plan: StepPlan, start: SeamGait, end: SeamGait, pelvis: np.ndarray, fps: float,
             settings: StepSettings) -> bool:
    """Whether the feet can follow a plan.

    Between consecutive places (:func:`foot_anchors`) a foot moves no faster on average than
    :attr:`~segue.synthesis.settings.StepSettings.fastest_swing` over the swing part of its cycle, and not at
    all (more than ``same_plant``) where it rests throughout; while it rests flat on a plant the pelvis stays
    within ``reach`` of it on the ground.

    Parameters
    ----------
    plan : StepPlan
        The plan.
    start, end : SeamGait
        The gait at ``A`` and ``B``.
    pelvis : ndarray, shape (N, 2)
        The pelvis's ground positions over ``A..B`` (H).
    fps : float
        Frame rate.
    settings : StepSettings
        ``fastest_swing``, ``same_plant``, ``reach``.

    Returns
    -------
    bool
    """
    frames = np.arange(len(plan.phase), dtype=float)
    flat = WALKING.flat_until * plan.duty / WALKING.duty
    for row in np.flatnonzero(np.isfinite(plan.ground).all(axis=1)):
        resting = (plan.phase >= plan.index[row]) & (plan.phase <= plan.index[row] + flat)
        if resting.any() and np.linalg.norm(pelvis[resting] - plan.ground[row], axis=-1).max() > settings.reach:
            return False
    for side in range(len(FEET)):
        parity = int(plan.index[plan.foot == side][0] % 2)
        for (phase_a, ground_a), (phase_b, ground_b) in itertools.pairwise(foot_anchors(plan, start, end, side)):
            if not (np.isfinite(ground_a).all() and np.isfinite(ground_b).all()):
                return False
            distance = float(np.linalg.norm(ground_b - ground_a))
            cycle = 2 * np.floor((phase_a - parity) / 2.0 + 1e-9) + parity  # the cycle's touchdown phase
            lo, hi = max(phase_a, cycle + plan.duty), min(phase_b, cycle + 2.0)
            if hi <= lo:  # resting throughout
                if distance > settings.same_plant:
                    return False
                continue
            seconds = (np.interp(hi, plan.phase, frames) - np.interp(lo, plan.phase, frames)) / fps
            if distance > settings.fastest_swing * max(seconds, 1.0 / fps):
                return False
    return True


def plan_steps(pelvis: np.ndarray, headings: np.ndarray, fps: float, start: SeamGait, end: SeamGait,
               lateral: np.ndarray, settings: StepSettings) -> StepPlan | None:
    """The steps over a gap: of the step counts the seams allow (:meth:`SeamSteps.advance`), the first
    :func:`feasible` one nearest the cadence's prediction, the phase advancing as the cadence does; None where a
    seam has no resting foot or no count is feasible.

    Parameters
    ----------
    pelvis : ndarray, shape (N, 2)
        The method's pelvis ground positions over ``A..B`` (H).
    headings : ndarray, shape (N,)
        The method's headings (radians, unwrapped).
    fps : float
        Frame rate.
    start, end : SeamGait
        The gait at ``A`` and at ``B``.
    lateral : ndarray, shape (2,)
        Signed distance of the left and right foot's plants to the side of the pelvis's path (H).
    settings : StepSettings
        The planner's settings.

    Returns
    -------
    StepPlan or None
    """
    if not (start.planted.any() and end.planted.any()):
        return None
    seams, progress = seam_steps(pelvis, headings, fps, start, end, settings)
    expected = float(progress[-1])
    duration = (len(pelvis) - 1) / fps
    shape = progress / expected if expected > 1e-9 else np.linspace(0.0, 1.0, len(pelvis))
    scored = sorted((abs(np.log(advance / max(expected, 1e-3))), last, advance)
                    for last in range(2 * int(np.ceil(expected)) + 6)
                    if (advance := seams.advance(last, duration, settings)) is not None)
    for _, last, advance in scored:
        plan = build_plan(last, seams.frac[0] + advance * shape, seams, pelvis, headings, lateral, settings, expected)
        if feasible(plan, start, end, pelvis, fps, settings):
            return plan
    return None


def swing_height(stride: float, settings: StepSettings, seen: float = 0.0) -> float:
    """The highest ankle lift (H) of a cycle carrying the foot ``stride`` H: ``lift[0] + lift[1] · stride`` at
    most ``lift_share`` of the stride, and at least ``seen`` (the highest lift the known frames show) within
    that share."""
    prior = min(settings.lift[0] + settings.lift[1] * stride, settings.lift_share * stride)
    return max(prior, min(seen, settings.lift_share * stride))


@dataclass(frozen=True)
class FootRest:
    """How one foot rests flat on the ground, from the known frames: the pose a planned plant turns with the
    heading.

    Attributes
    ----------
    height : float
        The ankle's height above the floor at rest, file units.
    rotation : ndarray, shape (4,)
        The ankle's world rotation at rest ...
    heading : float
        ... with the body at this heading (radians).
    toe : ndarray, shape (3,)
        The toe point in the ankle's frame, file units.
    """

    height: float
    rotation: np.ndarray
    heading: float
    toe: np.ndarray


def foot_rests(known: KnownFrames, character: Character) -> tuple[FootRest, FootRest]:
    """Each foot's :class:`FootRest`: its pose on the known frame nearest a seam where it rests flat (heel and toe
    in contact), else where it is in contact (a heel strike, a toe-off); a foot never in contact takes the other
    foot's height and its own rotation at seam ``A``."""
    order = np.r_[known.before - 1 : -1 : -1, known.before : len(known.frames)]  # nearest the seams first
    scene, found = character.scene, []
    for side, leg in enumerate(character.body("footsteps").legs):
        chosen = order[known.flat[order, side]] if known.flat[:, side].any() else order[known.contacts[order, side]]
        frame = int(chosen[0]) if len(chosen) else int(order[0])
        rotation = known.pose.rotations[frame, leg.end]
        toe = quat_rotate(quat_conj(rotation), known.pose.points[frame, leg.tip] - known.pose.points[frame, leg.end])
        height = float(scene.height_of(known.pose.points[frame, leg.end]))
        found.append((len(chosen) > 0, FootRest(height, rotation, float(known.headings[frame]), toe)))
    rests = [rest if seen or not found[1 - side][0] else FootRest(found[1 - side][1].height, rest.rotation,
                                                                  rest.heading, rest.toe)
             for side, (seen, rest) in enumerate(found)]
    return rests[0], rests[1]


class _Anchor(NamedTuple):
    """Where a foot's cycle starts or ends: template phase ``c``, ground position ``(2,)`` (H), ankle height above
    the floor (file units), world rotation ``(4,)``, and whether it is a seam's own pose (its lift and pitch there
    are the template's offsets to take off)."""

    c: float
    ground: np.ndarray
    base: float
    rotation: np.ndarray
    seam: bool


def _seam_anchor(gap: GapWindow, frame: int, side: int, c: float) -> _Anchor:
    """The foot's own pose at a seam (window frame ``frame``), at template phase ``c``."""
    ankle = gap.pose.points[frame, gap.legs[side].end]
    return _Anchor(c, gap.scene.ground(ankle) / gap.scene.height, float(gap.scene.height_of(ankle)),
                   gap.pose.rotations[frame, gap.legs[side].end], True)


def _plant_anchor(plan: StepPlan, gap: GapWindow, side: int, index: float, rest: FootRest, settings: StepSettings,
                  c: float) -> _Anchor:
    """The flat resting pose of plant ``index`` of foot ``side`` at template phase ``c`` (0 where a cycle starts
    on it, 2 where one ends): a planned plant at its ground position, resting height and orientation turned with
    the heading; a seam's own plant at the seam's pose, un-rolled to flat (the template's lift and pitch at the
    seam taken off)."""
    row = int(np.flatnonzero((plan.foot == side) & (plan.index == index))[0])
    if plan.seam[row] == 0:
        turned = quat_mul(yaw(plan.heading[row] - rest.heading, gap.scene), rest.rotation)
        return _Anchor(c, plan.ground[row], rest.height, turned, False)
    frame = 0 if plan.seam[row] < 0 else gap.count - 1
    seam = _seam_anchor(gap, frame, side, 0.0)
    at = float(WALKING.template_phase(plan.phase[frame] - index, plan.duty))
    inside = 0.0 <= at <= 2.0
    rise = swing_height(WALKING.stride, settings) * gap.scene.height * cycle_value(WALKING.lift, at) if inside else 0.0
    tilt = cycle_value(WALKING.pitch, at) if inside else 0.0
    flat = pitched(seam.rotation[None], np.array([-tilt]), rest.toe, gap.scene)[0]
    return _Anchor(c, seam.ground, seam.base - rise, flat, False)


def _cycle_goals(c: np.ndarray, a: _Anchor, b: _Anchor, toe: np.ndarray, scene: Scene, settings: StepSettings,
                 seen_lift: float) -> tuple[np.ndarray, np.ndarray]:
    """Ankle positions ``(n, 3)`` and rotations ``(n, 4)`` of one foot over the frames of one cycle at template
    phases ``c (n,)``, from anchor ``a`` to anchor ``b``: the template's progress along the straight line between
    them, its lift (at most :func:`swing_height`) and pitch (scaled down for a stride shorter than the
    template's) added, a seam anchor's own lift and pitch taken off the line."""
    p_a, p_b = cycle_value(WALKING.progress, a.c), cycle_value(WALKING.progress, b.c)
    if p_b - p_a > 1e-3:
        s = (cycle_value(WALKING.progress, c) - p_a) / (p_b - p_a)
    else:  # both anchors rest on one plant: a slow glide between them, if they differ at all
        s = (c - a.c) / max(b.c - a.c, 1e-9)
    s = np.clip(s, 0.0, 1.0)
    stride = np.linalg.norm(b.ground - a.ground) / max(p_b - p_a, 0.25)
    apex = swing_height(stride, settings, seen_lift) * scene.height
    scale = min(1.0, stride / WALKING.stride)
    offsets = [(cycle_value(WALKING.lift, x.c) if x.seam else 0.0, cycle_value(WALKING.pitch, x.c) * scale
                if x.seam else 0.0) for x in (a, b)]
    base = (1.0 - s) * (a.base - apex * offsets[0][0]) + s * (b.base - apex * offsets[1][0])
    ground = ((1.0 - s)[:, None] * a.ground + s[:, None] * b.ground) * scene.height
    positions = np.zeros((len(c), 3))
    positions[:, list(scene.ground_axes)] = ground
    positions[:, scene.up_axis] = scene.up_sign * (base + apex * cycle_value(WALKING.lift, c) + scene.floor)
    flats = [pitched(x.rotation[None], np.array([-tilt]), toe, scene)[0] if x.seam else x.rotation
             for x, (_, tilt) in zip((a, b), offsets)]
    rotations = pitched(quat_slerp(flats[0], flats[1], s), cycle_value(WALKING.pitch, c) * scale, toe, scene)
    return positions, rotations


def foot_goals(plan: StepPlan, gap: GapWindow, rests: tuple[FootRest, FootRest], settings: StepSettings,
               seen_lift: float, flat_at_end: np.ndarray) -> tuple[dict[str, FootTargets], np.ndarray]:
    """The ankle goals of both feet over the gap's frames, and the frames each foot is in contact.

    Each foot follows the gait cycle of walking from one anchor to the next (:func:`_cycle_goals`): its flat
    resting pose at a touchdown inside the gap, or its own pose at a seam. The seams keep their poses; a foot
    not resting flat at a seam (heel off, in the air) is left to the method's frames on the
    :attr:`~segue.synthesis.settings.StepSettings.seam_free` seconds next to it, so that it leaves or arrives at
    the seam's velocity. A foot resting flat at seam ``B`` in the data while its cycle would roll it onto the toe
    before (the rear foot of a stance the walk comes to) stays flat until ``B``.

    Parameters
    ----------
    plan : StepPlan
        The plan.
    gap : GapWindow
        The gap (the method's frames).
    rests : tuple of FootRest
        How the left and right foot rest (:func:`foot_rests`).
    settings : StepSettings
        Lift and ``seam_free``.
    seen_lift : float
        The highest ankle lift (H) the known frames show: no swing lifts less (:func:`swing_height`).
    flat_at_end : ndarray of bool, shape (2,)
        Whether the left and right foot rest flat (heel and toe in contact) at seam ``B``.

    Returns
    -------
    targets : dict of str to FootTargets
        Per foot, world goals of every frame of the window.
    contact : ndarray of bool, shape (N, 2)
        The frames each foot rests (cycle phase up to the duty).
    """
    count, phase = gap.count, plan.phase
    free = max(1, round(settings.seam_free * gap.motion.fps))
    targets, contact = {}, np.zeros((count, len(FEET)), dtype=bool)
    for side, (foot, leg) in enumerate(zip(FEET, gap.legs)):
        parity = int(plan.index[plan.foot == side][0] % 2)
        k = 2 * np.floor((phase - parity) / 2.0) + parity  # the foot's latest plant index <= φ
        c = WALKING.template_phase(phase - k, plan.duty)
        if flat_at_end[side] and c[-1] <= WALKING.duty + 1e-9:
            c = np.where(k == k[-1], np.minimum(c, WALKING.flat_until), c)
        positions, rotations = np.zeros((count, 3)), np.zeros((count, 4))
        for cycle in np.unique(k):
            frames = np.flatnonzero(k == cycle)
            a = (_seam_anchor(gap, 0, side, float(c[0])) if phase[0] > cycle + 1e-9 else
                 _plant_anchor(plan, gap, side, cycle, rests[side], settings, 0.0))
            b = (_seam_anchor(gap, count - 1, side, float(c[-1])) if phase[-1] < cycle + 2 - 1e-9 else
                 _plant_anchor(plan, gap, side, cycle + 2, rests[side], settings, 2.0))
            positions[frames], rotations[frames] = _cycle_goals(c[frames], a, b, rests[side].toe, gap.scene,
                                                                settings, seen_lift)
        contact[:, side] = c <= WALKING.duty + 1e-9
        planted = np.ones(count, dtype=bool)
        for frame, near in ((0, slice(1, 1 + free)), (count - 1, slice(count - 1 - free, count - 1))):
            positions[frame], rotations[frame] = gap.pose.points[frame, leg.end], gap.pose.rotations[frame, leg.end]
            if not 0.0 <= c[frame] <= WALKING.flat_until:
                planted[near] = False
        targets[foot] = FootTargets(planted, positions, rotations)
    return targets, contact


def pelvis_bob(plan: StepPlan, step_length: float, fps: float, settings: StepSettings) -> np.ndarray:
    """The pelvis's vertical bob ``(N,)`` (H) over a gap: ``-A cos 2πφ`` (lowest at touchdown, highest in single
    support) minus its straight line from seam to seam, faded in and out over
    :attr:`~segue.synthesis.settings.StepSettings.seam_taper`; ``A`` is ``bob`` times the step length (H)."""
    count = len(plan.phase)
    bob = -settings.bob * step_length * np.cos(2.0 * np.pi * plan.phase)
    s = np.linspace(0.0, 1.0, count)
    time = np.arange(count) / fps
    reach = max(settings.seam_taper, 1e-9)
    taper = smootherstep(time / reach) * smootherstep((time[-1] - time) / reach)
    return (bob - ((1.0 - s) * bob[0] + s * bob[-1])) * taper


@dataclass(frozen=True, eq=False)
class GapSteps:
    """The footsteps planned for a gap's frames ``A..B`` (``N`` frames).

    Attributes
    ----------
    plan : StepPlan
        The steps.
    targets : dict of str to FootTargets
        Per foot, the ankle's world goals on every frame (:func:`foot_goals`).
    contacts : ndarray of bool, shape (N, 2)
        The frames each foot (left, right) rests on.
    body_offset : ndarray, shape (N, 3)
        World translation of the body (the pelvis's bob), file units; zero at the seams.
    """

    plan: StepPlan
    targets: dict[str, FootTargets]
    contacts: np.ndarray
    body_offset: np.ndarray


def plan_gap_steps(motion: Motion, gap: GapWindow, context: tuple[int, int], settings: StepSettings,
                   contacts: ContactSettings) -> GapSteps | None:
    """The footsteps of a gap the body travels over (module docstring), or None where the planner declines.

    Parameters
    ----------
    motion : Motion
        The motion with the gap filled by a method (a blend): only the known frames ``context[0]..A`` and
        ``B..context[1]`` and the method's pelvis path, headings and seam feet are read.
    gap : GapWindow
        The gap's frames ``A..B``.
    context : tuple of int
        The first and the last known frame around the gap, inclusive.
    settings : StepSettings
        The planner's settings.
    contacts : ContactSettings
        How the known frames' contacts are detected.

    Returns
    -------
    GapSteps or None
    """
    character, fps = gap.character, motion.fps
    if (gap.count - 1) / fps < settings.shortest or any(leg.tip is None or leg.end >= motion.skeleton.num_joints
                                                        for leg in gap.legs):
        return None
    start, end = gap.start, gap.start + gap.count - 1
    known = KnownFrames.of(motion, start, end, context, character, contacts, settings)
    if known.flight_near_seams(round(settings.flight_window * fps)):
        return None
    path = character.scene.ground(gap.pose.positions[:, gap.body.pelvis]) / character.scene.height
    headings = known.facing.pose_headings(gap.pose.rotations)
    before, after = slice(0, known.before), slice(known.before, None)
    tail = path[-1] - path[-min(4, len(path))]
    gaits = (seam_gait(known.feet[before], known.pelvis[before], known.contacts[before], fps, after=False),
             seam_gait(known.feet[after], known.pelvis[after], known.contacts[after], fps, after=True, direction=tail,
                       speed=np.linalg.norm(tail) * fps / max(min(4, len(path)) - 1, 1)))
    if _declined(gaits, settings):
        return None
    lateral = _lateral(known, gap, gaits, headings[0], settings)
    plan = plan_steps(path, headings, fps, gaits[0], gaits[1], lateral, settings)
    if plan is None or (plan.touchdowns == 0 and plan.expected < settings.min_steps):
        return None
    targets, resting = foot_goals(plan, gap, foot_rests(known, character), settings, _seen_lift(known, gap, fps),
                                  known.flat[known.before])
    lengths = [g.step_length for g in gaits if np.isfinite(g.step_length)]
    travelled = np.linalg.norm(np.diff(path, axis=0), axis=-1).sum()
    step_length = float(np.mean(lengths)) if lengths else travelled / max(plan.phase[-1] - plan.phase[0], 1e-9)
    lift = pelvis_bob(plan, min(step_length, 1.0), fps, settings) * character.scene.height
    return GapSteps(plan, targets, resting, lift[:, None] * character.scene.up)


def _declined(gaits: tuple[SeamGait, SeamGait], settings: StepSettings) -> bool:
    """Whether the seams ask for no steps: a seam runs, or has no foot on the ground, or the feet stay (both rest
    at each seam, each on one place at both: the pelvis may move over them, as it does sitting down, bowing or
    swaying, but the body goes nowhere on foot)."""
    start, end = gaits
    if np.nanmax([start.speed, end.speed]) > settings.run_speed:
        return True
    if not (start.planted.any() and end.planted.any()):
        return True
    in_place = np.linalg.norm(start.feet - end.feet, axis=-1) <= settings.same_plant
    return bool(start.planted.all() and end.planted.all() and in_place.all())


def _lateral(known: KnownFrames, gap: GapWindow, gaits: tuple[SeamGait, SeamGait], heading: float,
             settings: StepSettings) -> np.ndarray:
    """Signed distances ``(2,)`` (H) of the left and right foot's plants to the side of the pelvis's path: half
    the seams' double-support width where they show one (else ``half_width``), each foot on its hip's side at
    seam ``A`` (the body's ``heading`` there)."""
    widths = [abs(float((gait.feet[0] - gait.feet[1]) @ _side(known.headings[row]))) / 2.0
              for gait, row in zip(gaits, (known.before - 1, known.before)) if gait.planted.all()]
    half = float(np.mean(widths)) if widths else settings.half_width
    hips = gap.scene.ground(gap.hips[0] - gap.pose.positions[0, gap.body.pelvis])  # (2, 2)
    return np.where(hips @ _side(heading) >= 0, half, -half)


def _seen_lift(known: KnownFrames, gap: GapWindow, fps: float) -> float:
    """The highest ankle lift above its resting height (H) the known frames within a second of a seam show."""
    scene, start, end = gap.scene, gap.start, gap.start + gap.count - 1
    heights = scene.height_of(known.pose.points[:, [leg.end for leg in gap.legs]]) / scene.height  # (K, 2)
    near = (known.frames >= start - fps) & (known.frames <= end + fps)
    seen = 0.0
    for side in range(len(FEET)):
        down = known.contacts[:, side]
        free = near & ~down
        if down.any() and free.any():
            seen = max(seen, float(heights[free, side].max() - np.median(heights[down, side])))
    return seen


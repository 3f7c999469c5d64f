"""The tunable values of the feet layer: contact detection, the limb solver and planting, with today's defaults.

Each is a frozen dataclass passed to the function that uses it (``settings=``); change a value with
:func:`dataclasses.replace`, e.g. ``replace(ContactSettings(), height=0.03)``. Lengths are fractions of the body
height ``H`` (:attr:`segue.character.Scene.height`) or of a leg's length, times in seconds, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np

from ..character.scene import REFERENCE_HEIGHT_M


@dataclass(frozen=True)
class ContactSettings:
    """Thresholds and windows of contact detection (:mod:`segue.feet.detection`).

    A contact starts where a foot point is below both *enter* thresholds and lasts while it stays below the
    looser *exit* ones.

    Attributes
    ----------
    height : float
        Clearance (height above the local floor minus the point's resting height) below which a contact
        starts, body heights (0.02 H: 3.4 cm for a 1.7 m person).
    height_exit : float
        Clearance below which a contact continues, body heights (``>= height``).
    speed : float
        Horizontal speed below which a contact starts, body heights per second; also the speed below which a
        point counts as slow when the local floor and its resting height are estimated.
    speed_exit : float
        Horizontal speed below which a contact continues, body heights per second (``>= speed``).
    min_duration : float
        Contacts shorter than this are dropped, seconds.
    max_gap : float
        Gaps shorter than this between two contacts of a point are closed, seconds.
    floor_window : float
        Half-width of the window of the local floor, seconds.
    smoothing : float
        Length of the Savitzky–Golay window of the speed, seconds.
    """

    height: float = 0.02
    height_exit: float = 0.035
    speed: float = 0.15
    speed_exit: float = 0.3
    min_duration: float = 0.08
    max_gap: float = 0.05
    floor_window: float = 1.0
    smoothing: float = 1.0 / 15.0

    def __post_init__(self) -> None:
        if not (0 < self.height <= self.height_exit and 0 < self.speed <= self.speed_exit):
            raise ValueError("contact thresholds: need 0 < height <= height_exit and 0 < speed <= speed_exit")


@dataclass(frozen=True)
class SoleContactSettings:
    """When a part of a sole bears weight (:func:`segue.feet.detection.sole_contacts`): thresholds in body heights
    ``H``, speeds in body heights per second, times in seconds.

    Attributes
    ----------
    height, height_exit : float
        Clearance of the part's lowest point (height above the local floor minus the part's resting height)
        below which a contact starts / goes on.
    speed, speed_exit : float
        Horizontal speed of the part's slowest point (the heel a foot rolls on, the ball it pivots on) below which
        a contact starts / goes on.
    smoothing : float
        Savitzky–Golay window of the speed.
    floor_window : float
        The local floor is the median, over the frames within this of a frame, of the lowest slow sole point
        (it follows steps and platforms; a foot in the air does not lower it, nor a toe poking through the floor
        for a few frames).
    min_duration : float
        Contacts shorter than this are dropped.
    flat : float
        A foot whose heel pad and forefoot lie within this of each other is flat: one part on the ground puts
        the other on it too.
    """

    height: float = 0.02
    height_exit: float = 0.035
    speed: float = 0.5
    speed_exit: float = 1.0
    smoothing: float = 1.0 / 15.0
    floor_window: float = 1.0
    min_duration: float = 0.05
    flat: float = 0.01

    def __post_init__(self) -> None:
        if not (0 < self.height <= self.height_exit and 0 < self.speed <= self.speed_exit):
            raise ValueError("sole contact thresholds: need 0 < height <= height_exit and 0 < speed <= speed_exit")


@dataclass(frozen=True)
class LimbSettings:
    """The tunable values of the analytic limb solver (:func:`segue.feet.ik.solve_limb`).

    Attributes
    ----------
    reach_margin : float
        Fraction ``m`` of the limb's reach the end always stays short of full extension.
    softness : float
        Width ``s`` of the soft zone before that, a fraction of the reach: targets farther than
        ``(1 − m − s)·reach`` and than the source's own hip–end distance are pulled back smoothly (0: a hard
        stop at ``(1 − m)·reach``).
    backward_slack : float
        How much farther than the source a knee that bends backwards there may bend backwards, radians (5°);
        a target that asks for more turns the knee's span to the anatomical side.
    continuity_weight : float
        On frames without a feasible swivel, the radians of excess over the joint limits that one radian of
        swivel away from the previous frame's counts as, so the least violating swivel follows the previous one
        instead of hopping between near-equal minima.
    """

    reach_margin: float = 1e-6
    softness: float = 0.01
    backward_slack: float = float(np.radians(5.0))
    continuity_weight: float = 0.1

    def __post_init__(self) -> None:
        margin, softness = self.reach_margin, self.softness
        if not (0.0 < margin < 0.5 and 0.0 <= softness < 0.5 and margin + softness < 0.5):
            raise ValueError(
                f"reach_margin must lie in (0, 0.5) and softness in [0, 0.5), together below 0.5; "
                f"got {margin} and {softness}"
            )


@dataclass(frozen=True)
class PlantSettings:
    """The tunable values of planting feet (:func:`segue.feet.planting.plant_feet`, :func:`segue.feet.cleanup`).

    The plants of a clip's own contacts (:func:`segue.feet.planting.pin_targets`) hold what slides and release
    in the air (``docs/contacts.md``, *Footskate cleanup*): the fields from ``flat_clearance`` on. The values were
    tuned on the 26 clips of ``../shared/mocap`` (``docs/benchmarks.md``).

    Attributes
    ----------
    blend_seconds : float
        Time over which corrections fade in and out at the ends of each plant, seconds (the goal weights that
        move the body, and the goals of feet without a swing clock); a clocked release carries the slope of a
        correction out over this time.
    reach_margin : float
        The body keeps goals within ``(1 − reach_margin)`` of the leg's length (or within the source's own
        distance, if larger).
    reach_softness : float
        Width, as a fraction of the leg's length, of the band below that limit in which goals farther than the
        source's start moving the body, eased.
    straight_margin : float
        A planted leg is kept this fraction of its length short of full extension, where the knee angle is
        hypersensitive to the goal (``θ ∝ √(length − distance)``); it fades in with the goal's weight and with
        the size of the plant's correction (in full from this fraction of the leg's length), so a foot already
        at its goal keeps its leg.
    limb : LimbSettings
        The solver's settings for the legs (its own soft limit is switched off: goals arrive eased).
    flat_clearance : tuple of float
        Clearances ``(c0, c1)`` of a foot's higher contact point, body heights, between which a plant lets go of
        the foot's height, pitch and roll: below ``c0`` (8.5 mm at 1.7 m) it holds them, above ``c1`` (5.1 cm) the
        foot rolls as captured.
    tilt_taper : float
        Time over which that hold fades in after a plant's first frame and out before its last, seconds (not at
        the clip's ends): at a plant's ends the foot is as captured but for its ground position and heading.
    max_turn : float
        Largest turn about the up axis a plant gives a foot to hold its heading, radians (30°), eased
        (``tanh``): a twist of a few degrees on the floor is removed, a pivot goes on about the held point.
    roll_clearance : float
        How much higher than the toe (relative to their resting levels) the heel must be, body heights (1 cm at
        1.7 m), for the foot to stand on its toe (rolling off at a plant's end, or turning on the toe): the toe is
        held then, the heel rises.
    pivot_ratio, pivot_travel : float
        A plant whose source heel travels on the ground more than ``pivot_ratio`` times as far as its toe, and
        more than ``pivot_travel`` body heights (5 cm at 1.7 m), over the frames where both are held turns on
        its toe (:func:`segue.feet.planting.turns_on_toe`): it holds the toe and lets the heel swing.
    swing_seconds : float
        Longest time over which a released correction is made up (across the swing to the foot's next plant,
        where that is nearer), seconds.
    lifted : float
        Clearance of a foot's lowest point from which its swing clock runs at full rate, body heights (twice
        the skating ratio's 5 cm band at 1.7 m): the catch-up happens above it.
    floor_rate : float
        Rate of the swing clock, relative to full, while the foot is on the floor (the catch-up never stops).
    """

    blend_seconds: float = 0.15
    reach_margin: float = 0.01
    reach_softness: float = 0.05
    straight_margin: float = 2e-3
    limb: LimbSettings = field(default_factory=LimbSettings)
    flat_clearance: tuple[float, float] = (0.005, 0.03)
    tilt_taper: float = 0.2
    max_turn: float = float(np.radians(30.0))
    roll_clearance: float = 0.006
    pivot_ratio: float = 2.0
    pivot_travel: float = 0.03
    swing_seconds: float = 0.5
    lifted: float = 0.1 / REFERENCE_HEIGHT_M
    floor_rate: float = 0.05

    def __post_init__(self) -> None:
        if not self.blend_seconds >= 0:
            raise ValueError(f"blend must be >= 0 seconds, got {self.blend_seconds}")
        low, high = self.flat_clearance
        if not (0 <= low < high and self.tilt_taper >= 0 and self.max_turn > 0 and self.roll_clearance >= 0):
            raise ValueError("plant holds: need 0 <= flat_clearance[0] < flat_clearance[1], tilt_taper >= 0, "
                             "max_turn > 0 and roll_clearance >= 0")
        if not (self.swing_seconds > 0 and self.lifted > 0 and 0 < self.floor_rate <= 1):
            raise ValueError("releases: need swing_seconds > 0, lifted > 0 and 0 < floor_rate <= 1")


Settings = TypeVar("Settings", ContactSettings, LimbSettings, PlantSettings)


def with_overrides(kind: type[Settings], settings: Settings | None = None, **values: float | None) -> Settings:
    """Settings with some fields replaced: the keyword arguments of the entry points that predate the settings
    (``detect_contacts(height=…)``, ``solve_limb(softness=…)``, ``plant_feet(reach_margin=…)``) go through here.

    Parameters
    ----------
    kind : type
        :class:`ContactSettings`, :class:`LimbSettings` or :class:`PlantSettings`.
    settings : optional
        The settings to start from; default ``kind()``.
    **values : float or None
        Fields to replace; a None value keeps the field.

    Returns
    -------
    The settings, of type ``kind``.
    """
    settings = kind() if settings is None else settings
    given = {name: value for name, value in values.items() if value is not None}
    return replace(settings, **given) if given else settings


@dataclass(frozen=True)
class LiftSettings:
    """How feet moving fast low over the floor are lifted (:func:`segue.feet.lifting.lift_low_feet`).

    Attributes
    ----------
    height : float
        Clearance of a foot's toe above its resting level below which a fast foot is lifted, and to which, body
        heights (5.5 cm at 1.7 m: above the skating ratio's 5 cm band, :mod:`segue.metrics.skating`).
    speed : float
        Ground speed of a foot's toe above which a low foot is lifted, body heights per second (0.45 m/s at
        1.7 m: below the skating ratio's 0.5 m/s) ...
    average_seconds : float
        ... where its moving average over this time is too (the skating ratio's 0.25 s): a brief shuffle of the
        toe stays.
    rise_seconds : float
        Time over which a lift rises before the fast frames and comes down after them, seconds.
    seam_seconds : float
        Time over which the largest lift allowed grows from zero at a frame that may not change (a seam).
    release_seconds : float
        Time over which the largest lift allowed grows from zero next to a frame a foot is held on (a plant's
        release).
    passes : int
        Most lifting passes, each measuring the result of the one before (the first that finds nothing to lift
        ends them).
    context_seconds : float
        Time on either side of the new frames of a gap that its lift measures, seconds
        (:func:`segue.synthesis.support.lift_gap_feet`): the feet's floor, resting levels and speeds at the seams
        are read on these frames (the contact detection's floor window), so the lift's cost grows with the new
        frames, not with the clip.
    """

    height: float = 0.055 / REFERENCE_HEIGHT_M
    speed: float = 0.45 / REFERENCE_HEIGHT_M
    average_seconds: float = 0.25
    rise_seconds: float = 0.25
    seam_seconds: float = 0.3
    release_seconds: float = 0.07
    passes: int = 3
    context_seconds: float = 1.0

"""The tunable values of the feet layer: contact detection, the limb solver and planting, with today's defaults.

Each is a frozen dataclass passed to the function that uses it (``settings=``); change a value with
:func:`dataclasses.replace`, e.g. ``replace(ContactSettings(), height=0.03)``. Lengths are fractions of the body
height ``H`` (:attr:`segue.character.Scene.height`) or of a leg's length, times in seconds, angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TypeVar

import numpy as np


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

    Attributes
    ----------
    blend_seconds : float
        Time over which corrections fade in and out at the ends of each plant, seconds.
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
    """

    blend_seconds: float = 0.15
    reach_margin: float = 0.01
    reach_softness: float = 0.05
    straight_margin: float = 2e-3
    limb: LimbSettings = field(default_factory=LimbSettings)

    def __post_init__(self) -> None:
        if not self.blend_seconds >= 0:
            raise ValueError(f"blend must be >= 0 seconds, got {self.blend_seconds}")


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

"""The gait cycle of a walking foot: what one foot does from a touchdown to its next, measured on captured walks.

A foot's cycle spans two steps of the gait phase: it touches down at cycle phase ``c = 0``, rests flat, lifts its
heel, leaves the ground with its toe at the *toe-off* ``c = D`` (the duty), swings, and touches down again at
``c = 2``; the other foot touches down at ``c = 1``. A cycle resting ``D`` steps reads the templates at template
phases (:meth:`GaitCycle.template_phase`): its stance ``[0, D]`` stretched onto the template's ``[0,
GaitCycle.duty]`` and its swing ``[D, 2]`` onto ``[GaitCycle.duty, 2]``, so that toe-offs meet.

:data:`WALKING` holds the templates segue steps with: the means of six captured walks (Bandai normal ×2 and
elderly, CMU, GAMES-105, iClone-CMU), which :func:`measure_gait_cycle` measures (``docs/transitions.md``,
*Footsteps*, gives the numbers).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..character.character import Character
from ..character.scene import Scene
from ..kinematics.forward import WorldPose
from ..model.contacts import FEET
from ..model.intervals import intervals
from ..model.motion import Motion
from ..model.rotation import quat_from_axis_angle, quat_mul, quat_rotate
from .detection import detect_contacts

#: the cycle phases ``(21,)`` the templates are sampled at: ``0, 0.1, …, 2`` steps after the foot's touchdown.
CYCLE_PHASES = np.linspace(0.0, 2.0, 21)


@dataclass(frozen=True, eq=False)
class GaitCycle:
    """The gait cycle of one foot, sampled at :data:`CYCLE_PHASES` (template phases, module docstring).

    Attributes
    ----------
    progress : numpy.ndarray, shape (21,)
        The ankle's progress along the ground from its plant to its next one, a share of the stride (0 resting,
        1 at the next touchdown).
    lift : numpy.ndarray, shape (21,)
        The ankle's height above its lowest over the cycle, a share of its range (1 at the swing's top).
    pitch : numpy.ndarray, shape (21,)
        The foot's pitch from its resting orientation, degrees, toes up positive: toes up at the heel strike,
        flat, toes down at the toe-off, up again before the next heel strike.
    duty : float
        The template phase of the toe-off: the steps the foot rests.
    stride : float
        The distance between the cycle's two plants, body heights (the pitch is that of a stride this long).
    flat_until : float
        The cycle phase until which the foot rests flat: it neither rises nor turns before.
    """

    progress: np.ndarray
    lift: np.ndarray
    pitch: np.ndarray
    duty: float
    stride: float
    flat_until: float = 0.75

    def template_phase(self, c: np.ndarray, duty: float) -> np.ndarray:
        """The template phases of cycle phases ``c`` (any shape) of a cycle resting ``duty`` steps (module
        docstring)."""
        c = np.asarray(c, dtype=float)
        return np.where(c <= duty, c * self.duty / duty, self.duty + (c - duty) * (2.0 - self.duty) / (2.0 - duty))


#: the gait cycle of walking (module docstring): :func:`measure_gait_cycle` of six captured walks, its progress
#: clipped to ``[0, 1]``, rounded.
WALKING = GaitCycle(
    progress=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.002, 0.004, 0.011, 0.028, 0.07, 0.148, 0.245, 0.354,
                       0.477, 0.615, 0.761, 0.884, 0.954, 1.0]),
    lift=np.array([0.05, 0.03, 0.02, 0.01, 0.0, 0.0, 0.0, 0.0, 0.01, 0.08, 0.22, 0.48, 0.77, 0.98, 0.98, 0.74, 0.39,
                   0.15, 0.14, 0.11, 0.05]),
    pitch=np.array([9.0, 3.0, 2.0, 1.0, 1.0, 1.0, 1.0, 0.0, -2.0, -7.0, -16.0, -35.0, -47.0, -44.0, -42.0, -30.0,
                    -13.0, 6.0, 22.0, 23.0, 9.0]),
    duty=1.1,
    stride=0.85,
)


def cycle_value(table: np.ndarray, c: np.ndarray) -> np.ndarray:
    """A template (:attr:`GaitCycle.progress`, ``lift`` or ``pitch``, ``(21,)``) at template phases ``c`` (any
    shape), clipped to ``[0, 2]``."""
    return np.interp(np.clip(c, 0.0, 2.0), CYCLE_PHASES, table)


def pitched(rotations: np.ndarray, degrees: np.ndarray, toe: np.ndarray, scene: Scene) -> np.ndarray:
    """Ankle world rotations turned toes up about the foot's horizontal side axis.

    Parameters
    ----------
    rotations : numpy.ndarray, shape (N, 4)
        Ankle world rotations, unit quaternions.
    degrees : numpy.ndarray, shape (N,)
        The pitch to add, degrees, toes up positive.
    toe : numpy.ndarray, shape (3,)
        The toe point in the ankle's frame (file units): its ground direction is the foot's forward.
    scene : Scene
        The up axis.

    Returns
    -------
    numpy.ndarray, shape (N, 4)
        Turned about ``forward × up``.
    """
    forward = scene.horizontal(quat_rotate(rotations, toe))
    forward = forward / np.maximum(np.linalg.norm(forward, axis=-1, keepdims=True), 1e-12)
    return quat_mul(quat_from_axis_angle(np.cross(forward, scene.up), np.radians(degrees)), rotations)


def measure_gait_cycle(motions: Sequence[Motion]) -> GaitCycle:
    """The gait cycle of captured walks: each clip's mean over its complete foot cycles (touchdown to touchdown,
    the phase from the alternating touchdowns of both feet, stance and swing aligned at the toe-off onto
    :data:`WALKING`'s duty), then the mean over the clips.

    Parameters
    ----------
    motions : sequence of Motion
        Walks (any rate, skeleton and units; each needs a body map).

    Returns
    -------
    GaitCycle
        Progress as measured (not clipped), lift as a share of its range, pitch in degrees; ``duty`` the mean
        template phase at which the cycles' toes leave (before alignment), ``stride`` their mean (body heights).
    """
    per_clip = [cycles for motion in motions if len(cycles := _clip_cycles(motion))]
    means = np.mean([np.mean(cycles, axis=0) for cycles in per_clip], axis=0)
    lift = means[:, 1] - means[:, 1].min()
    return GaitCycle(means[:, 0], lift / lift.max(), means[:, 2], float(means[0, 3]), float(means[0, 4]))


def _clip_cycles(motion: Motion) -> np.ndarray:
    """Every complete foot cycle of one clip ``(C, 21, 5)``: progress, ankle lift (body heights above its
    resting height), pitch (degrees), and the cycle's toe-off phase and stride (repeated along the phases)."""
    character = Character.of(motion)
    scene, legs = character.scene, character.body("the gait cycle").legs
    points = WorldPose.of(motion).points
    contacts = detect_contacts(motion, character=character, positions=points).feet
    downs = sorted(a for side in range(len(FEET)) for a, _ in intervals(contacts[:, side]) if a > 0)
    phase = np.interp(np.arange(motion.num_frames), downs, np.arange(len(downs)), left=np.nan, right=np.nan)
    found = []
    for side, leg in enumerate(legs):
        ankle, toe = points[:, leg.end], points[:, leg.tip]
        rest = [np.percentile(scene.height_of(p[contacts[:, side]]), 10) for p in (ankle, toe)]
        plants = [r for r in intervals(contacts[:, side]) if r[0] > 0 and r[1] < motion.num_frames]
        for (a, b), (a2, b2) in itertools.pairwise(plants):
            span = np.arange(a, a2 + 1)
            cycle = phase[span] - phase[a]
            if not np.isfinite(cycle).all() or not 1.5 <= cycle[-1] <= 2.5:
                continue
            cycle = cycle * 2.0 / cycle[-1]
            off = float(cycle[b - a])
            aligned = WALKING.template_phase(cycle, off)
            here, there = (np.median(scene.ground(ankle[lo:hi]), axis=0) for lo, hi in ((a, b), (a2, b2)))
            step = there - here
            along = (scene.ground(ankle[span]) - here) @ step / (step @ step)
            reach = np.linalg.norm(toe[span] - ankle[span], axis=-1)
            tilt = np.degrees(np.arcsin((scene.height_of(toe[span]) - scene.height_of(ankle[span])) / reach))
            rest_tilt = np.degrees(np.arcsin((rest[1] - rest[0]) / np.median(reach)))
            lift = (scene.height_of(ankle[span]) - rest[0]) / scene.height
            sampled = [np.interp(CYCLE_PHASES, aligned, values) for values in (along, lift, tilt - rest_tilt)]
            constant = [np.full(len(CYCLE_PHASES), value) for value in (off, np.linalg.norm(step) / scene.height)]
            found.append(np.stack(sampled + constant, axis=1))
    return np.array(found)

"""The tunable values of the character layer: how the body map's geometric fallback reads a skeleton.

A frozen dataclass passed to :func:`segue.character.bodymap.find_body_map` and
:func:`segue.character.bodymap.find_by_geometry` (``settings=``), with today's values as defaults; change a value
with :func:`dataclasses.replace`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BodyMapSettings:
    """How the geometric fallback of the body map (:func:`segue.character.bodymap.find_by_geometry`) looks.

    Attributes
    ----------
    straight : float
        How far off the line of a limb segment a joint splitting it may lie, in every frame looked at, as a
        fraction of the segment's length (twist and split bones lie on it; a knee or elbow bends away from it).
    geometry_frames : int
        Frames of a motion looked at, evenly spaced.
    """

    straight: float = 0.03
    geometry_frames: int = 40


@dataclass(frozen=True)
class SoleSettings:
    """Body proportions of the soles (:mod:`segue.character.sole`): fractions of the body height ``H`` or of the
    foot length.

    Attributes
    ----------
    foot_length : float
        Heel → toe tip, body heights (0.152: 26 cm at 1.7 m).
    heel_back : float
        Share of the foot length behind the ankle joint centre (the heel, 0.22).
    ball : float
        The ball (metatarso-phalangeal joints) ahead of the heel, share of the foot length, where the rig has
        no toe joint.
    width : float
        Width of the sole at the ball, body heights (0.055: 9.4 cm at 1.7 m).
    heel_width, tip_width : float
        Width of the heel and of the line through the toe tips, shares of the ball's width.
    tip_range : tuple of float
        A toe End Site (or a joint below the toe) is the toe tip when, on the frames the foot is flat, it lies
        within this range of the proportional distance ahead of the ankle (``(1 − heel_back) · foot_length``),
        at least ``min_toe`` ahead of the ball and at most ``tip_height`` above the sole; else the tip is
        placed by the proportions.
    tip_height, min_toe : float
        See ``tip_range``, body heights; a tip placed by proportions also lies ``min_toe`` ahead of the ball.
    flat_clearance : float
        A foot is flat on the frames where its ankle and its toe both lie within this of their resting heights
        (their 5th percentiles over the frames), body heights: the frames the soles are fitted on.
    frames : int
        Frames of a motion the soles are fitted on at most, evenly spaced.
    """

    foot_length: float = 0.152
    heel_back: float = 0.22
    ball: float = 0.73
    width: float = 0.055
    heel_width: float = 0.7
    tip_width: float = 0.7
    tip_range: tuple[float, float] = (0.7, 1.3)
    tip_height: float = 0.02
    min_toe: float = 0.02
    flat_clearance: float = 0.02
    frames: int = 400

"""Scene facts inferred from the data: up axis, floor, body height, units and facing direction.

Conventions: the world up axis is one of the coordinate axes, with a sign (``+Y`` for most BVH files, ``+Z``
for some Blender exports); heights are measured along it from the floor. The ground plane is spanned by the
other two axes. Distances stay in file units; thresholds elsewhere in segue are fractions of the body
height (``Scene.height``), never raw centimetres. Every fact can be overridden.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.forward import WorldPose
from ..model.motion import Motion
from ..model.rotation import quat_from_axis_angle
from ..model.skeleton import Skeleton
from .bodymap import BodyMap, BodyMapError, find_body_map

#: metres per file unit of the units segue recognises; ``cmu`` is the CMU/ASF unit of the cgspeed BVH
#: conversions (about 5.64 cm).
UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0564}


#: stature assumed when guessing units and when quoting results for "a 1.7 m person".
REFERENCE_HEIGHT_M = 1.7


AXIS_NAMES = "XYZ"


@dataclass(frozen=True)
class Scene:
    """Facts about where and how big the character is.

    Attributes
    ----------
    up_axis : int
        Index of the world up axis (0, 1, 2 for X, Y, Z).
    up_sign : float
        +1 or -1 (up is ``up_sign`` times that axis).
    floor : float
        Height of the floor along the up direction, file units.
    height : float
        Body height (stature) ``H``, file units: the unit of every threshold.
    unit : str
        The guessed or given unit name (a key of :data:`UNITS`).
    forward : numpy.ndarray, shape (3,)
        Unit horizontal vector, the facing direction at the first frame.
    """

    up_axis: int
    up_sign: float
    floor: float
    height: float
    unit: str
    forward: np.ndarray

    @property
    def up(self) -> np.ndarray:
        """The up vector ``(3,)``."""
        vector = np.zeros(3)
        vector[self.up_axis] = self.up_sign
        return vector

    @property
    def up_name(self) -> str:
        """The up direction as text: ``'+Y'``, ``'-Z'`` …"""
        return ("+" if self.up_sign > 0 else "-") + AXIS_NAMES[self.up_axis]

    @property
    def metres_per_unit(self) -> float:
        """Metres per file unit, by the guessed or given unit."""
        return UNITS[self.unit]

    @property
    def ground_axes(self) -> tuple[int, int]:
        """The two axes spanning the ground plane, in cyclic order after the up axis."""
        return (self.up_axis + 1) % 3, (self.up_axis + 2) % 3

    def height_of(self, points: np.ndarray) -> np.ndarray:
        """Heights above the floor of points.

        Parameters
        ----------
        points : array_like, shape (..., 3)
            World positions, file units.

        Returns
        -------
        numpy.ndarray, shape (...)
            File units.
        """
        return np.asarray(points)[..., self.up_axis] * self.up_sign - self.floor

    def ground(self, points: np.ndarray) -> np.ndarray:
        """Ground-plane coordinates of points (their projection on the floor).

        Parameters
        ----------
        points : array_like, shape (..., 3)
            World points to project, file units.

        Returns
        -------
        numpy.ndarray, shape (..., 2)
            Coordinates along :attr:`ground_axes`, file units.
        """
        return np.asarray(points)[..., list(self.ground_axes)]

    def horizontal(self, vectors: np.ndarray) -> np.ndarray:
        """Vectors with their up component removed.

        Parameters
        ----------
        vectors : array_like, shape (..., 3)
            World vectors.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
        """
        vectors = np.array(vectors, dtype=float)
        vectors[..., self.up_axis] = 0.0
        return vectors

    def vertical(self, vectors: np.ndarray) -> np.ndarray:
        """The up components of vectors (what :meth:`horizontal` removes).

        Parameters
        ----------
        vectors : array_like, shape (..., 3)
            World vectors.

        Returns
        -------
        numpy.ndarray, shape (..., 3)
            Zero but along the up axis.
        """
        vectors = np.asarray(vectors, dtype=float)
        return vectors - self.horizontal(vectors)

    def headings(self, vectors: np.ndarray) -> np.ndarray:
        """The directions of vectors on the ground, as angles about the positive up *axis* (not its sign) from the
        first ground axis towards the second (:attr:`ground_axes`), the angles :meth:`yaw` turns by.

        Parameters
        ----------
        vectors : array_like, shape (..., 3)
            World vectors.

        Returns
        -------
        numpy.ndarray, shape (...)
            Radians in ``[-π, π]``.
        """
        vectors = np.asarray(vectors, dtype=float)
        g0, g1 = self.ground_axes
        return np.arctan2(vectors[..., g1], vectors[..., g0])

    def yaw(self, angle: np.ndarray) -> np.ndarray:
        """Rotations about the positive up axis: heading ``θ`` (:meth:`headings`) turned by ``δ`` is ``θ + δ``.

        Parameters
        ----------
        angle : array_like, shape (...)
            Radians.

        Returns
        -------
        numpy.ndarray, shape (..., 4)
            Unit quaternions ``(w, x, y, z)``.
        """
        axis = np.zeros(3)
        axis[self.up_axis] = 1.0
        return quat_from_axis_angle(axis, angle)

    def to_metres(self, value):
        """A length in file units, in metres (by the guessed unit).

        Parameters
        ----------
        value : float or numpy.ndarray
            File units.

        Returns
        -------
        float or numpy.ndarray
            Metres.
        """
        return value * self.metres_per_unit

    def as_dict(self) -> dict:
        """The facts as plain values for JSON (``segue info --json``).

        Returns
        -------
        dict
            ``up``, ``floor``, ``height``, ``unit``, ``height_m`` (metres), ``forward``.
        """
        return {
            "up": self.up_name,
            "floor": self.floor,
            "height": self.height,
            "unit": self.unit,
            "height_m": self.to_metres(self.height),
            "forward": [float(v) for v in self.forward],
        }


def parse_axis(text: str) -> tuple[int, float]:
    """An axis and its sign from text.

    Parameters
    ----------
    text : str
        ``'Y'``, ``'+y'``, ``'-Z'`` …

    Returns
    -------
    axis : int
        0, 1, 2 for X, Y, Z.
    sign : float
        +1 or -1.
    """
    cleaned = text.strip().upper()
    sign = -1.0 if cleaned.startswith("-") else 1.0
    cleaned = cleaned.lstrip("+-")
    if cleaned not in ("X", "Y", "Z"):
        raise ValueError(f"axis {text!r}: expected X, Y or Z with an optional sign, e.g. +Y")
    return AXIS_NAMES.index(cleaned), sign


def infer_scene(
    motion: Motion,
    body: BodyMap | None = None,
    *,
    up: str | None = None,
    height: float | None = None,
    unit: str | None = None,
    floor: float | None = None,
    sample: int = 400,
) -> Scene:
    """Infer the scene facts of a motion; every keyword overrides one fact.

    Up is the mean direction from the feet to the head (with a body map), else (not a human body) the axis
    along which the skeleton extends most in most frames, signed so that most joints lie above the root. The
    floor is the 5th percentile over frames of the lowest foot point. The height is the stature of the
    skeleton standing straight (:func:`_stature`), so that every clip of one skeleton gets the same, whether
    it walks, runs, jumps or sits; without a body map, the body's extent along up where it is tallest (95th
    percentile over frames). Units are guessed from the height (the unit that makes it closest to 1.7 m). A
    :class:`segue.character.Character` holds the scene it inferred; :meth:`segue.character.Character.scene_of`
    infers another clip's with its body map.

    Parameters
    ----------
    motion : Motion
        The clip.
    body : BodyMap, optional
        Its body map; default :func:`segue.character.bodymap.find_body_map` of the motion (None if it has none).
    up : str, optional
        The up axis, e.g. ``'+Y'``.
    height : float, optional
        The body height, file units.
    unit : str, optional
        A key of :data:`UNITS`.
    floor : float, optional
        The floor's height along up, file units.
    sample : int
        Frames used at most, evenly spaced.

    Returns
    -------
    Scene
    """
    frames = np.unique(np.linspace(0, motion.num_frames - 1, min(sample, motion.num_frames)).astype(int))
    if body is None:
        try:
            body = find_body_map(motion)
        except BodyMapError:
            body = None
    points = WorldPose.of(motion[frames]).points
    up_axis, up_sign = parse_axis(up) if up is not None else _up_direction(motion.skeleton, points, body)
    heights = points[..., up_axis] * up_sign
    lowest = heights[:, _foot_points(motion.skeleton, body, points.shape[1])].min(axis=1)  # per frame
    if floor is None:
        floor = float(np.percentile(lowest, 5))
    if height is None:
        if body is None:
            # The body's extent along up in the frames where it is tallest (95th percentile).
            height = float(np.percentile(heights.max(axis=1) - lowest, 95))
        else:
            height = _stature(motion, body, points, heights)
    if not (np.isfinite(height) and height > 0):
        raise ValueError("cannot infer the body height (the skeleton has no extent along the up axis): give it")
    if unit is None:
        unit = min(UNITS, key=lambda u: abs(np.log(height * UNITS[u] / REFERENCE_HEIGHT_M)))
    elif unit not in UNITS:
        raise ValueError(f"unit {unit!r}: expected one of {', '.join(UNITS)}")
    forward = _forward(points[0], body, up_axis, up_sign, motion)
    return Scene(up_axis, up_sign, floor, height, unit, forward)


def _up_direction(skeleton: Skeleton, points: np.ndarray, body: BodyMap | None) -> tuple[int, float]:
    """``(axis, sign)`` of up from world points ``(F, J + E, 3)``: the mean direction from the feet to the head
    with a body map, else the axis along which the skeleton extends most, signed so that most joints lie above
    the root."""
    if body is not None:
        feet = points[:, [body.left_leg.end, body.right_leg.end]].mean(axis=1)
        direction = (points[:, body.head] - feet).mean(axis=0)
        up_axis = int(np.argmax(np.abs(direction)))
        return up_axis, float(np.sign(direction[up_axis]) or 1.0)
    extent = np.median(points.max(axis=1) - points.min(axis=1), axis=0)
    up_axis = int(np.argmax(extent))
    root = points[:, skeleton.roots[0], up_axis]
    return up_axis, 1.0 if np.mean(points[..., up_axis] - root[:, None]) >= 0 else -1.0


def _foot_points(skeleton: Skeleton, body: BodyMap | None, count: int) -> list[int]:
    """The points the floor is read from: the feet's ankle and toe points and their End Sites with a body map,
    else all ``count`` points."""
    if body is None:
        return list(range(count))
    foot_points = [p for leg in body.legs for p in (leg.end, leg.tip) if p is not None]
    return foot_points + [skeleton.num_joints + e for e in range(skeleton.num_end_sites)
                          if skeleton.end_site_parents[e] in foot_points]


def _stature(motion: Motion, body: BodyMap, points: np.ndarray, heights: np.ndarray) -> float:
    """Standing height (file units) from bone lengths, not from any one pose (``points (F, P, 3)``: world
    positions with End Sites; ``heights (F, P)``: their heights along up).

    The chain from the top of the head (the End Site above the head, else the head joint) down the neck and
    spine to the pelvis, straightened (the sum of its bone lengths), plus the drop from the pelvis to the hip
    joints along the spine, plus the mean straightened leg from hip to ankle, plus the ankle's height above
    the sole (5th percentile over frames of its height above the lowest point of that foot); measured from
    the head joint, the sum is scaled by 1.08 for the head above it.
    """
    skeleton = motion.skeleton
    parents = np.concatenate((skeleton.parents, skeleton.end_site_parents))

    def straightened(bottom: int, top: int) -> float:
        length, point = 0.0, top
        while point != bottom:
            parent = parents[point]
            length += float(np.median(np.linalg.norm(points[:, point] - points[:, parent], axis=-1)))
            point = parent
        return length

    top = body.head_top if body.head_top is not None else body.head
    spine = np.asarray(points[:, body.chest] - points[:, body.pelvis], dtype=float)
    spine /= np.maximum(np.linalg.norm(spine, axis=-1, keepdims=True), 1e-300)
    legs = body.legs
    drop = np.mean([np.median(np.einsum("fi,fi->f", points[:, body.pelvis] - points[:, leg.upper], spine)) for leg in legs])
    leg_length = np.mean([straightened(leg.upper, leg.end) for leg in legs])
    ankle = []
    for leg in legs:
        foot = [leg.end] + ([leg.tip] if leg.tip is not None else [])
        foot += [skeleton.num_joints + e for e in np.flatnonzero(np.isin(skeleton.end_site_parents, foot))]
        ankle.append(np.percentile(heights[:, leg.end] - heights[:, foot].min(axis=1), 5))
    stature = straightened(body.pelvis, top) + max(float(drop), 0.0) + leg_length + float(np.mean(ankle))
    return stature * (1.08 if body.head_top is None else 1.0)


def _forward(points: np.ndarray, body: BodyMap | None, up_axis: int, up_sign: float, motion: Motion) -> np.ndarray:
    """Facing direction at the first frame: left-to-right hip axis crossed with up (else a ground axis)."""
    up = np.zeros(3)
    up[up_axis] = up_sign
    if body is not None:
        left = points[body.left_leg.upper] - points[body.right_leg.upper]
        forward = np.cross(left, up)
    else:
        forward = np.zeros(3)
    forward[up_axis] = 0.0
    norm = np.linalg.norm(forward)
    if norm < 1e-12:
        forward = np.zeros(3)
        forward[(up_axis + 2) % 3] = 1.0
        return forward
    return forward / norm


CM_PER_BODY_HEIGHT = 100.0 * REFERENCE_HEIGHT_M

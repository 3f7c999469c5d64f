"""Balance control (paper §2): support polygons, balance poses at key frames, displacement maps, ZMP.

Support polygon
---------------
The convex hull, in the ground plane (:meth:`segue.scene.Scene.ground`), of the support points of a frame: the
sole corners of each contacting foot and any user-given points (a hand on a table, a seat). A foot's sole is
built from its ankle and toe points (the body map's leg ``end`` and ``tip``, the contact points of
:mod:`segue.contacts`) and from the toe's far end: the heel lies ``HEEL_BACK`` body heights behind the ankle
along the foot's ground direction, and each of heel, ball and toe end gives two corners ``FOOT_WIDTH / 2``
body heights to either side. A heel contact supports on the heel corners, a toe contact on the ball and
toe-end corners. One point and a segment are valid polygons. The signed distance of a point to the polygon
is negative inside.

Balance pose (paper eq. 10)
---------------------------
At a key frame, with ``P(θ)`` the ground projection of the COM (plus, for dynamic balance, the frame's ZMP
offset), ``θ_f`` the current pose and ``e`` the support feet's ankle and toe positions, minimise

    g(θ) = w1 · B(P(θ)) + w2 · |θ − θ_f|² + w3 · |e(θ) − e|²,    θ_lower ≤ θ ≤ θ_upper,

with scipy's L-BFGS-B (the bound-constrained quasi-Newton method standing for the paper's BFGS with Rosen's
gradient projection) and the analytic gradient (COM and point Jacobians of :mod:`segue.com` and
:func:`segue.kinematics.point_jacobian`). Lengths enter in body heights, angles in radians. ``B`` is either

* ``'area'``, the paper's term ``Σ_i |(P − P_i) × (P − P_{i+1})|²`` over the polygon's edges (a sum of squared
  doubled triangle areas: it pulls P towards the polygon's middle everywhere, also inside, and does not see a
  one-point polygon); or
* ``'distance'`` (default), ``max(0, sd(P) + margin)²``: the squared distance of P outside the polygon shrunk
  by a safety margin, zero safely inside, so a pose that is balanced stays as it is.

The free variables are the root translation and orientation (the translation joint's position channels and
the pelvis's rotation channels), the spine and the legs, optionally the arms. They are the **Euler angles of
each joint's own channels**, in the channel order: the joint limits (per channel Euler ranges, as
:class:`segue.ik.JointLimits` states them) are then plain box bounds, which L-BFGS-B handles exactly, and each
channel is one of the paper's 1-DOF joints (eq. 11–13). Near gimbal lock two channels share an axis; the
closeness term keeps the step well defined there. A local rotation-vector offset per joint would avoid that,
but would turn the Euler limits into non-linear constraints.

A result is accepted only if it puts P inside the polygon with the support points held; otherwise the pose
is left as it was and a warning says why (an infeasible target never makes a pose worse).

Key frames
----------
The frames where the balance target's signed distance to the support polygon has a local maximum (farthest
outside, or nearest the edge from inside, within the margin), at most ``max_keys`` of them, at least
``min_separation`` seconds apart, plus frames the user names. Frames with no support (flight) are skipped
with a reason.

Displacement
------------
The offsets between balance poses and current poses at the key frames (log-map vectors in each joint's
local frame, translation vectors) become hierarchical B-spline displacement maps (:mod:`segue.displacement`)
over the edited window, zero at its ends inside the clip (an end of the clip is left free), and are added to
every frame of the window. The support feet are then put back where they were by the leg IK
(:func:`segue.footskate.plant_feet`), so contacts are exact again wherever the displaced hips can reach them
(:func:`plant_support_feet`). Where the smooth displacement between key frames would still slide a support
foot by more than ``MAX_FOOT_SLIDE`` body heights, the key frames near it are dropped (their poses kept) and
the map is fitted again; if that does not settle it, the window is left as it was, with a warning.

Dynamic balance
---------------
The zero moment point of every frame from kinematics, gravity along ``−Scene.up`` with g in file units:
the cart-table model ``p = c − (c_h / g) · c̈`` (horizontal components, ``c_h`` the COM height above the
floor) and the multibody form ``p = Σ m_i ((z̈_i + g) x_i − ẍ_i z_i) / Σ m_i (z̈_i + g)`` over the segments of
the body model. Accelerations are Savitzky–Golay second derivatives over about ``ZMP_WINDOW`` seconds. The
segments are point masses: the rate of change of their angular momentum about their own COMs is neglected.
With ``target='zmp'`` the balance pose moves the COM so that the frame's ZMP (taken as the COM projection plus
its current dynamic offset, which the pose change leaves as it is) enters the polygon. The accelerations
that the displacement itself adds are not accounted for; balancing the result once more does not converge
(each pass overcorrects the accelerations of the one before), so one pass is made.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from scipy.ndimage import binary_dilation
from scipy.optimize import minimize
from scipy.signal import savgol_filter
from scipy.spatial import ConvexHull, QhullError
from threadpoolctl import ThreadpoolController

from .body import BodyModel, body_model, segment_positions, toe_end_point
from .bodymap import BodyMap, find_body_map, point_index
from .com import com_jacobian, motion_com
from .contacts import CONTACT_POINTS, detect_contacts
from .displacement import DisplacementMap, apply_rotation_offsets, fit_displacement, rotation_offsets
from .footskate import BLEND_SECONDS, FootTargets, plant_feet
from .ik import JointLimits
from .kinematics import (
    EulerDofs,
    euler_angles,
    euler_dofs,
    fk,
    point_jacobian,
    reduce_tree,
    world_positions,
)
from .motion import Motion
from .rotation import quat_angle, quat_from_euler
from .scene import Scene, infer_scene
from .skeleton import POSITION_CHANNELS, Skeleton

#: foot width, as a fraction of body height (about 9.5 cm for a 1.7 m person).
FOOT_WIDTH = 0.055
#: distance from the ankle joint back to the heel, as a fraction of body height (about 5 cm).
HEEL_BACK = 0.03
#: standard gravity, m/s².
GRAVITY = 9.80665
#: time span of the Savitzky–Golay filter that differentiates positions twice for the ZMP, seconds.
ZMP_WINDOW = 0.15
#: a support foot that the balance moved by less than this (body heights; 1.7 mm for a 1.7 m person) is not
#: solved again: the leg IK changes a nearly straight leg a little even when its foot has not moved.
PLANT_TOLERANCE = 1e-3
#: the largest slide of a support foot (body heights; 1.7 cm for a 1.7 m person) that balancing may leave
#: after the leg IK; key frames whose displacement slides a foot farther are dropped, FOOT_GUARD_TRIES times.
MAX_FOOT_SLIDE = 0.01
FOOT_GUARD_TRIES = 4
#: how close to a held end of the window (a seam) a key frame may lie, seconds.
EDGE_SECONDS = 0.2
#: L-BFGS-B memory (pairs of correction vectors): the support term makes the problem stiff, and a longer
#: memory than scipy's default of 10 about halves the evaluations.
LBFGS_MEMORY = 30
#: L-BFGS-B relative tolerance on the objective.
LBFGS_FTOL = 1e-8


class BalanceWarning(UserWarning):
    """A balance pose could not be found (the pose was left as it was) or a frame was skipped."""


# --- Support polygons -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SupportPolygons:
    """The support polygon of every frame, in ground-plane coordinates (file units).

    Attributes:
        vertices: ``(F, V, 2)`` counter-clockwise; a polygon of ``n < V`` vertices repeats its last vertex.
        counts: vertices per frame ``(F,)``: 0 no support, 1 a point, 2 a segment, 3 or more a polygon.
    """

    vertices: np.ndarray
    counts: np.ndarray

    @property
    def num_frames(self) -> int:
        return len(self.counts)

    @property
    def supported(self) -> np.ndarray:
        """Frames with at least one support point ``(F,)``."""
        return self.counts > 0

    def polygon(self, frame: int) -> np.ndarray:
        """The vertices ``(n, 2)`` of one frame's polygon."""
        return self.vertices[frame, : self.counts[frame]]

    def __getitem__(self, frames) -> SupportPolygons:
        return SupportPolygons(self.vertices[frames], self.counts[frames])

    def world(self, scene: Scene) -> np.ndarray:
        """The polygons as world points on the floor ``(F, V, 3)``, rows of NaN past each frame's vertices (the
        form :class:`segue.render.overlays.Overlays` draws)."""
        points = np.zeros(self.vertices.shape[:2] + (3,))
        points[..., list(scene.ground_axes)] = self.vertices
        points[..., scene.up_axis] = scene.up_sign * scene.floor
        points[np.arange(points.shape[1])[None, :] >= self.counts[:, None]] = np.nan
        return points

    @cached_property
    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Edge vectors ``(F, V, 2)`` from each vertex to the next, their inverse squared lengths ``(F, V)``
        (0 for repeated vertices) and unit outward normals ``(F, V, 2)`` (0 for repeated vertices)."""
        edge = np.roll(self.vertices, -1, axis=1) - self.vertices
        length2 = np.sum(edge**2, axis=-1)
        inverse = np.where(length2 > 0, 1.0 / np.where(length2 > 0, length2, 1.0), 0.0)
        normal = np.stack((edge[..., 1], -edge[..., 0]), axis=-1) * np.sqrt(inverse)[..., None]
        return edge, inverse, normal


def convex_polygons(points: np.ndarray, active: np.ndarray) -> SupportPolygons:
    """Convex hulls of the active points of each frame: ``points (F, P, 2)``, ``active (F, P)`` bool.

    Runs scipy's :class:`~scipy.spatial.ConvexHull` (Qhull) frame by frame, as Qhull has no batched form;
    coincident points give one vertex and collinear ones the segment between the extremes.
    """
    points = np.asarray(points, dtype=float)
    active = np.asarray(active, dtype=bool)
    frames, count = active.shape
    vertices = np.zeros((frames, max(count, 1), 2))
    counts = np.zeros(frames, dtype=np.intp)
    scale = max(float(np.abs(points[active]).max()) if active.any() else 1.0, 1.0)
    for f in np.flatnonzero(active.any(axis=1)):
        hull = _hull(points[f, active[f]], 1e-9 * scale)
        counts[f] = len(hull)
        vertices[f, : len(hull)] = hull
        vertices[f, len(hull) :] = hull[-1]
    return SupportPolygons(vertices[:, : max(counts.max(initial=1), 1)], counts)


def _hull(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Counter-clockwise hull vertices ``(n, 2)`` of ``points (P, 2)``: 1 for one place, 2 for collinear points."""
    centred = points - points.mean(axis=0)
    _, singular, axes = np.linalg.svd(centred, full_matrices=False)
    if singular[0] <= tolerance:
        return points[:1]
    if len(singular) < 2 or singular[1] <= tolerance * max(1.0, len(points)):
        along = centred @ axes[0]
        return points[[int(np.argmin(along)), int(np.argmax(along))]]
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        along = centred @ axes[0]
        return points[[int(np.argmin(along)), int(np.argmax(along))]]


def signed_distance(polygons: SupportPolygons, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance ``(F,)`` of ``points (F, 2)`` to each frame's polygon (negative inside) and its gradient
    ``(F, 2)`` (a unit vector; NaN distance and zero gradient on frames without support)."""
    points = np.asarray(points, dtype=float)
    if points.shape != (polygons.num_frames, 2):
        raise ValueError(f"points must be shaped ({polygons.num_frames}, 2), got {points.shape}")
    edge, inverse, normal = polygons.edges
    rel = points[:, None, :] - polygons.vertices
    along = np.clip(np.sum(rel * edge, axis=-1) * inverse, 0.0, 1.0)
    away = rel - along[..., None] * edge
    squared = np.sum(away**2, axis=-1)
    nearest = np.argmin(squared, axis=1)
    rows = np.arange(len(points))
    distance = np.sqrt(squared[rows, nearest])
    inside = (polygons.counts >= 3) & np.all(edge[..., 0] * rel[..., 1] - edge[..., 1] * rel[..., 0] >= 0, axis=1)
    sign = np.where(inside, -1.0, 1.0)
    # The gradient points from the nearest boundary point to P (outwards): away / distance, or the edge's
    # outward normal when P is on the boundary.
    on_edge = distance <= 1e-12
    gradient = np.where(
        on_edge[:, None], normal[rows, nearest], sign[:, None] * away[rows, nearest] / np.where(on_edge, 1.0, distance)[:, None]
    )
    supported = polygons.counts > 0
    return np.where(supported, sign * distance, np.nan), np.where(supported[:, None], gradient, 0.0)


def _polygon_depth(polygon: np.ndarray) -> float:
    """How deep the polygon's vertex centroid lies inside it (0 for a point or a segment)."""
    if len(polygon) < 3:
        return 0.0
    one = SupportPolygons(polygon[None], np.array([len(polygon)]))
    return max(0.0, -float(signed_distance(one, polygon.mean(axis=0)[None])[0][0]))


def foot_support_points(
    motion: Motion, body: BodyMap, scene: Scene, contacts: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World support points ``(F, 12, 3)`` of both soles and which are active ``(F, 12)``.

    ``contacts (F, 4)`` bool in :data:`segue.contacts.CONTACT_POINTS` order. Per foot: heel, ball and toe-end corner pairs
    (see the module docstring); a heel contact activates the heel corners, a toe contact the four others.
    """
    contacts = _contact_array(contacts, motion.num_frames)
    points = world_positions(motion, end_sites=True)
    up = scene.up
    half = 0.5 * FOOT_WIDTH * scene.height
    soles, active = [], []
    for side, leg in enumerate(body.legs):
        ankle = points[:, leg.end]
        toe = points[:, leg.tip] if leg.tip is not None else ankle
        toe_end = toe_end_point(motion.skeleton, leg.tip)
        tip = points[:, toe_end] if toe_end is not None else toe
        direction = scene.horizontal(tip - ankle)
        norm = np.linalg.norm(direction, axis=-1, keepdims=True)
        direction = np.where(norm > 1e-9 * scene.height, direction / np.maximum(norm, 1e-300), scene.forward)
        lateral = np.cross(up, direction) * half
        heel = ankle - HEEL_BACK * scene.height * direction
        for centre in (heel, toe, tip):
            soles += [centre + lateral, centre - lateral]
        heel_on, toe_on = contacts[:, 2 * side], contacts[:, 2 * side + 1]
        active += [heel_on, heel_on] + [toe_on] * 4
    return np.stack(soles, axis=1), np.stack(active, axis=1)


def _contact_array(contacts, frames: int) -> np.ndarray:
    """Contacts as a bool array ``(F, 4)``: accepts such an array or an object with an ``array`` attribute."""
    array = np.asarray(getattr(contacts, "array", contacts), dtype=bool)
    if array.shape != (frames, len(CONTACT_POINTS)):
        raise ValueError(f"contacts must be shaped ({frames}, 4) ({', '.join(CONTACT_POINTS)}), got {array.shape}")
    return array


@dataclass(frozen=True)
class SupportPoint:
    """A user-given support point: a fixed world position, or a skeleton point (joint or ``'<joint>/End Site'``)
    followed over the frames, active on ``frames`` (``[start, stop)`` intervals; all frames when empty)."""

    position: tuple[float, float, float] | None = None
    point: str | None = None
    frames: tuple[tuple[int, int], ...] = ()


def read_support_points(path: str | os.PathLike) -> list[SupportPoint]:
    """Support points from a JSON file: ``{"points": [{"position": [x, y, z], "frames": [[a, b]]},
    {"joint": "LeftHand", "frames": [[20, 60]]}]}`` (``"joint"`` names a joint or ``'<joint>/End Site'``;
    ``"frames"`` optional: 0-based ``[start, stop)`` intervals)."""
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: cannot read the support points ({error})") from None
    entries = data.get("points") if isinstance(data, dict) else data
    if not isinstance(entries, list):
        raise ValueError(f"{path}: expected {{\"points\": [...]}} with one object per support point")
    points = []
    for number, entry in enumerate(entries):
        if not isinstance(entry, dict) or ("position" in entry) == ("joint" in entry):
            raise ValueError(f"{path}: support point {number}: give either \"position\": [x, y, z] or \"joint\": name")
        try:
            position = None if "position" not in entry else tuple(float(v) for v in entry["position"])
            frames = tuple((int(a), int(b)) for a, b in entry.get("frames", ()))
        except (TypeError, ValueError):
            raise ValueError(f"{path}: support point {number}: position must be 3 numbers, frames [[start, stop], ...]") from None
        if position is not None and len(position) != 3:
            raise ValueError(f"{path}: support point {number}: position must have 3 coordinates")
        points.append(SupportPoint(position, entry.get("joint"), frames))
    return points


def user_support_points(motion: Motion, points: list[SupportPoint]) -> tuple[np.ndarray, np.ndarray]:
    """World positions ``(F, U, 3)`` and activity ``(F, U)`` of user-given support points."""
    frames = motion.num_frames
    positions = np.zeros((frames, len(points), 3))
    active = np.zeros((frames, len(points)), dtype=bool)
    world = world_positions(motion, end_sites=True) if any(p.point for p in points) else None
    for u, support in enumerate(points):
        positions[:, u] = support.position if support.point is None else world[:, point_index(motion.skeleton, support.point)]
        if not support.frames:
            active[:, u] = True
        for start, stop in support.frames:
            if not 0 <= start < stop <= frames:
                raise ValueError(f"support point {u}: frames [{start}, {stop}) outside the clip's 0..{frames}")
            active[start:stop, u] = True
    return positions, active


def support_polygons(
    motion: Motion,
    contacts,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    support_points: list[SupportPoint] = (),
) -> SupportPolygons:
    """The support polygon of every frame from foot contacts ``(F, 4)`` and user-given support points."""
    body = find_body_map(motion.skeleton) if body is None else body
    scene = infer_scene(motion, body) if scene is None else scene
    points, active = foot_support_points(motion, body, scene, contacts)
    if support_points:
        extra, extra_active = user_support_points(motion, list(support_points))
        points = np.concatenate((points, extra), axis=1)
        active = np.concatenate((active, extra_active), axis=1)
    return convex_polygons(scene.ground(points), active)


# --- Zero moment point ------------------------------------------------------------------------------------


def _second_derivative(values: np.ndarray, fps: float) -> np.ndarray:
    """Savitzky–Golay second derivative along frames (per second squared) over about ``ZMP_WINDOW`` seconds."""
    frames = len(values)
    window = max(5, int(round(ZMP_WINDOW * fps)) | 1)
    if frames < 5:
        return np.zeros_like(values)
    window = min(window, frames if frames % 2 else frames - 1)
    return savgol_filter(values, window, 3, deriv=2, delta=1.0 / fps, axis=0, mode="interp")


def zmp(motion: Motion, body: BodyModel, scene: Scene, method: str = "multibody") -> np.ndarray:
    """Zero moment point of every frame in ground-plane coordinates ``(F, 2)``, file units.

    ``method`` is ``'cart-table'`` (the COM as one point mass) or ``'multibody'`` (every segment of the body
    model; angular momentum about the segments' own COMs neglected). See the module docstring.
    """
    gravity = GRAVITY / scene.metres_per_unit
    if method == "cart-table":
        com = motion_com(motion, body)
        acceleration = _second_derivative(com, motion.fps)
        return scene.ground(com) - (scene.height_of(com) / gravity)[:, None] * scene.ground(acceleration)
    if method != "multibody":
        raise ValueError(f"ZMP method {method!r}: expected 'cart-table' or 'multibody'")
    world_rot, world_pos = fk(motion)
    segments = segment_positions(body, world_rot, world_pos)
    acceleration = _second_derivative(segments, motion.fps)
    vertical = acceleration @ scene.up + gravity  # z̈_i + g, (F, S)
    load = body.mass * vertical
    numerator = np.einsum("fs,fsc->fc", load, scene.ground(segments)) - np.einsum(
        "s,fsc,fs->fc", body.mass, scene.ground(acceleration), scene.height_of(segments)
    )
    denominator = load.sum(axis=1)
    safe = np.abs(denominator) > 1e-9 * gravity * body.total_mass
    # In free fall the ZMP is undefined: fall back to the COM projection.
    com = scene.ground(np.einsum("s,fsc->fc", body.mass / body.total_mass, segments))
    return np.where(safe[:, None], numerator / np.where(safe, denominator, 1.0)[:, None], com)


# --- The balance model and the balance pose ---------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BalanceModel:
    """What stays fixed while balancing poses of one skeleton (the model half of a model/data split).

    Attributes:
        body_map, scene, body: the body map, scene facts and body model.
        dofs: the skeleton's Euler channels, translation joint included.
        free: indices ``(n,)`` of the rotation channels the optimiser may change.
        lower, upper: bounds ``(D,)`` of every rotation channel, radians (infinite where unbounded).
        max_translation: how far the translation joint may move, in body heights.
    """

    body_map: BodyMap
    scene: Scene
    body: BodyModel
    dofs: EulerDofs
    free: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    max_translation: float = 0.1

    @property
    def skeleton(self) -> Skeleton:
        return self.dofs.skeleton

    @property
    def free_joints(self) -> np.ndarray:
        """Joints with at least one free channel, in skeleton order."""
        return np.unique(self.dofs.joint[self.free])


def translation_joint(skeleton: Skeleton, body: BodyMap) -> int:
    """The joint whose position channels carry the body: the lowest joint with position channels on the way
    from the root to the pelvis (the first root when there is none)."""
    path = []
    joint = body.pelvis
    while joint >= 0:
        path.append(joint)
        joint = int(skeleton.parents[joint])
    for joint in path:
        if any(c in POSITION_CHANNELS for c in skeleton.channels[joint]):
            return joint
    return int(skeleton.roots[0])


def balance_model(
    motion: Motion,
    body_map: BodyMap | None = None,
    scene: Scene | None = None,
    *,
    arms: bool = False,
    limits="data",
    sex: str = "male",
    mass: float = 1.0,
) -> BalanceModel:
    """The balance model of ``motion``'s skeleton: body model, channels, free channels and their bounds.

    Args:
        motion: gives the skeleton and the reference translations of the body model.
        body_map, scene: found from the motion when None.
        arms: also free the arms (clavicle to wrist).
        limits: joint limits in degrees: ``'data'`` for the ranges seen in ``motion`` widened by 10°
            (:meth:`segue.ik.JointLimits.from_motions`), a :class:`segue.ik.JointLimits` (per joint ``(J, 3)``
            ranges in each joint's channel order), ``(lower, upper)`` arrays ``(D,)`` over the rotation
            channels in :class:`segue.kinematics.EulerDofs` order, or None (unbounded).
        sex, mass: passed to :func:`segue.body.body_model`.
    """
    skeleton = motion.skeleton
    body_map = find_body_map(skeleton) if body_map is None else body_map
    scene = infer_scene(motion, body_map) if scene is None else scene
    body = body_model(skeleton, body_map, height=scene.height, sex=sex, mass=mass, translations=motion.translations)
    dofs = euler_dofs(skeleton, translation_joint(skeleton, body_map))
    joints = {body_map.pelvis, *body_map.spine}
    limbs = list(body_map.legs) + (list(body_map.arms) if arms else [])
    for limb in limbs:
        end = limb.end if limb.end < skeleton.num_joints else int(skeleton.end_site_parents[limb.end - skeleton.num_joints])
        joints.update(skeleton.chain(limb.girdle if limb.girdle is not None else limb.upper, end))
    free = dofs.of_joints(sorted(joints))
    if isinstance(limits, str):
        if limits != "data":
            raise ValueError(f"limits {limits!r}: expected 'data', JointLimits, (lower, upper) or None")
        limits = JointLimits.from_motions(motion)
    lower, upper = channel_limits(dofs, limits)
    return BalanceModel(body_map, scene, body, dofs, free, lower, upper)


def channel_limits(dofs: EulerDofs, limits) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds ``(D,)`` in radians of every rotation channel from joint limits in degrees: a
    ``JointLimits``-like object (``lower``, ``upper`` shaped ``(J, 3)``, column ``k`` the joint's ``k``-th
    channel), a pair of ``(D,)`` arrays, or None (unbounded)."""
    if limits is None:
        return np.full(dofs.num_rotations, -np.inf), np.full(dofs.num_rotations, np.inf)
    if hasattr(limits, "lower") and hasattr(limits, "upper"):
        per_joint = [np.asarray(v, dtype=float) for v in (limits.lower, limits.upper)]
        if per_joint[0].shape != (dofs.skeleton.num_joints, 3):
            raise ValueError(f"joint limits for {per_joint[0].shape[0]} joints, the skeleton has {dofs.skeleton.num_joints}")
        lower, upper = (np.radians(v[dofs.joint, dofs.slot]) for v in per_joint)
    else:
        lower, upper = (np.radians(np.asarray(v, dtype=float)) for v in limits)
    if lower.shape != (dofs.num_rotations,) or upper.shape != (dofs.num_rotations,):
        raise ValueError(f"limits must be two arrays of {dofs.num_rotations} angles (one per rotation channel)")
    return lower, upper


@dataclass(frozen=True)
class BalanceWeights:
    """Weights w1, w2, w3 of eq. 10 (lengths in body heights, angles in radians).

    The defaults hold the support feet to about a millimetre for a 1.7 m person (the leg IK then makes them
    exact): a stiffer support term makes the problem ill-conditioned for the quasi-Newton method and costs
    several times the evaluations for no visible gain.
    """

    balance: float = 1e3
    closeness: float = 1.0
    support: float = 3e2


@dataclass(frozen=True, eq=False)
class BalanceResult:
    """A balance pose, or the pose left as it was.

    Attributes:
        rotations: local rotations ``(J, 4)`` of the result.
        translations: local translations ``(J, 3)`` of the result.
        accepted: True when the result is the optimised pose.
        reason: why it was not accepted (or ``'balanced'``, ``'already balanced'``).
        distance_before, distance_after: signed distance of the target to the polygon, body heights.
        drift: largest displacement of a held support point, body heights.
        evaluations: objective evaluations used.
    """

    rotations: np.ndarray
    translations: np.ndarray
    accepted: bool
    reason: str
    distance_before: float
    distance_after: float
    drift: float
    evaluations: int


def held_points(model: BalanceModel, contacts_row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joints ``(P,)`` and local offsets ``(P, 3)`` of the support points to hold for one frame's contacts
    ``(4,)``: the ankle and toe points of each contacting foot."""
    skeleton = model.skeleton
    joints, offsets = [], []
    for side, leg in enumerate(model.body_map.legs):
        if not (contacts_row[2 * side] or contacts_row[2 * side + 1]):
            continue
        for point in (leg.end, leg.tip):
            if point is None:
                continue
            if point < skeleton.num_joints:
                joints.append(point)
                offsets.append(np.zeros(3))
            else:
                site = point - skeleton.num_joints
                joints.append(int(skeleton.end_site_parents[site]))
                offsets.append(skeleton.end_site_offsets[site])
    return np.array(joints, dtype=np.intp), np.reshape(offsets, (-1, 3))


class _PoseObjective:
    """Eq. 10 and its gradient for one pose, in scaled variables ``x = (free angles [rad], translation / H)``.

    Evaluated on the skeleton reduced to the free joints (:func:`segue.kinematics.reduce_tree`): the rest of
    the body rides on them rigidly, as it does when only the free channels change.
    """

    def __init__(
        self,
        model: BalanceModel,
        rotations: np.ndarray,
        angles: np.ndarray,
        translations: np.ndarray,
        polygon: np.ndarray,
        target_offset: np.ndarray,
        hold: tuple[np.ndarray, np.ndarray],
        term: str,
        margin: float,
        weights: BalanceWeights,
    ) -> None:
        self.model = model
        self.angles = angles
        self.translations = translations
        self.polygon = SupportPolygons(polygon[None], np.array([len(polygon)]))
        self.vertices = polygon
        self.target_offset = target_offset
        self.term = term
        self.margin = margin
        self.weights = weights
        self.height = model.scene.height
        self.ground_axes = list(model.scene.ground_axes)
        self.free = len(model.free)
        self.tree = reduce_tree(model.dofs, model.free_joints, rotations, translations)
        joint, offset = self.tree.attach(model.body.joint, model.body.offset)
        self.body = BodyModel(model.body.names, model.body.mass, joint, offset, model.body.sex)
        self.hold_joints, self.hold_offsets = self.tree.attach(*hold)
        self.x0 = np.concatenate((angles[model.free], translations[model.dofs.translation_joint] / self.height))
        self.targets = self.hold_positions(self.kinematics(self.x0))
        self.evaluations = 0

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full channel angles ``(D,)`` and local translations ``(J, 3)`` of the scaled variables."""
        angles = self.angles.copy()
        angles[self.model.free] = x[: self.free]
        translations = self.translations.copy()
        translations[self.model.dofs.translation_joint] = x[self.free :] * self.height
        return angles, translations

    def kinematics(self, x: np.ndarray):
        return self.tree.kinematics(x[: self.free], x[self.free :] * self.height)

    def hold_positions(self, kinematics) -> np.ndarray:
        rot = kinematics.world_rot[self.hold_joints]
        return kinematics.world_pos[self.hold_joints] + np.einsum("pij,pj->pi", rot, self.hold_offsets)

    def target(self, kinematics) -> tuple[np.ndarray, np.ndarray]:
        """Ground target point ``(2,)`` and its Jacobian ``(2, n)`` in file units per scaled variable."""
        com, jacobian = com_jacobian(self.body, kinematics)
        scaled = jacobian[self.ground_axes]
        scaled[:, self.free :] *= self.height
        return com[self.ground_axes] + self.target_offset, scaled

    def balance_term(self, point: np.ndarray) -> tuple[float, np.ndarray]:
        """``B(P)`` (lengths in body heights) and its gradient with respect to ``P`` (per file unit)."""
        h = self.height
        if self.term == "distance":
            distance, gradient = signed_distance(self.polygon, point[None])
            excess = max(0.0, distance[0] / h + self.margin)
            return excess**2, 2.0 * excess * gradient[0] / h
        # The paper's term: Σ_i ((P − P_i) × (P − P_{i+1}))², each cross product affine in P.
        a = self.vertices
        b = np.roll(a, -1, axis=0)
        cross2d = (point[0] - a[:, 0]) * (point[1] - b[:, 1]) - (point[1] - a[:, 1]) * (point[0] - b[:, 0])
        d_cross = np.stack((a[:, 1] - b[:, 1], b[:, 0] - a[:, 0]), axis=1)
        return float(np.sum(cross2d**2)) / h**4, 2.0 * (cross2d @ d_cross) / h**4

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self.evaluations += 1
        w = self.weights
        kinematics = self.kinematics(x)
        point, point_jacobian_ = self.target(kinematics)
        balance, d_balance = self.balance_term(point)
        step = x - self.x0
        value = w.balance * balance + w.closeness * float(step @ step)
        gradient = w.balance * (d_balance @ point_jacobian_) + 2.0 * w.closeness * step
        if len(self.hold_joints):
            held = self.hold_positions(kinematics)
            error = (held - self.targets) / self.height
            jacobian = point_jacobian(kinematics, self.hold_joints, held)
            jacobian[..., self.free :] *= self.height
            value += w.support * float(np.sum(error**2))
            gradient += (2.0 * w.support / self.height) * np.einsum("pc,pcn->n", error, jacobian)
        return value, gradient

    def distance_of(self, x: np.ndarray) -> float:
        """Signed distance of the target to the polygon at ``x``, body heights."""
        point, _ = self.target(self.kinematics(x))
        return float(signed_distance(self.polygon, point[None])[0][0]) / self.height

    def drift_of(self, x: np.ndarray) -> float:
        """Largest move of a held point at ``x``, body heights."""
        if not len(self.hold_joints):
            return 0.0
        held = self.hold_positions(self.kinematics(x))
        return float(np.linalg.norm(held - self.targets, axis=1).max()) / self.height


def balance_pose(
    model: BalanceModel,
    rotations: np.ndarray,
    translations: np.ndarray,
    polygon: np.ndarray,
    contacts_row: np.ndarray,
    *,
    target_offset: np.ndarray | None = None,
    term: str = "distance",
    margin: float = 0.02,
    weights: BalanceWeights = BalanceWeights(),
    max_drift: float = 0.005,
    max_turn: float = 30.0,
    max_iterations: int = 200,
    gradient: str = "analytic",
) -> BalanceResult:
    """A balance pose near the pose ``rotations (J, 4)``, ``translations (J, 3)`` (paper eq. 10).

    Args:
        model: the balance model of the skeleton.
        polygon: the support polygon ``(n, 2)`` of the frame, ground coordinates, counter-clockwise.
        contacts_row: the frame's contacts ``(4,)``: the ankle and toe of every contacting foot are held.
        target_offset: added to the COM projection to give the balance target (the ZMP's dynamic offset).
        term: ``'distance'`` (squared distance outside the polygon shrunk by ``margin``) or ``'area'`` (the
            paper's sum of squared triangle areas).
        margin: safety margin inside the polygon, body heights (capped at half the polygon's depth).
        weights: w1, w2, w3 of eq. 10.
        max_drift: largest accepted move of a held support point, body heights.
        max_turn: largest accepted change of a joint's rotation, degrees (a balance pose stays close to the
            pose it corrects; a target that needs more is infeasible).
        max_iterations: L-BFGS-B iteration cap.
        gradient: ``'analytic'`` (the COM and point Jacobians) or ``'finite-differences'`` (scipy's two-point
            differences of the objective, one evaluation per variable: for checking and comparison).
    """
    if term not in ("distance", "area"):
        raise ValueError(f"balance term {term!r}: expected 'distance' or 'area'")
    if gradient not in ("analytic", "finite-differences"):
        raise ValueError(f"gradient {gradient!r}: expected 'analytic' or 'finite-differences'")
    polygon = np.asarray(polygon, dtype=float)
    height = model.scene.height
    margin = min(margin, 0.5 * _polygon_depth(polygon) / height)
    rotations = np.asarray(rotations, dtype=float)
    angles = euler_angles(model.dofs, rotations[None], model.free_joints)[0]
    translations = np.asarray(translations, dtype=float)
    offset = np.zeros(2) if target_offset is None else np.asarray(target_offset, dtype=float)
    hold = held_points(model, np.asarray(contacts_row, dtype=bool))
    objective = _PoseObjective(model, rotations, angles, translations, polygon, offset, hold, term, margin, weights)
    before = objective.distance_of(objective.x0)

    def unchanged(reason: str, after: float = before, drift: float = 0.0) -> BalanceResult:
        return BalanceResult(rotations, translations, False, reason, before, after, drift, objective.evaluations)

    if term == "distance" and before <= -margin:
        return unchanged("already balanced")
    bounds = _bounds(model, objective.x0)
    options = {"maxiter": max_iterations, "maxcor": LBFGS_MEMORY, "ftol": LBFGS_FTOL}
    # scipy's L-BFGS-B calls BLAS on vectors of a few dozen numbers: extra BLAS threads only wait for each
    # other (several times slower on a busy machine), so one thread does it.
    with _blas_threads().limit(limits=1, user_api="blas"):
        if gradient == "analytic":
            solution = minimize(objective, objective.x0, jac=True, method="L-BFGS-B", bounds=bounds, options=options)
        else:
            solution = minimize(
                lambda x: objective(x)[0], objective.x0, jac="2-point", method="L-BFGS-B", bounds=bounds, options=options
            )
    after = objective.distance_of(solution.x)
    drift = objective.drift_of(solution.x)
    if after > 0.0:
        return unchanged(f"infeasible: the target stays {after:.3g} body heights outside the support polygon", after, drift)
    if drift > max_drift:
        return unchanged(f"infeasible: the support feet would move {drift:.3g} body heights", after, drift)
    new_angles, new_translations = objective.unpack(solution.x)
    new_rotations = np.array(rotations, dtype=float)
    skeleton = model.skeleton
    for joint in model.free_joints:
        new_rotations[joint] = quat_from_euler(
            new_angles[model.dofs.joint == joint], skeleton.rotation_order(joint), degrees=False
        )
    turn = float(np.degrees(quat_angle(new_rotations, rotations).max()))
    if turn > max_turn:
        return unchanged(f"infeasible: a joint would turn by {turn:.0f} degrees", after, drift)
    return BalanceResult(new_rotations, new_translations, True, "balanced", before, after, drift, objective.evaluations)


@lru_cache(maxsize=1)
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread pools of the process (found once: looking them up takes a millisecond or so)."""
    return ThreadpoolController()


def _bounds(model: BalanceModel, x0: np.ndarray) -> list[tuple[float, float]]:
    """Box bounds of the scaled variables: joint limits, then the translation.

    A range is taken at the multiple of 360° nearest the current angle (limits compare outer Euler angles
    modulo 360°) and widened to contain it, so a pose outside its limits is never thrown back into them."""
    free = len(model.free)
    angles = x0[:free]
    lower, upper = model.lower[model.free], model.upper[model.free]
    finite = np.isfinite(lower) & np.isfinite(upper)
    middle = 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0))
    turns = np.where(finite, np.round((angles - middle) / (2 * np.pi)), 0.0)
    lower = np.minimum(lower + turns * 2 * np.pi, angles)
    upper = np.maximum(upper + turns * 2 * np.pi, angles)
    bounds = [(None if np.isinf(lo) else lo, None if np.isinf(hi) else hi) for lo, hi in zip(lower, upper)]
    step = model.max_translation
    bounds += [(value - step, value + step) for value in x0[free:]]
    return bounds


# --- Key frames and balancing a window --------------------------------------------------------------------


def select_key_frames(
    distance: np.ndarray,
    start: int,
    stop: int,
    *,
    max_keys: int | None = None,
    margin: float = 0.02,
    min_gap: int = 1,
    max_gap: int | None = None,
) -> np.ndarray:
    """Key frames from ``distance (F,)``, the signed distance of the balance target to the support polygon
    (body heights; NaN without support), among the frames ``[start, stop]``, sorted.

    First the local maxima above ``-margin`` (farthest outside, or nearest the edge), the largest first; then,
    where frames above ``-margin`` lie more than ``max_gap`` frames from every key (a long stretch outside
    the polygon has one maximum but needs several keys, or the smooth displacement between two far keys
    sags), the largest of them, until every such frame is covered. At most ``max_keys`` (no cap when None),
    at least ``min_gap`` frames apart.
    """
    distance = np.asarray(distance, dtype=float)
    max_keys = len(distance) if max_keys is None else max_keys
    padded = np.where(np.isnan(distance), -np.inf, distance)
    frames = np.arange(len(distance))
    previous = np.concatenate(([-np.inf], padded[:-1]))
    following = np.concatenate((padded[1:], [-np.inf]))
    # A plateau counts once, at its first frame.
    peak = (padded > previous) & (padded >= following)
    eligible = (padded > -margin) & (frames >= start) & (frames <= stop)
    chosen: list[int] = []
    nearest = np.full(len(distance), np.inf)  # frames from each frame to the nearest key so far

    def choose(frame: int) -> None:
        chosen.append(int(frame))
        np.minimum(nearest, np.abs(frames - frame), out=nearest)

    for frame in frames[peak & eligible][np.argsort(-padded[peak & eligible], kind="stable")]:
        if len(chosen) < max_keys and nearest[frame] >= min_gap:
            choose(frame)
    if max_gap is not None:
        while len(chosen) < max_keys:
            uncovered = eligible & (nearest > max_gap)
            if not uncovered.any():
                break
            choose(int(np.argmax(np.where(uncovered, padded, -np.inf))))
    return np.array(sorted(chosen), dtype=np.intp)


def outside_stats(distance: np.ndarray) -> dict:
    """Share of supported frames whose target is outside the polygon, and the mean and largest distance
    outside (body heights) over those frames, from signed distances ``(F,)`` (NaN without support)."""
    supported = ~np.isnan(distance)
    values = distance[supported]
    outside = values[values > 0]
    return {
        "frames": int(supported.sum()),
        "share_outside": float(len(outside) / len(values)) if len(values) else 0.0,
        "mean_outside": float(outside.mean()) if len(outside) else 0.0,
        "max_outside": float(outside.max()) if len(outside) else 0.0,
    }


@dataclass(frozen=True, eq=False)
class BalanceReport:
    """What :func:`balance_window` did.

    Attributes:
        motion: the balanced motion (every frame; only ``[start, stop]`` changed).
        start, stop: the edited window (the displacement is zero at its ends inside the clip).
        key_frames: the frames balanced ``(K,)``.
        results: the :class:`BalanceResult` of each key frame.
        skipped: ``(frame, reason)`` of frames that were asked for or considered but not balanced.
        displacement: the displacement map (None when nothing changed); its channels are the log-map offsets
            of ``joints`` (3 each) then the translation joint's translation.
        joints: the joints the rotation channels of the map belong to.
        before, after: :func:`outside_stats` of the COM and of the ZMP over the window, before and after.
    """

    motion: Motion
    start: int
    stop: int
    key_frames: np.ndarray
    results: tuple[BalanceResult, ...]
    skipped: tuple[tuple[int, str], ...]
    displacement: DisplacementMap | None
    joints: np.ndarray
    before: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """What was done, as plain JSON-able values (distances in body heights)."""
        return {
            "window": [self.start, self.stop],
            "key_frames": [
                {
                    "frame": int(frame),
                    "accepted": result.accepted,
                    "reason": result.reason,
                    "distance_before": result.distance_before,
                    "distance_after": result.distance_after,
                    "drift": result.drift,
                    "evaluations": result.evaluations,
                }
                for frame, result in zip(self.key_frames, self.results)
            ],
            "skipped": [{"frame": frame, "reason": reason} for frame, reason in self.skipped],
            "levels": 0 if self.displacement is None else len(self.displacement.levels),
            "before": self.before,
            "after": self.after,
        }


def balance_targets(motion: Motion, model: BalanceModel, target: str = "com") -> tuple[np.ndarray, np.ndarray]:
    """Ground COM projection ``(F, 2)`` and the balance target ``(F, 2)`` (the COM projection, or the ZMP)."""
    com = model.scene.ground(motion_com(motion, model.body))
    if target == "com":
        return com, com
    if target == "zmp":
        return com, zmp(motion, model.body, model.scene)
    raise ValueError(f"balance target {target!r}: expected 'com' or 'zmp'")


def balance_window(
    motion: Motion,
    contacts,
    start: int = 0,
    stop: int | None = None,
    *,
    model: BalanceModel | None = None,
    support_points: list[SupportPoint] = (),
    key_frames=(),
    max_keys: int | None = None,
    target: str = "com",
    term: str = "distance",
    margin: float = 0.02,
    weights: BalanceWeights = BalanceWeights(),
    tolerance: float = 0.01,
    min_gap: float = 0.2,
    max_gap: float = 0.25,
    plant: bool = True,
    held: tuple[bool, bool] | None = None,
) -> BalanceReport:
    """Balance the frames ``[start, stop]`` of ``motion`` (paper §2): key frames, balance poses, displacement maps.

    Args:
        motion: the motion.
        contacts: foot contacts ``(F, 4)`` (a :class:`segue.contacts.Contacts` or a bool array, columns
            :data:`segue.contacts.CONTACT_POINTS`); they give the support polygons and the feet held at key frames.
        start, stop: the window, inclusive (``stop`` defaults to the last frame). The displacement is zero at
            an end inside the clip, so the window joins the rest with C2 continuity, and no key frame lies
            within ``EDGE_SECONDS`` of it; an end that is the clip's own is free.
        model: the balance model (built from the motion when None).
        support_points: user-given support points (hands on a table, a seat).
        key_frames: frames to balance in addition to the automatic ones.
        max_keys: most automatic key frames (no cap when None: one at least every ``max_gap`` seconds of
            the frames that need balance).
        target: ``'com'`` (static balance) or ``'zmp'`` (dynamic balance).
        term, margin, weights: passed to :func:`balance_pose`.
        tolerance: displacement-map tolerance for rotation offsets, radians (translation: this times the body
            height).
        min_gap, max_gap: automatic key frames at least ``min_gap`` seconds apart, and every frame outside
            the polygon at most ``max_gap`` seconds from one (see :func:`select_key_frames`).
        plant: after adding the displacement, put the supporting feet back where they were with the leg IK
            (:func:`plant_support_feet`), so contacts are exact again.
        held: whether the displacement is held at zero at ``start`` and at ``stop`` (default: at an end
            inside the clip); in-betweening holds both, its target frame being a clip's last one.
    """
    frames = motion.num_frames
    stop = frames - 1 if stop is None else stop
    if not 0 <= start < stop < frames:
        raise ValueError(f"window [{start}, {stop}]: expected 0 <= start < stop <= {frames - 1}")
    if target not in ("com", "zmp"):
        raise ValueError(f"balance target {target!r}: expected 'com' or 'zmp'")
    if term not in ("distance", "area"):
        raise ValueError(f"balance term {term!r}: expected 'distance' or 'area'")
    contacts = _contact_array(contacts, frames)
    model = balance_model(motion) if model is None else model
    scene = model.scene
    polygons = support_polygons(motion, contacts, model.body_map, scene, support_points)
    com, goal = balance_targets(motion, model, target)
    distance = signed_distance(polygons, goal)[0] / scene.height
    window = slice(start, stop + 1)
    # The displacement is held at zero at a window end inside the clip (a seam); it needs some time to get
    # there, so no key lies closer to a held end than EDGE_SECONDS. An end of the clip is left free.
    held = (start > 0, stop < frames - 1) if held is None else tuple(held)
    edge = max(2, int(round(EDGE_SECONDS * motion.fps)))
    first, last = start + edge * held[0], stop - edge * held[1]
    keys = set(
        select_key_frames(
            distance,
            first,
            last,
            max_keys=max_keys,
            margin=margin,
            min_gap=max(1, int(round(min_gap * motion.fps))),
            max_gap=max(1, int(round(max_gap * motion.fps))),
        ).tolist()
    )
    skipped: list[tuple[int, str]] = []
    flight = np.flatnonzero(~polygons.supported[window]) + start
    if len(flight):
        skipped.append((int(flight[0]), f"{len(flight)} frames of the window have no support (flight): not balanced"))
    for frame in key_frames:
        frame = int(frame)
        if not first <= frame <= last:
            skipped.append((frame, f"frame {frame} is outside the frames {first}..{last} that the window [{start}, {stop}] lets change"))
        elif not polygons.supported[frame]:
            skipped.append((frame, f"frame {frame} has no support (flight)"))
        else:
            keys.add(frame)
    keys = np.array(sorted(keys), dtype=np.intp)
    before = {"com": outside_stats(signed_distance(polygons, com)[0][window] / scene.height)}
    before["zmp"] = outside_stats(signed_distance(polygons, zmp(motion, model.body, scene))[0][window] / scene.height)
    joints = model.free_joints
    if not len(keys):
        return BalanceReport(motion, start, stop, keys, (), tuple(skipped), None, joints, before, before)
    results = []
    for frame in keys:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BalanceWarning)
            result = balance_pose(
                model,
                motion.rotations[frame],
                motion.translations[frame],
                polygons.polygon(frame),
                contacts[frame],
                target_offset=goal[frame] - com[frame],
                term=term,
                margin=margin,
                weights=weights,
            )
        if not result.accepted and result.reason.startswith("infeasible"):
            warnings.warn(f"frame {frame}: {result.reason}; the pose is left as it was", BalanceWarning, stacklevel=2)
            skipped.append((int(frame), result.reason))
        results.append(result)
    tj = model.dofs.translation_joint
    offsets = np.concatenate(
        (
            rotation_offsets(motion.rotations[keys][:, joints], np.stack([r.rotations[joints] for r in results])).reshape(len(keys), -1),
            np.stack([r.translations[tj] for r in results]) - motion.translations[keys, tj],
        ),
        axis=1,
    )
    if not np.any(offsets):
        return BalanceReport(motion, start, stop, keys, tuple(results), tuple(skipped), None, joints, before, before)
    tolerances = np.concatenate((np.full(3 * len(joints), tolerance), np.full(3, tolerance * scene.height)))
    source_points = world_positions(motion, end_sites=True)
    gap = max(1, int(round(max_gap * motion.fps)))
    for _ in range(FOOT_GUARD_TRIES):
        displacement = fit_displacement(keys, offsets, start, stop, tolerances, held=held)
        balanced = apply_displacement(motion, displacement, joints, tj)
        if plant:
            balanced = plant_support_feet(motion, balanced, contacts, model.body_map, scene.height, start, stop, held)
        # Between key frames the smooth displacement can carry a support foot off its place where the leg IK
        # cannot bring it back: the keys near such frames are dropped (their poses kept) and the map refitted.
        sliding = _sliding_frames(source_points, world_positions(balanced, end_sites=True), contacts, model.body_map)
        if not (sliding > MAX_FOOT_SLIDE * scene.height).any():
            break
        slid = np.flatnonzero(sliding > MAX_FOOT_SLIDE * scene.height)
        dropped = (np.min(np.abs(keys[:, None] - slid[None, :]), axis=1) <= gap) & np.any(offsets != 0.0, axis=1)
        for frame in keys[dropped]:
            skipped.append((int(frame), "dropped: the displacement around it would slide a support foot"))
        offsets[dropped] = 0.0
    else:
        warnings.warn(
            f"frames {start}..{stop}: the support feet would slide by up to {sliding.max() / scene.height:.3g} body "
            "heights; the motion is left as it was",
            BalanceWarning,
            stacklevel=2,
        )
        return BalanceReport(motion, start, stop, keys, tuple(results), tuple(skipped), None, joints, before, before)
    polygons_after = support_polygons(balanced, contacts, model.body_map, scene, support_points)
    com_after, _ = balance_targets(balanced, model, "com")
    after = {"com": outside_stats(signed_distance(polygons_after, com_after)[0][window] / scene.height)}
    after["zmp"] = outside_stats(signed_distance(polygons_after, zmp(balanced, model.body, scene))[0][window] / scene.height)
    return BalanceReport(balanced, start, stop, keys, tuple(results), tuple(skipped), displacement, joints, before, after)


def _sliding_frames(before: np.ndarray, after: np.ndarray, contacts: np.ndarray, body: BodyMap) -> np.ndarray:
    """Per frame, the largest move ``(F,)`` of the ankle of a supporting foot between two point arrays ``(F, P, 3)``."""
    moves = [
        np.where(contacts[:, 2 * side : 2 * side + 2].any(axis=1), np.linalg.norm(after[:, leg.end] - before[:, leg.end], axis=-1), 0.0)
        for side, leg in enumerate(body.legs)
    ]
    return np.max(moves, axis=0)


def plant_support_feet(
    source: Motion,
    motion: Motion,
    contacts,
    body: BodyMap,
    height: float,
    start: int,
    stop: int,
    held: tuple[bool, bool] = (True, True),
) -> Motion:
    """``motion`` with each foot's ankle back at its position and orientation in ``source`` on the frames of
    the window ``[start, stop]`` where it supports and has moved by more than ``PLANT_TOLERANCE`` body heights
    (``height``, file units), by the leg IK of :func:`segue.footskate.plant_feet`, which blends the correction
    in and out. The root does not move: the balance pose put it where it should be. Where a goal (planted, or
    blending in or out) is out of the displaced hip's reach the solver stops the leg straight, a jump from
    the bent leg around it, so the frames within two blend times of those are left to the displacement.
    Frames outside the window, and its ``held`` ends, are ``source``'s."""
    contacts = _contact_array(contacts, motion.num_frames)
    world_rot, _ = fk(source)
    points = world_positions(source, end_sites=True)
    moved_points = world_positions(motion, end_sites=True)
    inside = np.zeros(motion.num_frames, dtype=bool)
    inside[start + held[0] : stop + 1 - held[1]] = True
    targets = {}
    for side, (foot, leg) in enumerate(zip(("left", "right"), body.legs)):
        # Only where the balance moved the foot: the leg IK changes a nearly straight leg a little even when
        # its goal has not moved.
        goal = points[:, leg.end]
        moved = np.linalg.norm(moved_points[:, leg.end] - goal, axis=-1) > PLANT_TOLERANCE * height
        planted = inside & contacts[:, 2 * side : 2 * side + 2].any(axis=1) & moved
        orientations = world_rot[:, leg.end] if leg.end < motion.skeleton.num_joints else None
        targets[foot] = FootTargets(planted, goal, orientations)
    result = plant_feet(motion, body=body, targets=targets, move_root=False)
    if result.unreachable.any():
        # Keep planted frames away from where the solver met a goal (planted or blending) out of reach.
        reach = 2 * max(1, int(round(BLEND_SECONDS * motion.fps)))
        for side, foot in enumerate(("left", "right")):
            out = binary_dilation(result.unreachable[:, side], iterations=reach)
            target = targets[foot]
            targets[foot] = FootTargets(target.planted & ~out, target.positions, target.orientations)
        result = plant_feet(motion, body=body, targets=targets, move_root=False)
    rotations, translations = result.motion.rotations.copy(), result.motion.translations.copy()
    outside = ~inside
    rotations[outside] = source.rotations[outside]
    translations[outside] = source.translations[outside]
    return motion.with_arrays(rotations=rotations, translations=translations)


def apply_displacement(motion: Motion, displacement: DisplacementMap, joints: np.ndarray, translation_joint: int) -> Motion:
    """Add a displacement map to ``motion``: ``q · exp(d)`` for the rotation channels of ``joints`` (3 per joint,
    in order) and ``t + d`` for the translation joint (the last 3 channels), over the map's window."""
    frames = np.arange(displacement.start, displacement.stop + 1)
    values = displacement(frames)
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    count = len(joints)
    rotations[frames[:, None], joints[None, :]] = apply_rotation_offsets(
        motion.rotations[frames][:, joints], values[:, : 3 * count].reshape(len(frames), count, 3)
    )
    translations[frames, translation_joint] += values[:, 3 * count :]
    return motion.with_arrays(rotations=rotations, translations=translations)


def balance(motion: Motion, contacts=None, *, frames: slice | None = None, **options) -> Motion:
    """The motion with the frames ``frames`` (a slice, stop excluded as in ``--frames A:B``; all when None)
    balanced: see :func:`balance_window` for the options. ``contacts`` are detected from the data when None
    (:func:`segue.contacts.detect_contacts`)."""
    if contacts is None:
        contacts = detect_contacts(motion)
    start, stop, step = (frames or slice(None)).indices(motion.num_frames)
    if step != 1:
        raise ValueError("the balance window must be contiguous (no step)")
    return balance_window(motion, contacts, start, stop - 1, **options).motion

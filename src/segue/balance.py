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

Every term is a sum of squares (``B`` of one residual ``max(0, sd + margin)`` or of one cross product per
edge, the others of the angle changes and of the held points' moves), nearly linear in the pose for the small
changes a balance pose makes. So L-BFGS-B starts from a **Gauss–Newton estimate**: up to
``GAUSS_NEWTON_STEPS`` steps ``(JᵀJ + w2 I) δ = −(Jᵀ r + w2 (θ − θ_f))`` from the residuals ``r`` and their
Jacobian ``J``, each projected on the bounds and kept only if it lowers ``g``. They land within about 1e-6
body heights of the optimum, where L-BFGS-B confirms it in one to three evaluations (instead of some 35
from the pose itself, and at a point nearer the optimum than its own tolerance reached from there).

The free variables are the root translation and orientation (the position channels of the body root,
:func:`segue.bodymap.body_root`, and the pelvis's rotation channels), the spine and the legs, optionally the
arms. They are the **Euler angles of each joint's own channels**, in the channel order: the joint limits
(per channel Euler ranges, as :class:`segue.ik.JointLimits` states them) are then plain box bounds, which
L-BFGS-B handles exactly, and each channel is one of the paper's 1-DOF joints (eq. 11–13). Near gimbal lock
two channels share an axis; the closeness term keeps the step well defined there. A local rotation-vector
offset per joint would avoid that, but would turn the Euler limits into non-linear constraints.

The support term is a penalty, so the held points drift in proportion to how far P has to go; where that is
more than ``max_drift``, the pose is solved again from its solution with w3 ``SUPPORT_STIFFENING`` times
larger (a penalty continuation, up to ``SUPPORT_STIFFENING_STEPS`` times), so a large correction is not
refused only because the penalty was soft.

A result is accepted only if it puts P inside the polygon with the support points held; otherwise the pose
is left as it was and a warning says why (an infeasible target never makes a pose worse).

Key frames
----------
The frames where the balance target's signed distance to the support polygon has a local maximum (farthest
outside, or nearest the edge from inside, within the margin), at most ``max_keys`` of them, at least
``min_gap`` seconds apart and every frame outside at most ``max_gap`` seconds from one, plus frames the user
names. Frames with no support (flight) are skipped
with a reason.

Static or dynamic
-----------------
Static balance (the COM projection inside the support polygon) is the right demand on a body at rest or
nearly so. A moving body is balanced when its ZMP is inside: walking and kicking leave the COM outside the
stance foot by design, in every single-support phase, and no pose near theirs puts it back. So the COM
target acts only on **quasi-static** frames (:func:`quasi_static`): where the COM moves over the ground
slower than ``STATIC_SPEED`` body heights per second and the ZMP lies within ``STATIC_ZMP_OFFSET`` of the COM
projection (standing, bowing, sitting down slowly). The other frames near or outside the polygon are
skipped with that reason (the ZMP target covers them); on a walk that is every frame.

Displacement and passes
-----------------------
The offsets between balance poses and current poses at the key frames (log-map vectors in each joint's
local frame, translation vectors) become hierarchical B-spline displacement maps (:mod:`segue.displacement`)
over the edited window, zero at its ends inside the clip (an end of the clip is left free), and are added to
every frame of the window. The support feet are then put back where they were by the leg IK
(:func:`segue.footskate.plant_feet`), so contacts are exact again wherever the displaced hips can reach them
(:func:`plant_support_feet`). Where the smooth displacement between key frames would still slide a support
foot by more than ``MAX_FOOT_SLIDE`` body heights, the key frames near it are dropped (their poses kept) and
the map is fitted again.

**Acceptance.** A pass must make the balance better without making the motion worse. The result is measured
as the input was — the share of the window's supported frames whose target (COM or ZMP, the one balanced)
lies outside the support polygon, the mean distance outside over the supported frames (0 for a frame
inside), and the window's mean joint jerk (:func:`window_jerk`) — and a displacement is applied only if

* it makes neither balance measure of its target worse and lowers the mean distance by at least
  ``MIN_GAIN``;
* the window's mean jerk stays within ``JERK_TOLERANCE`` (10 %) of the input's, or within ``JERK_FLOOR``
  (0.5 body heights/s³) of it on a window that stands nearly still: a tenth is small against
  what separates smooth from rough motion (the captured sitting down of the paper's Fig. 9 case, frames 15–55,
  has 2.9 times the mean jerk of its in-betweened version (``inertialize``, :func:`window_jerk`), 86 against
  30 m/s³) yet leaves room for a correction of a few
  centimetres spread over a second; it refuses the maps that jerk the body back into place near a seam;
* the other target (the ZMP when balancing the COM, the COM when balancing the ZMP) lies, on average over
  the supported frames, no farther outside than ``CROSS_TOLERANCE`` (10 %) more than in the input, or
  ``CROSS_FLOOR`` body heights (0.34 cm) more where that allows more (a ZMP inside everywhere must not
  refuse every pass for a millimetre).

Jerk and the other target are compared with the input of :func:`balance_window`, not with the last pass,
so passes cannot add up past the tolerances. The map is tried at the ``SCALES`` 1, ½, ¼, … (a line search
along the step the key poses ask for), and the best scale that passes is kept; if none passes, the motion
is left as it was, with a warning naming what each scale would have made worse.

**Finest level.** A cubic B-spline level of knot spacing ``h`` has a jerk of about ``z / h³`` for an offset
``z``, so the map's finest knot spacing is kept at no less than half the smallest distance between
neighbouring key frames and held window ends (:func:`key_spacing`, ``min_spacing`` of
:func:`segue.displacement.fit_displacement`): finer levels only fit what lies between keys — with keys 6–9
frames apart in the stand → sit case, a level of 2.5-frame knots shifted the body 17 cm back in the
0.2 s before the seated frame and, before this rule, raised the mean jerk from 33 to 203 m/s³ (and the ZMP
from 12 to 57 cm outside). The key offsets are then met only approximately; the acceptance measures what the map does.

**Support feet.** After the leg IK every supporting ankle of the window is compared with its place in the
input; the supported frames where it is more than ``FOOT_EXACT`` body heights away (the displaced hips
cannot reach it, or the IK left the frame to the displacement next to such a frame) are listed in
:attr:`BalanceReport.loose_feet`, with a warning.

**Passes.** Up to ``passes`` times, the whole step — key frames, balance poses, displacement, acceptance —
runs again on the motion the last accepted pass left, with the support feet held where the input had them,
until a pass is not accepted. A second pass finds what the first left outside between its keys, or what its
scaled-down step did not reach.

Dynamic balance
---------------
The zero moment point of every frame from kinematics, gravity along ``−Scene.up`` with g in file units:
the cart-table model ``p = c − (c_h / g) · c̈`` (horizontal components, ``c_h`` the COM height above the
floor) and the multibody form ``p = Σ m_i ((z̈_i + g) x_i − ẍ_i z_i) / Σ m_i (z̈_i + g)`` over the segments of
the body model. Accelerations are Savitzky–Golay second derivatives over about ``ZMP_WINDOW`` seconds. The
segments are point masses: the rate of change of their angular momentum about their own COMs is neglected.

With ``target='zmp'`` a balance pose moves the COM so that the frame's ZMP, taken as the COM projection plus
its current dynamic offset ``p − c``, enters the polygon. That offset is not fixed: the displacement itself
accelerates the COM, and by the cart-table model a COM shift ``Δc`` spread over a bump of width ``T`` moves
the ZMP by about ``Δc · (1 + (c_h / g)(2π / T)²)`` — for key frames 0.2–0.4 s apart, several to some 25
times the static shift. Key poses added at full scale overshoot by that factor and can leave the ZMP worse
than it was. The passes and the acceptance above handle the coupling by measurement: the line search over
the scale finds the step that the amplification allows, and every pass re-measures the ZMP, accelerations
included, before the next key poses are solved. It can only improve; where the ZMP leaves the polygon for
reasons no nearby pose changes (a walk whose contacts switch feet without double support puts the ZMP 25 cm
outside the new stance foot), no pass is accepted and the motion is kept.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache

import numpy as np
from scipy.interpolate import BSpline
from scipy.ndimage import binary_dilation
from scipy.optimize import Bounds, approx_fprime, minimize
from scipy.signal import savgol_filter
from scipy.spatial import ConvexHull, QhullError
from threadpoolctl import ThreadpoolController

from .body import BodyModel, body_model, center_of_mass, segment_positions, toe_end_point
from .bodymap import BodyMap, body_root, find_body_map, point_index
from .com import com_jacobian, motion_com
from .contacts import CONTACT_POINTS, detect_contacts, intervals
from .displacement import DEGREE as DISPLACEMENT_DEGREE
from .displacement import DisplacementMap, apply_rotation_offsets, fit_displacement, rotation_offsets
from .footskate import BLEND_SECONDS, FootTargets, plant_feet
from .ik import JointLimits
from .kinematics import (
    EulerDofs,
    euler_angles,
    euler_dofs,
    end_site_positions,
    euler_rotations,
    fk,
    point_jacobian,
    reduce_tree,
    world_positions,
)
from .metrics import joint_jerk
from .motion import Motion
from .rotation import quat_angle
from .scene import Scene, infer_scene
from .skeleton import Skeleton

#: foot width, as a fraction of body height (about 9.5 cm for a 1.7 m person).
FOOT_WIDTH = 0.055
#: distance from the ankle joint back to the heel, as a fraction of body height (about 5 cm).
HEEL_BACK = 0.03
#: standard gravity, m/s².
GRAVITY = 9.80665
#: time span of the Savitzky–Golay filter that differentiates positions twice for the ZMP, seconds.
ZMP_WINDOW = 0.15
#: the largest slide of a support foot (body heights; 1.7 cm for a 1.7 m person) that balancing may leave
#: after the leg IK; key frames whose displacement slides a foot farther are dropped, FOOT_GUARD_TRIES times.
MAX_FOOT_SLIDE = 0.01
FOOT_GUARD_TRIES = 4
#: a support foot counts as exact after balancing within this many body heights of its input place; frames
#: where it is not (the leg cannot reach) are reported (:attr:`BalanceReport.loose_feet`).
FOOT_EXACT = 1e-6
#: the scales at which a pass's displacement is tried, largest first (module docstring, *Acceptance*).
SCALES = (1.0, 0.5, 0.25, 0.125, 0.0625)
#: passes of :func:`balance_window` at most (each balances what the last accepted one left).
PASSES = 3
#: a pass is applied only if it lowers the mean distance outside the polygon over the supported frames
#: (share outside × mean over the frames outside) by at least this fraction, and raises neither it nor the
#: share outside.
MIN_GAIN = 0.02
#: a pass is refused if it raises the window's mean joint jerk (:func:`window_jerk`) above (1 + JERK_TOLERANCE)
#: times the input's (module docstring, *Acceptance*).
JERK_TOLERANCE = 0.1
#: or by JERK_FLOOR body heights per s³ (0.85 m/s³ at 1.7 m), whichever allows more: a window standing still
#: has a jerk near zero, where any relative rise is infinite. The floor is below the mean jerk of the quietest
#: captured motion at hand (mixamo-beta__idle: 0.67 body heights/s³; games105__idle: 3.5).
JERK_FLOOR = 0.5
#: a pass is refused if it puts the other target (the ZMP when balancing the COM, and vice versa) farther
#: outside, on average over the supported frames, than (1 + CROSS_TOLERANCE) times the input's or CROSS_FLOOR
#: body heights (0.34 cm) more, whichever allows more.
CROSS_TOLERANCE = 0.1
CROSS_FLOOR = 0.002
#: a frame is quasi-static, where static balance (the COM target) applies, when its COM moves over the
#: ground slower than STATIC_SPEED (body heights per second; 0.43 m/s for a 1.7 m person) and its ZMP lies
#: within STATIC_ZMP_OFFSET body heights (8.5 cm) of the COM projection.
STATIC_SPEED = 0.25
STATIC_ZMP_OFFSET = 0.05
#: how close to a held end of the window (a seam) a key frame may lie, seconds.
EDGE_SECONDS = 0.2
#: L-BFGS-B memory (pairs of correction vectors): the support term makes the problem stiff, and a longer
#: memory than scipy's default of 10 about halves the evaluations.
LBFGS_MEMORY = 30
#: L-BFGS-B relative tolerance on the objective.
LBFGS_FTOL = 1e-8
#: Gauss–Newton steps that warm-start L-BFGS-B (each kept only if it lowers the objective): the objective is
#: a sum of squares nearly linear in the pose, so two or three steps land near the optimum and L-BFGS-B
#: confirms it in a few evaluations instead of some 35 from the pose itself.
GAUSS_NEWTON_STEPS = 3
#: when a balance pose moves a held support point by more than ``max_drift``, it is solved again from there
#: with the support weight (w3) this many times larger, up to SUPPORT_STIFFENING_STEPS times.
SUPPORT_STIFFENING = 10.0
SUPPORT_STIFFENING_STEPS = 2
#: forward-difference step of the residuals' Jacobian with ``gradient='finite-differences'``.
FINITE_DIFFERENCE_STEP = 1.5e-8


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
        """Number of frames ``F``."""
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
    # Per frame and edge (component arrays, few temporaries: this runs once per objective evaluation): P
    # relative to the edge's start, the nearest point's place along the edge, and what is left of P from it.
    rel_x = points[:, :1] - polygons.vertices[..., 0]
    rel_y = points[:, 1:] - polygons.vertices[..., 1]
    edge_x, edge_y = edge[..., 0], edge[..., 1]
    along = np.minimum(np.maximum((rel_x * edge_x + rel_y * edge_y) * inverse, 0.0), 1.0)
    away_x = rel_x - along * edge_x
    away_y = rel_y - along * edge_y
    nearest = np.argmin(away_x * away_x + away_y * away_y, axis=1)
    rows = np.arange(len(points))
    away = np.stack((away_x[rows, nearest], away_y[rows, nearest]), axis=1)
    distance = np.hypot(away[:, 0], away[:, 1])
    inside = (polygons.counts >= 3) & ((edge_x * rel_y - edge_y * rel_x).min(axis=1) >= 0.0)
    sign = np.where(inside, -1.0, 1.0)
    # The gradient points from the nearest boundary point to P (outwards): away / distance, or the edge's
    # outward normal when P is on the boundary.
    on_edge = distance <= 1e-12
    gradient = np.where(on_edge[:, None], normal[rows, nearest], (sign / np.where(on_edge, 1.0, distance))[:, None] * away)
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
    *,
    frames: slice = slice(None),
) -> SupportPolygons:
    """The support polygon of every frame from foot contacts ``(F, 4)`` and user-given support points; with
    ``frames``, of those frames only (the hulls are the costly part)."""
    body = find_body_map(motion.skeleton) if body is None else body
    scene = infer_scene(motion, body) if scene is None else scene
    points, active = foot_support_points(motion, body, scene, contacts)
    if support_points:
        extra, extra_active = user_support_points(motion, list(support_points))
        points = np.concatenate((points, extra), axis=1)
        active = np.concatenate((active, extra_active), axis=1)
    return convex_polygons(scene.ground(points[frames]), active[frames])


# --- Zero moment point ------------------------------------------------------------------------------------


def _derivative(values: np.ndarray, fps: float, order: int) -> np.ndarray:
    """Savitzky–Golay derivative of ``order`` along frames (per second, per second squared) over about
    ``ZMP_WINDOW`` seconds."""
    frames = len(values)
    window = max(5, int(round(ZMP_WINDOW * fps)) | 1)
    if frames < 5:
        return np.zeros_like(values)
    window = min(window, frames if frames % 2 else frames - 1)
    return savgol_filter(values, window, 3, deriv=order, delta=1.0 / fps, axis=0, mode="interp")


def zmp(motion: Motion, body: BodyModel, scene: Scene, method: str = "multibody") -> np.ndarray:
    """Zero moment point of every frame in ground-plane coordinates ``(F, 2)``, file units.

    ``method`` is ``'cart-table'`` (the COM as one point mass) or ``'multibody'`` (every segment of the body
    model; angular momentum about the segments' own COMs neglected). See the module docstring.
    """
    gravity = GRAVITY / scene.metres_per_unit
    if method == "cart-table":
        com = motion_com(motion, body)
        acceleration = _derivative(com, motion.fps, 2)
        return scene.ground(com) - (scene.height_of(com) / gravity)[:, None] * scene.ground(acceleration)
    if method != "multibody":
        raise ValueError(f"ZMP method {method!r}: expected 'cart-table' or 'multibody'")
    world_rot, world_pos = fk(motion)
    segments = segment_positions(body, world_rot, world_pos)
    acceleration = _derivative(segments, motion.fps, 2)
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
        dofs: the skeleton's Euler channels and the translation of the body root (:func:`segue.bodymap.body_root`;
            the first root when no joint carries the body, whose translation then stays fixed).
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
        """The skeleton the model was built for."""
        return self.dofs.skeleton

    @property
    def free_joints(self) -> np.ndarray:
        """Joints with at least one free channel, in skeleton order."""
        return np.unique(self.dofs.joint[self.free])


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
    mover = body_root(skeleton, body_map)
    dofs = euler_dofs(skeleton, mover)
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
    # Without position channels to carry it, the body keeps its place (the root's translation stays fixed).
    return BalanceModel(body_map, scene, body, dofs, free, lower, upper, 0.1 if mover is not None else 0.0)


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

    The defaults hold the support feet to about a millimetre for a 1.7 m person on small corrections (the
    leg IK then makes them exact): a stiffer support term makes the problem ill-conditioned for the
    quasi-Newton method and costs several times the evaluations for no visible gain. The drift grows with
    the correction (some 9 mm for a COM 14 cm outside a single foot); where it exceeds ``max_drift``,
    :func:`balance_pose` solves again from its solution with the support weight ``SUPPORT_STIFFENING``
    times larger.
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


@dataclass(frozen=True, eq=False)
class _Evaluation:
    """Eq. 10's residuals at one point ``x``: the objective is ``|balance|² + w2 |x − x0|² + |support|²``.

    ``balance (B,)``, ``balance_jacobian (B, n)``: the balance term's residuals and their Jacobian (per scaled
    variable); ``support (3P,)``, ``support_jacobian (3P, n)``: the held points' residuals and Jacobian;
    ``distance``: signed distance of the target to the polygon, body heights; ``drift``: the largest move of a
    held point, body heights.
    """

    balance: np.ndarray
    balance_jacobian: np.ndarray
    support: np.ndarray
    support_jacobian: np.ndarray
    distance: float
    drift: float


class _PoseObjective:
    """Eq. 10 for one pose, in scaled variables ``x = (free angles [rad], translation / H)``, as a sum of squared
    residuals (module docstring, *balance pose*): ``√w1 · max(0, sd(P)/H + margin)`` (or ``√w1 · cross_i / H²``
    for the paper's term), ``√w2 · (x − x0)`` and ``√w3 · (e(x) − e) / H`` per held point and axis.

    Evaluated on the skeleton reduced to the free joints (:func:`segue.kinematics.reduce_tree`): the rest of
    the body rides on them rigidly, as it does when only the free channels change. Calling it gives the value
    and the exact gradient for L-BFGS-B; :meth:`gauss_newton` takes Gauss–Newton steps from the residuals'
    Jacobians. The last evaluation is kept, so asking again at the same point costs nothing.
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
        analytic: bool = True,
    ) -> None:
        self.model = model
        self.analytic = analytic
        self.angles = angles
        self.translations = translations
        self.polygon = SupportPolygons(polygon[None], np.array([len(polygon)]))
        self.target_offset = target_offset
        self.term = term
        self.margin = margin
        self.weights = weights
        self.height = model.scene.height
        self.ground_axes = list(model.scene.ground_axes)
        self.free = len(model.free)
        self.tree = reduce_tree(model.dofs, model.free_joints, rotations, translations)
        # The segments riding on one kept joint are one rigid point mass at their centre (same COM, same
        # Jacobian): a handful of masses instead of every segment.
        joint, offset = self.tree.attach(model.body.joint, model.body.offset)
        kept, owner = np.unique(joint, return_inverse=True)
        mass = np.bincount(owner, weights=model.body.mass)
        centre = np.stack([np.bincount(owner, weights=model.body.mass * offset[:, c]) for c in range(3)], axis=1)
        names = tuple(self.tree.dofs.skeleton.names[k] for k in kept)
        self.body = BodyModel(names, mass, kept, centre / mass[:, None], model.body.sex)
        self.hold_joints, self.hold_offsets = self.tree.attach(*hold)
        self.x0 = np.concatenate((angles[model.free], translations[model.dofs.translation_joint] / self.height))
        # Where the held points are now: from the pose's own world transforms, which the reduced tree keeps.
        hold_joints, hold_offsets = hold
        self.targets = self.tree.world_pos[hold_joints] + np.einsum("pij,pj->pi", self.tree.world_rot[hold_joints], hold_offsets)
        if term == "area":
            # The paper's term: Σ_i ((P − P_i) × (P − P_{i+1}))², each cross product affine in P.
            a, b = polygon, np.roll(polygon, -1, axis=0)
            self.cross_slope = np.stack((a[:, 1] - b[:, 1], b[:, 0] - a[:, 0]), axis=1)
            self.cross_constant = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        self.evaluations = 0
        self._last: tuple[np.ndarray, _Evaluation] | None = None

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

    def evaluate(self, x: np.ndarray) -> _Evaluation:
        """The residuals, the distance and the drift at ``x``, with the residuals' Jacobians when the objective
        is analytic (kept for the next call)."""
        if self._last is not None and np.array_equal(self._last[0], x):
            return self._last[1]
        self.evaluations += 1
        h, w, n = self.height, self.weights, len(x)
        kinematics = self.kinematics(x)
        if self.analytic:
            com, jacobian = com_jacobian(self.body, kinematics)
            point_jacobian_ = jacobian[self.ground_axes]
            point_jacobian_[:, self.free :] *= h
        else:
            com = center_of_mass(self.body, kinematics.world_rot, kinematics.world_pos)
        point = com[self.ground_axes] + self.target_offset
        distance, direction = signed_distance(self.polygon, point[None])
        distance = float(distance[0]) / h
        if self.term == "distance":
            excess = distance + self.margin
            root = np.sqrt(w.balance)
            balance = np.array([root * max(excess, 0.0)])
            slope = (root / h) * direction if excess > 0.0 else np.zeros((1, 2))
        else:
            scale = np.sqrt(w.balance) / h**2
            balance = scale * (self.cross_slope @ point + self.cross_constant)
            slope = scale * self.cross_slope
        balance_jacobian = slope @ point_jacobian_ if self.analytic else None
        support, support_jacobian, drift = np.zeros(0), np.zeros((0, n)), 0.0
        if len(self.hold_joints):
            held = self.hold_positions(kinematics)
            moved = held - self.targets
            drift = float(np.sqrt(np.max(np.sum(moved**2, axis=1)))) / h
            support = (np.sqrt(w.support) / h) * moved.ravel()
            if self.analytic:
                support_jacobian = point_jacobian(kinematics, self.hold_joints, held)
                support_jacobian[..., self.free :] *= h
                support_jacobian = (np.sqrt(w.support) / h) * support_jacobian.reshape(-1, n)
        evaluation = _Evaluation(balance, balance_jacobian, support, support_jacobian if self.analytic else None, distance, drift)
        self._last = (np.array(x, dtype=float), evaluation)
        return evaluation

    def residual_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All residuals ``(R,)`` and their Jacobian ``(R, n)`` at ``x``: analytic, or by forward differences
        (one evaluation per variable)."""
        evaluation = self.evaluate(x)
        residual = np.concatenate((evaluation.balance, evaluation.support))
        if self.analytic:
            return residual, np.concatenate((evaluation.balance_jacobian, evaluation.support_jacobian))

        def residuals(y: np.ndarray) -> np.ndarray:
            at = self.evaluate(y)
            return np.concatenate((at.balance, at.support))

        return residual, approx_fprime(x, residuals, FINITE_DIFFERENCE_STEP)

    def value(self, evaluation: _Evaluation, x: np.ndarray) -> float:
        step = x - self.x0
        return float(evaluation.balance @ evaluation.balance + self.weights.closeness * (step @ step) + evaluation.support @ evaluation.support)

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """The objective and its exact gradient at ``x`` (for L-BFGS-B; an analytic objective only)."""
        evaluation = self.evaluate(x)
        gradient = 2.0 * (
            evaluation.balance @ evaluation.balance_jacobian
            + self.weights.closeness * (x - self.x0)
            + evaluation.support @ evaluation.support_jacobian
        )
        return self.value(evaluation, x), gradient

    def objective(self, x: np.ndarray) -> float:
        """The objective alone at ``x``."""
        return self.value(self.evaluate(x), x)

    def gauss_newton(self, x: np.ndarray, lower: np.ndarray, upper: np.ndarray, steps: int) -> np.ndarray:
        """Up to ``steps`` Gauss–Newton steps from ``x``, each projected on the bounds and kept only if it lowers
        the objective: ``(JᵀJ + w2 I) δ = −(Jᵀ r + w2 (x − x0))`` over the balance and support residuals."""
        closeness = self.weights.closeness
        value = self.objective(x)
        for _ in range(steps):
            residual, jacobian = self.residual_jacobian(x)
            normal = jacobian.T @ jacobian
            normal[np.diag_indices_from(normal)] += closeness
            trial = np.clip(x + np.linalg.solve(normal, -(jacobian.T @ residual + closeness * (x - self.x0))), lower, upper)
            trial_value = self.objective(trial)
            if not trial_value < value:
                break
            x, value = trial, trial_value
        return x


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
        gradient: ``'analytic'`` (the COM and point Jacobians) or ``'finite-differences'`` (forward differences
            of the residuals for the Gauss–Newton steps, scipy's two-point differences of the objective in
            L-BFGS-B, one evaluation per variable each time: for checking and comparison).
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
    analytic = gradient == "analytic"
    objective = _PoseObjective(model, rotations, angles, translations, polygon, offset, hold, term, margin, weights, analytic)
    before = objective.evaluate(objective.x0).distance

    def unchanged(reason: str, after: float = before, drift: float = 0.0) -> BalanceResult:
        return BalanceResult(rotations, translations, False, reason, before, after, drift, objective.evaluations)

    if term == "distance" and before <= -margin:
        return unchanged("already balanced")
    lower, upper = _bounds(model, objective.x0)
    options = {"maxiter": max_iterations, "maxcor": LBFGS_MEMORY, "ftol": LBFGS_FTOL}
    x, used = objective.x0, 0
    # The support term is a penalty: the feet drift in proportion to how far the COM has to go (about 5 mm
    # per 10 cm at the default weight). Where that is more than max_drift, solve again from the solution
    # with the support term SUPPORT_STIFFENING times stiffer (a penalty continuation), so a large correction
    # is not refused only because the penalty was soft.
    for stiffening in range(SUPPORT_STIFFENING_STEPS + 1):
        if stiffening:
            used += objective.evaluations
            weights = replace(weights, support=weights.support * SUPPORT_STIFFENING)
            objective = _PoseObjective(model, rotations, angles, translations, polygon, offset, hold, term, margin, weights, analytic)
        # scipy's L-BFGS-B calls BLAS on vectors of a few dozen numbers: extra BLAS threads only wait for
        # each other (several times slower on a busy machine), so one thread does it.
        with _blas_threads().limit(limits=1, user_api="blas"):
            start = objective.gauss_newton(x, lower, upper, GAUSS_NEWTON_STEPS)
            if analytic:
                solution = minimize(objective, start, jac=True, method="L-BFGS-B", bounds=Bounds(lower, upper), options=options)
            else:
                solution = minimize(
                    objective.objective, start, jac="2-point", method="L-BFGS-B", bounds=Bounds(lower, upper), options=options
                )
        x = solution.x
        final = objective.evaluate(x)
        after, drift = final.distance, final.drift
        if after > 0.0 or drift <= max_drift:
            break
    objective.evaluations += used
    if after > 0.0:
        return unchanged(f"infeasible: the target stays {after:.3g} body heights outside the support polygon", after, drift)
    if drift > max_drift:
        return unchanged(f"infeasible: the support feet would move {drift:.3g} body heights", after, drift)
    new_angles, new_translations = objective.unpack(solution.x)
    new_rotations = euler_rotations(model.dofs, new_angles[None], rotations[None], model.free_joints)[0]
    turn = float(np.degrees(quat_angle(new_rotations, rotations).max()))
    if turn > max_turn:
        return unchanged(f"infeasible: a joint would turn by {turn:.0f} degrees", after, drift)
    return BalanceResult(new_rotations, new_translations, True, "balanced", before, after, drift, objective.evaluations)


@lru_cache(maxsize=1)
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread pools of the process (found once: looking them up takes a millisecond or so)."""
    return ThreadpoolController()


def _bounds(model: BalanceModel, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds ``(n,)`` of the scaled variables (lower, upper; infinite where free): joint limits, then the
    translation.

    A range is taken at the multiple of 360° nearest the current angle (limits compare outer Euler angles
    modulo 360°) and widened to contain it, so a pose outside its limits is never thrown back into them."""
    free = len(model.free)
    angles = x0[:free]
    lower, upper = model.lower[model.free], model.upper[model.free]
    finite = np.isfinite(lower) & np.isfinite(upper)
    middle = 0.5 * (np.where(finite, lower, 0.0) + np.where(finite, upper, 0.0))
    turns = np.where(finite, np.round((angles - middle) / (2 * np.pi)), 0.0)
    step = model.max_translation
    return (
        np.concatenate((np.minimum(lower + turns * 2 * np.pi, angles), x0[free:] - step)),
        np.concatenate((np.maximum(upper + turns * 2 * np.pi, angles), x0[free:] + step)),
    )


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
class BalancePass:
    """One accepted pass of :func:`balance_window`: key poses on the motion the previous pass left, their
    displacement map, and the scale it was added at.

    Attributes:
        key_frames: the frames balanced ``(K,)``.
        results: the :class:`BalanceResult` of each key frame.
        displacement: the displacement map (at scale 1); its channels are the log-map offsets of the report's
            ``joints`` (3 each) then the translation joint's translation.
        scale: the factor the map was added with (module docstring, *Acceptance*).
        after: :func:`outside_stats` of the COM and of the ZMP over the window after this pass.
    """

    key_frames: np.ndarray
    results: tuple[BalanceResult, ...]
    displacement: DisplacementMap
    scale: float
    after: dict


@dataclass(frozen=True, eq=False)
class BalanceReport:
    """What :func:`balance_window` did.

    Attributes:
        motion: the balanced motion (every frame; only ``[start, stop]`` changed), or the input when no pass
            made the balance better.
        start, stop: the edited window (the displacement is zero at its ends inside the clip).
        target: ``'com'`` or ``'zmp'``.
        key_frames, results: the frames balanced and their :class:`BalanceResult` s, over the accepted passes.
        skipped: ``(frame, reason)`` of frames that were asked for or considered but not balanced, and of
            passes that were not applied.
        passes: the accepted :class:`BalancePass` es, in order.
        joints: the joints the rotation channels of the maps belong to.
        before, after: :func:`outside_stats` of the COM and of the ZMP over the window, before and after.
        jerk_before, jerk_after: the window's mean joint jerk (:func:`window_jerk`, body heights per s³).
        loose_feet: ``(frame, side, distance)`` of every supported frame of the window where the supporting
            ankle of the ``'left'`` or ``'right'`` leg is more than ``FOOT_EXACT`` body heights from where the
            input had it (the leg could not reach it), distance in body heights; empty when every support foot
            is exact.
    """

    motion: Motion
    start: int
    stop: int
    target: str
    key_frames: np.ndarray
    results: tuple[BalanceResult, ...]
    skipped: tuple[tuple[int, str], ...]
    passes: tuple[BalancePass, ...]
    joints: np.ndarray
    before: dict = field(default_factory=dict)
    after: dict = field(default_factory=dict)
    jerk_before: float = 0.0
    jerk_after: float = 0.0
    loose_feet: tuple[tuple[int, str, float], ...] = ()

    @property
    def displacement(self) -> DisplacementMap | None:
        """What the passes added as one map (None when no pass was applied): their maps at their scales,
        summed level by level (the levels share their knots). The passes apply them one after the other,
        which for the rotation offsets is their sum to first order; the map has no key frames of its own
        (``residual`` is empty)."""
        if not self.passes:
            return None
        depth = max(len(p.displacement.levels) for p in self.passes)
        first = max(self.passes, key=lambda p: len(p.displacement.levels)).displacement
        levels = []
        for level in range(depth):
            knots = first.levels[level].t
            coefficients = sum(p.scale * p.displacement.levels[level].c for p in self.passes if level < len(p.displacement.levels))
            levels.append(BSpline(knots, coefficients, DISPLACEMENT_DEGREE, extrapolate=False))
        return DisplacementMap(first.start, first.stop, tuple(levels), np.zeros((0, first.num_channels)), first.held)

    def summary(self) -> dict:
        """What was done, as plain JSON-able values (distances in body heights)."""
        return {
            "window": [self.start, self.stop],
            "target": self.target,
            "key_frames": [
                {
                    "frame": int(frame),
                    "pass": number,
                    "accepted": result.accepted,
                    "reason": result.reason,
                    "distance_before": result.distance_before,
                    "distance_after": result.distance_after,
                    "drift": result.drift,
                    "evaluations": result.evaluations,
                }
                for number, attempt in enumerate(self.passes, 1)
                for frame, result in zip(attempt.key_frames, attempt.results)
            ],
            "skipped": [{"frame": frame, "reason": reason} for frame, reason in self.skipped],
            "passes": [
                {"key_frames": len(attempt.key_frames), "scale": attempt.scale, "levels": len(attempt.displacement.levels), "after": attempt.after}
                for attempt in self.passes
            ],
            "before": self.before,
            "jerk_before": self.jerk_before,
            "jerk_after": self.jerk_after,
            "loose_feet": [{"frame": frame, "side": side, "distance": distance} for frame, side, distance in self.loose_feet],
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


def quasi_static(motion: Motion, model: BalanceModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where static balance is a meaningful target (module docstring, *Static or dynamic*): a bool mask
    ``(F,)``, the COM's ground speed ``(F,)`` (body heights per second) and the distance of the ZMP from the
    COM projection ``(F,)`` (body heights)."""
    scene = model.scene
    com = motion_com(motion, model.body)
    speed = np.linalg.norm(scene.ground(_derivative(com, motion.fps, 1)), axis=-1) / scene.height
    offset = np.linalg.norm(zmp(motion, model.body, scene) - scene.ground(com), axis=-1) / scene.height
    return (speed <= STATIC_SPEED) & (offset <= STATIC_ZMP_OFFSET), speed, offset


def window_balance(motion: Motion, contacts, model: BalanceModel, support_points, window: slice) -> dict:
    """:func:`outside_stats` of the COM and of the ZMP over the frames ``window``, with the motion's own
    support polygons."""
    scene = model.scene
    polygons = support_polygons(motion, contacts, model.body_map, scene, support_points, frames=window)
    com, dynamic = balance_targets(motion, model, "zmp")
    return {
        name: outside_stats(signed_distance(polygons, point[window])[0] / scene.height)
        for name, point in (("com", com), ("zmp", dynamic))
    }


def _outside_integral(stats: dict) -> float:
    """The mean over the supported frames of the distance outside (0 inside; body heights): share × mean
    over the frames outside."""
    return stats["share_outside"] * stats["mean_outside"]


def _no_worse(new: dict, old: dict) -> bool:
    """Neither the share of frames outside nor the mean distance outside over the supported frames has grown
    (beyond rounding)."""
    return new["share_outside"] <= old["share_outside"] + 1e-12 and _outside_integral(new) <= _outside_integral(old) + 1e-12


def window_jerk(motion: Motion, window: slice, scene: Scene) -> float:
    """Mean joint jerk over the frames ``window`` (body heights per s³): the joint-averaged norm of the third
    difference of the joints' world positions, over the stencils (four frames each) that touch the window (the
    measure of :func:`segue.metrics.jerk_section`)."""
    joints = motion.skeleton.num_joints
    positions = world_positions(motion[max(0, window.start - 3) : window.stop + 3])[:, :joints]
    jerk = joint_jerk(positions, motion.fps)
    return float(jerk.mean()) / scene.height if jerk.size else 0.0


def _refusal(measured: dict, jerk: float, before: dict, before_jerk: float, last: dict, target: str) -> str:
    """Why a candidate is refused (module docstring, *Acceptance*), or "" when it is acceptable: ``measured``
    and ``jerk`` are the candidate's :func:`window_balance` and :func:`window_jerk`, ``before`` and
    ``before_jerk`` the input's, ``last`` the balance the last accepted pass left."""
    if not _no_worse(measured[target], last[target]):
        return f"the {target.upper()} balance would get worse"
    if jerk > max((1.0 + JERK_TOLERANCE) * before_jerk, before_jerk + JERK_FLOOR):
        return (f"the mean jerk would rise from {before_jerk:.3g} to {jerk:.3g} body heights/s³ (at most "
                f"{JERK_TOLERANCE:.0%} or {JERK_FLOOR:g} more)")
    other = "zmp" if target == "com" else "com"
    allowed = max((1.0 + CROSS_TOLERANCE) * _outside_integral(before[other]), _outside_integral(before[other]) + CROSS_FLOOR)
    if _outside_integral(measured[other]) > allowed:
        return (
            f"the {other.upper()} would lie {_outside_integral(measured[other]):.3g} body heights outside on average "
            f"(input {_outside_integral(before[other]):.3g}, at most {allowed:.3g})"
        )
    return ""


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
    passes: int = PASSES,
) -> BalanceReport:
    """Balance the frames ``[start, stop]`` of ``motion`` (paper §2): key frames, balance poses, displacement maps,
    in passes that are kept only where they make the balance better (module docstring).

    Args:
        motion: the motion.
        contacts: foot contacts ``(F, 4)`` (a :class:`segue.contacts.Contacts` or a bool array, columns
            :data:`segue.contacts.CONTACT_POINTS`); they give the support polygons and the feet held at key frames.
        start, stop: the window, inclusive (``stop`` defaults to the last frame). The displacement is zero at
            an end inside the clip, so the window joins the rest with C2 continuity, and no key frame lies
            within ``EDGE_SECONDS`` of it; an end that is the clip's own is free.
        model: the balance model (built from the motion when None).
        support_points: user-given support points (hands on a table, a seat).
        key_frames: frames to balance in addition to the automatic ones (in the first pass).
        max_keys: most automatic key frames per pass (no cap when None: one at least every ``max_gap``
            seconds of the frames that need balance).
        target: ``'com'`` (static balance, on the quasi-static frames only) or ``'zmp'`` (dynamic balance).
        term, margin, weights: passed to :func:`balance_pose`.
        tolerance: displacement-map tolerance for rotation offsets, radians (translation: this times the body
            height).
        min_gap, max_gap: automatic key frames at least ``min_gap`` seconds apart, and every frame outside
            the polygon at most ``max_gap`` seconds from one (see :func:`select_key_frames`).
        plant: after adding the displacement, put the supporting feet back where they were with the leg IK
            (:func:`plant_support_feet`), so contacts are exact again.
        held: whether the displacement is held at zero at ``start`` and at ``stop`` (default: at an end
            inside the clip); in-betweening holds both, its target frame being a clip's last one.
        passes: most passes; each balances the motion the last accepted one left.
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
    support_points = list(support_points)
    polygons = support_polygons(motion, contacts, model.body_map, model.scene, support_points)
    window = slice(start, stop + 1)
    # The displacement is held at zero at a window end inside the clip (a seam); it needs some time to get
    # there, so no key lies closer to a held end than EDGE_SECONDS. An end of the clip is left free.
    held = (start > 0, stop < frames - 1) if held is None else tuple(held)
    edge = max(2, int(round(EDGE_SECONDS * motion.fps)))
    first, last = start + edge * held[0], stop - edge * held[1]
    skipped: list[tuple[int, str]] = []
    flight = np.flatnonzero(~polygons.supported[window]) + start
    if len(flight):
        skipped.append((int(flight[0]), f"{len(flight)} frames of the window have no support (flight): not balanced"))
    wanted = []
    for frame in key_frames:
        frame = int(frame)
        if not first <= frame <= last:
            skipped.append((frame, f"frame {frame} is outside the frames {first}..{last} that the window [{start}, {stop}] lets change"))
        elif not polygons.supported[frame]:
            skipped.append((frame, f"frame {frame} has no support (flight)"))
        else:
            wanted.append(frame)
    before = window_balance(motion, contacts, model, support_points, window)
    before_jerk = window_jerk(motion, window, model.scene)
    settings = _PassSettings(
        contacts, polygons, support_points, start, stop, first, last, held, window, target, term, margin, weights,
        tolerance, max_keys, max(1, int(round(min_gap * motion.fps))), max(1, int(round(max_gap * motion.fps))), plant,
        *_world_rotations_and_points(motion),
    )
    current, stats, accepted = motion, before, []
    for number in range(1, passes + 1):
        label = "" if number == 1 else f" (pass {number})"
        keys, results, notes = _key_poses(motion, current, model, settings, wanted if number == 1 else ())
        skipped += [(frame, reason + label) for frame, reason in notes]
        offsets = _key_offsets(current, model, keys, results)
        if not np.any(offsets):
            break
        best, refusals = None, []
        for scale in SCALES:
            candidate = _displaced(motion, current, model, settings, keys, scale * offsets)
            if candidate is None:
                refusals.append(f"at scale {scale:g} the displacement would slide a support foot")
                continue
            balanced, displacement, dropped = candidate
            measured = window_balance(balanced, contacts, model, support_points, window)
            jerk = window_jerk(balanced, window, model.scene)
            refusal = _refusal(measured, jerk, before, before_jerk, stats, target)
            if refusal:
                refusals.append(f"at scale {scale:g} {refusal}")
                continue
            if best is not None and _outside_integral(measured[target]) >= _outside_integral(best[1][target]):
                break  # smaller scales only get worse from here
            best = (balanced, measured, displacement, scale, dropped)
        if best is None or not _outside_integral(best[1][target]) < (1.0 - MIN_GAIN) * _outside_integral(stats[target]):
            why = "; ".join(refusals) if best is None else f"the best scale gains less than {MIN_GAIN:.0%}"
            if number == 1:
                warnings.warn(
                    f"frames {start}..{stop}: no displacement makes the {target.upper()} balance better without making "
                    f"the motion worse ({why}); the motion is left as it was",
                    BalanceWarning,
                    stacklevel=2,
                )
            reason = f"no scale of the displacement makes the {target.upper()} balance better by {MIN_GAIN:.0%} without making the motion worse ({why})"
            skipped.append((start, f"{reason}: not applied{label}"))
            break
        balanced, measured, displacement, scale, dropped = best
        skipped += [(frame, "dropped: the displacement around it would slide a support foot" + label) for frame in dropped]
        accepted.append(BalancePass(keys, tuple(results), displacement, scale, measured))
        current, stats = balanced, measured
    all_keys = np.concatenate([p.key_frames for p in accepted]) if accepted else np.zeros(0, dtype=np.intp)
    all_results = tuple(r for p in accepted for r in p.results)
    loose = loose_feet(motion, current, contacts, model.body_map, window, model.scene)
    if loose:
        mask = np.zeros(frames, dtype=bool)
        mask[[frame for frame, _, _ in loose]] = True
        runs = ", ".join(f"{a}-{b - 1}" if b - a > 1 else f"{a}" for a, b in intervals(mask))
        worst = max(distance for _, _, distance in loose)
        warnings.warn(
            f"frames {start}..{stop}: on {int(mask.sum())} supported frames ({runs}) a support foot is out "
            f"of the leg's reach and off its place by up to {worst:.2g} body heights",
            BalanceWarning,
            stacklevel=2,
        )
    return BalanceReport(current, start, stop, target, all_keys, all_results, tuple(skipped), tuple(accepted),
                         model.free_joints, before, stats, before_jerk, window_jerk(current, window, model.scene), loose)


@dataclass(frozen=True, eq=False)
class _PassSettings:
    """What stays fixed over the passes of :func:`balance_window` (frames are absolute)."""

    contacts: np.ndarray
    polygons: SupportPolygons
    support_points: list
    start: int
    stop: int
    first: int
    last: int
    held: tuple[bool, bool]
    window: slice
    target: str
    term: str
    margin: float
    weights: BalanceWeights
    tolerance: float
    max_keys: int | None
    min_gap: int
    max_gap: int
    plant: bool
    source_rotations: np.ndarray  # world rotations (F, J, 4) of the input
    source_points: np.ndarray  # world points with End Sites (F, J + E, 3) of the input


def _key_poses(source: Motion, motion: Motion, model: BalanceModel, settings: _PassSettings, wanted) -> tuple:
    """One pass's key frames and balance poses on ``motion``: ``(keys (K,), results, notes)``, ``notes`` the
    ``(frame, reason)`` of what was not balanced. The support polygons are the source's (its feet are put back
    where they were)."""
    scene, polygons = model.scene, settings.polygons
    com, goal = balance_targets(motion, model, settings.target)
    distance = signed_distance(polygons, goal)[0] / scene.height
    notes: list[tuple[int, str]] = []
    eligible = np.ones(motion.num_frames, dtype=bool)
    if settings.target == "com":
        eligible, speed, offset = quasi_static(motion, model)
        moving = np.flatnonzero(~eligible[settings.window] & (distance[settings.window] > -settings.margin)) + settings.start
        if len(moving):
            reason = (
                f"{len(moving)} frames near or outside the support polygon move too fast for static balance (COM faster "
                f"than {STATIC_SPEED:g} body heights/s, or ZMP farther than {STATIC_ZMP_OFFSET:g} from it; up to "
                f"{speed[moving].max():.2g} and {offset[moving].max():.2g}): not balanced for the COM (the ZMP target covers them)"
            )
            notes.append((int(moving[0]), reason))
    keys = set(
        select_key_frames(
            np.where(eligible, distance, np.nan),
            settings.first,
            settings.last,
            max_keys=settings.max_keys,
            margin=settings.margin,
            min_gap=settings.min_gap,
            max_gap=settings.max_gap,
        ).tolist()
    )
    for frame in wanted:
        if eligible[frame]:
            keys.add(frame)
        else:
            reason = f"frame {frame} moves too fast for static balance (COM {speed[frame]:.2g} body heights/s, ZMP {offset[frame]:.2g} from it)"
            notes.append((frame, reason))
    keys = np.array(sorted(keys), dtype=np.intp)
    results = []
    for frame in keys:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BalanceWarning)
            result = balance_pose(
                model,
                motion.rotations[frame],
                motion.translations[frame],
                polygons.polygon(frame),
                settings.contacts[frame],
                target_offset=goal[frame] - com[frame],
                term=settings.term,
                margin=settings.margin,
                weights=settings.weights,
            )
        if not result.accepted and result.reason.startswith("infeasible"):
            warnings.warn(f"frame {frame}: {result.reason}; the pose is left as it was", BalanceWarning, stacklevel=3)
            notes.append((int(frame), result.reason))
        results.append(result)
    return keys, results, notes


def _key_offsets(motion: Motion, model: BalanceModel, keys: np.ndarray, results: list) -> np.ndarray:
    """Displacement channels ``(K, 3 · joints + 3)`` from the poses of ``motion`` at ``keys`` to the results'
    (zero for a pose left as it was: no change, not rounding)."""
    joints, tj = model.free_joints, model.dofs.translation_joint
    if not len(keys):
        return np.zeros((0, 3 * len(joints) + 3))
    offsets = np.concatenate(
        (
            rotation_offsets(motion.rotations[keys][:, joints], np.stack([r.rotations[joints] for r in results])).reshape(len(keys), -1),
            np.stack([r.translations[tj] for r in results]) - motion.translations[keys, tj],
        ),
        axis=1,
    )
    offsets[[not r.accepted for r in results]] = 0.0
    return offsets


def _displaced(source: Motion, motion: Motion, model: BalanceModel, settings: _PassSettings, keys: np.ndarray, offsets: np.ndarray):
    """``motion`` plus the displacement map through ``offsets`` at ``keys``, support feet put back where they
    are in ``source``: ``(motion, map, dropped key frames)``, or None when the feet would slide whatever keys
    are dropped. Keys whose displacement would slide a support foot by more than ``MAX_FOOT_SLIDE`` (where
    the leg IK cannot bring it back) are dropped and the map fitted again, up to ``FOOT_GUARD_TRIES`` times."""
    scene, joints, tj = model.scene, model.free_joints, model.dofs.translation_joint
    offsets = offsets.copy()
    tolerances = np.concatenate((np.full(3 * len(joints), settings.tolerance), np.full(3, settings.tolerance * scene.height)))
    dropped: list[int] = []
    for _ in range(FOOT_GUARD_TRIES):
        if not np.any(offsets):
            return None
        spacing = key_spacing(keys[np.any(offsets != 0.0, axis=1)], settings.start, settings.stop, settings.held)
        displacement = fit_displacement(keys, offsets, settings.start, settings.stop, tolerances, held=settings.held,
                                        min_spacing=0.5 * spacing)
        balanced = apply_displacement(motion, displacement, joints, tj)
        if settings.plant:
            balanced = _plant_support_feet(source, settings.source_rotations, settings.source_points, balanced,
                                           settings.contacts, model.body_map, settings.start, settings.stop, settings.held)
        sliding = _sliding_frames(settings.source_points, world_positions(balanced, end_sites=True), settings.contacts, model.body_map)
        slid = np.flatnonzero(sliding > MAX_FOOT_SLIDE * scene.height)
        if not len(slid):
            return balanced, displacement, dropped
        near = (np.min(np.abs(keys[:, None] - slid[None, :]), axis=1) <= settings.max_gap) & np.any(offsets != 0.0, axis=1)
        dropped += keys[near].tolist()
        offsets[near] = 0.0
    return None


def key_spacing(keys: np.ndarray, start: int, stop: int, held: tuple[bool, bool]) -> float:
    """The smallest distance, in frames, between neighbouring key frames ``(K,)`` of the window ``[start,
    stop]`` and its held ends (the window's length for no key)."""
    bounds = [start] * held[0] + sorted(int(k) for k in keys) + [stop] * held[1]
    gaps = np.diff(bounds)
    return float(gaps.min()) if len(gaps) else float(stop - start)


def loose_feet(source: Motion, motion: Motion, contacts: np.ndarray, body: BodyMap, window: slice, scene: Scene) -> tuple:
    """``(frame, side, distance)`` of the supported frames of ``window`` where the supporting ankle of ``motion``
    is more than ``FOOT_EXACT`` body heights from its place in ``source`` (distance in body heights)."""
    moves = _ankle_moves(world_positions(source, end_sites=True), world_positions(motion, end_sites=True), contacts, body)
    frames = np.arange(source.num_frames)[window]
    return tuple(
        (int(frame), side, float(moves[frame, k] / scene.height))
        for k, side in enumerate(("left", "right"))
        for frame in frames[moves[window, k] > FOOT_EXACT * scene.height]
    )


def _ankle_moves(before: np.ndarray, after: np.ndarray, contacts: np.ndarray, body: BodyMap) -> np.ndarray:
    """Per frame and leg (left, right), the move ``(F, 2)`` of the ankle between two point arrays ``(F, P, 3)``
    where that foot supports (0 elsewhere)."""
    return np.stack(
        [
            np.where(contacts[:, 2 * side : 2 * side + 2].any(axis=1), np.linalg.norm(after[:, leg.end] - before[:, leg.end], axis=-1), 0.0)
            for side, leg in enumerate(body.legs)
        ],
        axis=1,
    )


def _sliding_frames(before: np.ndarray, after: np.ndarray, contacts: np.ndarray, body: BodyMap) -> np.ndarray:
    """Per frame, the largest move ``(F,)`` of the ankle of a supporting foot between two point arrays ``(F, P, 3)``."""
    return _ankle_moves(before, after, contacts, body).max(axis=1)


def plant_support_feet(
    source: Motion,
    motion: Motion,
    contacts,
    body: BodyMap,
    start: int,
    stop: int,
    held: tuple[bool, bool] = (True, True),
) -> Motion:
    """``motion`` with each foot's ankle back at its position and orientation in ``source`` on the frames of
    the window ``[start, stop]`` where it supports, by the leg IK of :func:`segue.footskate.plant_feet`, which
    blends the correction in and out and leaves a leg whose foot has not moved as it is. The root does not
    move: the balance pose put it where it should be. Where a goal (planted, or blending in or out) is out of
    the displaced hip's reach the solver stops the leg straight, a jump from the bent leg around it, so the
    frames within two blend times of those are left to the displacement. Frames outside the window, and its
    ``held`` ends, are ``source``'s."""
    contacts = _contact_array(contacts, motion.num_frames)
    return _plant_support_feet(source, *_world_rotations_and_points(source), motion, contacts, body, start, stop, held)


def _world_rotations_and_points(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World rotations ``(F, J, 4)`` and world points with End Sites ``(F, J + E, 3)`` of ``motion``, from one
    forward kinematics pass."""
    world_rot, world_pos = fk(motion)
    return world_rot, np.concatenate((world_pos, end_site_positions(motion.skeleton, world_rot, world_pos)), axis=-2)


def _plant_support_feet(
    source: Motion,
    world_rot: np.ndarray,
    points: np.ndarray,
    motion: Motion,
    contacts: np.ndarray,
    body: BodyMap,
    start: int,
    stop: int,
    held: tuple[bool, bool],
) -> Motion:
    """:func:`plant_support_feet` with the source's world rotations ``(F, J, 4)`` and world points with End
    Sites ``(F, J + E, 3)`` given (the balance passes compute them once)."""
    inside = np.zeros(motion.num_frames, dtype=bool)
    inside[start + held[0] : stop + 1 - held[1]] = True
    targets = {}
    for side, (foot, leg) in enumerate(zip(("left", "right"), body.legs)):
        goal = points[:, leg.end]
        planted = inside & contacts[:, 2 * side : 2 * side + 2].any(axis=1)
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

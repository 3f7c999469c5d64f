"""The body model: segment masses and centres of mass placed on a skeleton (de Leva 1996).

Table
-----
Segment masses (fractions of body mass) and COM positions (fraction of the segment from its first-named end)
are de Leva's adjustments of Zatsiorsky–Seluyanov (J. Biomech. 29(9), 1996, table 4), male and female. The
trunk is split into its three sub-segments (upper C7 → xiphoid, middle → omphalion, lower → mid-hip joint
centre) so that its mass follows the spine as it bends; the head segment runs from the vertex to C7.

Placement
---------
Each segment is a polyline of skeleton points in the *reference pose* (all joint rotations identity, each
joint's local translation the median over the motion's frames, or the skeleton offsets): from the body map,

* head: vertex (the End Site above the head, else a point above the head joint at de Leva's head length from
  C7) → head → neck joints → C7 (the first neck joint, or the head joint where the rig has no neck);
* trunk: C7 → spine joints → pelvis → mid-hip (midpoint of the two hip joints); the sub-segments are placed by
  de Leva's sub-segment lengths along it;
* upper arm, forearm, thigh, shank: the joint chain between the limb's points (twist bones in the chain are
  ordinary pieces of it; helper bones off the chain get nothing);
* hand: wrist → third metacarpal head (a child joint named like ``Middle1``/``Mid1``, else the hand's tip
  point, else a point along the forearm at de Leva's hand length);
* foot: ankle → toe → toe end. The heel is not a skeleton point: taking it to lie a fifth of the foot length
  behind the ankle, the foot COM sits at ``(c − 0.2) / 0.8`` of the ankle → toe-end polyline.

The COM of a segment is the point at its fraction of the polyline's arc length; it is attached to the joint
that owns the piece it falls on (a piece from a joint to its child belongs to that joint) as a fixed offset in
that joint's frame. Fingers, face joints, twist and helper bones carry no mass of their own: their mass is in
their segment. Lengths are in file units; masses in kilograms (or fractions with ``mass=1``).

Inertia
-------
Each segment's second moment about its COM, ``J = Σ m d dᵀ`` (the inertia tensor is ``tr(J) 1 − J``), comes
from de Leva's radii of gyration (:data:`DE_LEVA_RADII`, fractions of the segment length about its sagittal,
transverse and longitudinal axes) on the segment's length and axes in the reference pose: the longitudinal
axis along the segment (the trunk's sub-segments along the spine polyline, the hand from the wrist to the
third metacarpal, the foot from the ankle to the toe), the antero-posterior one the body's forward direction
(left hip × the trunk's up) made orthogonal to it (the trunk's up for a segment along forward, as the foot),
the medio-lateral one completing them. The lengths are the polyline's (trunk sub-segments: de Leva's
sub-segment lengths along the spine; head: vertex → C7; upper and lower limbs: joint to joint; hand and foot:
de Leva's lengths of the body height). In the reference pose every joint's world rotation is the identity, so
the tensors are in the owning joints' frames.
"""

from __future__ import annotations

import re

import numpy as np

from ..kinematics.com import BodyModel
from ..kinematics.forward import WorldPose
from ..model.rotation import quat_conj, quat_identity, quat_rotate
from ..model.skeleton import Skeleton
from .bodymap import BodyMap, find_body_map

#: de Leva (1996) table 4, per sex: segment -> (mass fraction, COM fraction from the first-named end).
DE_LEVA = {
    "male": {
        "head": (0.0694, 0.5002),
        "upper_trunk": (0.1596, 0.5066),
        "middle_trunk": (0.1633, 0.4502),
        "lower_trunk": (0.1117, 0.6115),
        "upper_arm": (0.0271, 0.5772),
        "forearm": (0.0162, 0.4574),
        "hand": (0.0061, 0.7900),
        "thigh": (0.1416, 0.4095),
        "shank": (0.0433, 0.4395),
        "foot": (0.0137, 0.4415),
    },
    "female": {
        "head": (0.0668, 0.4841),
        "upper_trunk": (0.1545, 0.5050),
        "middle_trunk": (0.1465, 0.4512),
        "lower_trunk": (0.1247, 0.4920),
        "upper_arm": (0.0255, 0.5754),
        "forearm": (0.0138, 0.4559),
        "hand": (0.0056, 0.7474),
        "thigh": (0.1478, 0.3612),
        "shank": (0.0481, 0.4352),
        "foot": (0.0129, 0.4014),
    },
}


#: de Leva (1996) table 4, per sex: segment -> radii of gyration as fractions of the segment length, about its
#: sagittal (antero-posterior), transverse (medio-lateral) and longitudinal axes.
DE_LEVA_RADII = {
    "male": {
        "head": (0.303, 0.315, 0.261),
        "upper_trunk": (0.505, 0.320, 0.465),
        "middle_trunk": (0.482, 0.383, 0.468),
        "lower_trunk": (0.615, 0.551, 0.587),
        "upper_arm": (0.285, 0.269, 0.158),
        "forearm": (0.276, 0.265, 0.121),
        "hand": (0.628, 0.513, 0.401),
        "thigh": (0.329, 0.329, 0.149),
        "shank": (0.251, 0.246, 0.102),
        "foot": (0.257, 0.245, 0.124),
    },
    "female": {
        "head": (0.271, 0.295, 0.261),
        "upper_trunk": (0.466, 0.314, 0.449),
        "middle_trunk": (0.433, 0.354, 0.415),
        "lower_trunk": (0.433, 0.402, 0.444),
        "upper_arm": (0.278, 0.260, 0.148),
        "forearm": (0.261, 0.257, 0.094),
        "hand": (0.531, 0.454, 0.335),
        "thigh": (0.369, 0.364, 0.162),
        "shank": (0.267, 0.263, 0.092),
        "foot": (0.299, 0.279, 0.139),
    },
}


#: de Leva's segment lengths as fractions of stature (1.741 m male, 1.735 m female): trunk sub-segments
#: (C7 → xiphoid, xiphoid → omphalion, omphalion → mid-hip), head (vertex → C7), hand (wrist → MET3), foot.
DE_LEVA_LENGTHS = {
    "male": {"trunk": (0.2421, 0.2155, 0.1457), "head": 0.2429 / 1.741, "hand": 0.0862 / 1.741, "foot": 0.2581 / 1.741},
    "female": {"trunk": (0.2280, 0.2053, 0.1815), "head": 0.2437 / 1.735, "hand": 0.0780 / 1.735, "foot": 0.2283 / 1.735},
}


#: share of the foot length (heel → toe tip) that lies behind the ankle joint centre (an estimate; the heel is
#: not a skeleton point).
HEEL_SHARE = 0.2


_TRUNK_PARTS = ("upper_trunk", "middle_trunk", "lower_trunk")


_MET3 = re.compile(r"middle1|mid1$|middle_?01", re.IGNORECASE)


def body_model(
    skeleton: Skeleton,
    body: BodyMap | None = None,
    *,
    height: float,
    sex: str = "male",
    mass: float = 1.0,
    translations: np.ndarray | None = None,
) -> BodyModel:
    """Place de Leva's segments on ``skeleton`` (see the module docstring).

    A :class:`segue.character.Character` gives the same for its skeleton, body map, height and reference pose:
    :meth:`segue.character.Character.segments`.

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy, ``J`` joints.
    body : BodyMap, optional
        Its body map (found from the joint names when None).
    height : float
        Body height in file units (``Scene.height``); sizes the head, hand and foot where the rig has no point
        for their far end.
    sex : {'male', 'female'}
        The table used.
    mass : float
        Total body mass, kilograms (1 gives fractions).
    translations : numpy.ndarray, shape (F, J, 3) or (J, 3), optional
        Local joint translations of a motion, file units; their median over frames is the reference pose's
        (the skeleton offsets when None).

    Returns
    -------
    BodyModel
        ``S`` segments, each a mass fixed in a joint's frame of the reference pose, with its second moment.
    """
    if sex not in DE_LEVA:
        raise ValueError(f"sex {sex!r}: expected 'male' or 'female'")
    if not (np.isfinite(height) and height > 0):
        raise ValueError(f"height must be a positive length in file units, got {height}")
    if not (np.isfinite(mass) and mass > 0):
        raise ValueError(f"mass must be positive, got {mass}")
    body = find_body_map(skeleton) if body is None else body
    reference = skeleton.offsets if translations is None else np.asarray(translations, dtype=float)
    if reference.ndim == 3:
        reference = np.median(reference, axis=0)
    rest = WorldPose.compute(skeleton, quat_identity((skeleton.num_joints,)), reference)
    names, joints, positions, spans = _place_segments(skeleton, body, rest.points, height, sex)
    fractions = {name: DE_LEVA[sex][_segment_kind(name)][0] for name in names}
    segment_mass = np.array([fractions[name] for name in names]) * (mass / sum(fractions.values()))
    joint_array = np.array(joints, dtype=np.intp)
    # Offsets in the owning joint's frame of the reference pose.
    local = quat_rotate(quat_conj(rest.rotations[joint_array]), np.array(positions) - rest.positions[joint_array])
    radii = np.array([DE_LEVA_RADII[sex][_segment_kind(name)] for name in names])
    lengths, axes = _segment_axes(body, rest.points, spans)
    moments = second_moments(segment_mass, lengths, radii, axes)
    for array in (segment_mass, joint_array, local, moments):
        array.setflags(write=False)
    return BodyModel(tuple(names), segment_mass, joint_array, local, sex, moments)


def second_moments(mass: np.ndarray, lengths: np.ndarray, radii: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Second moments ``J = Σ m d dᵀ`` of segments about their COMs from radii of gyration.

    Parameters
    ----------
    mass : numpy.ndarray, shape (S,)
        Segment masses.
    lengths : numpy.ndarray, shape (S,)
        Segment lengths, file units.
    radii : numpy.ndarray, shape (S, 3)
        Radii of gyration as fractions of the length, about the axes ``axes[:, :, k]``.
    axes : numpy.ndarray, shape (S, 3, 3)
        Orthonormal principal axes (columns), in the frame ``J`` is wanted in.

    Returns
    -------
    numpy.ndarray, shape (S, 3, 3)
        Mass × file units²: from the principal moments of inertia ``I_k = m (r_k ℓ)²``, ``I = Σ_k I_k a_k a_kᵀ``
        and ``J = ½ tr(I) 1 − I``.
    """
    principal = mass[:, None] * (radii * lengths[:, None]) ** 2
    inertia = np.einsum("sik,sk,sjk->sij", axes, principal, axes)
    return 0.5 * np.trace(inertia, axis1=1, axis2=2)[:, None, None] * np.eye(3) - inertia


def _segment_axes(body: BodyMap, points: np.ndarray, spans: list[tuple[np.ndarray, float]]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Lengths ``(S,)`` and principal axes ``(S, 3, 3)`` (columns: antero-posterior, medio-lateral,
    longitudinal) of segments given as ``(direction (3,), length)`` in the reference pose whose points are
    ``points (J + E, 3)`` (module docstring, *Inertia*)."""
    mid_hip = points[[body.left_leg.upper, body.right_leg.upper]].mean(axis=0)
    neck_base = body.neck[0] if body.neck else body.head
    up = _unit(points[neck_base] - mid_hip)
    forward = _unit(np.cross(points[body.left_leg.upper] - points[body.right_leg.upper], up))
    lengths, axes = [], []
    for direction, length in spans:
        along = _unit(direction) if np.linalg.norm(direction) > 1e-12 else up
        front = forward - (forward @ along) * along
        if np.linalg.norm(front) < 0.3:
            front = up - (up @ along) * along
        front = _unit(front)
        axes.append(np.stack((front, np.cross(along, front), along), axis=1))
        lengths.append(length)
    return np.array(lengths), np.array(axes)


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / max(float(np.linalg.norm(vector)), 1e-300)


def _place_segments(skeleton: Skeleton, body: BodyMap, points: np.ndarray, height: float, sex: str
                    ) -> tuple[list[str], list[int], list[np.ndarray], list[tuple[np.ndarray, float]]]:
    """The segments' names, owning joints, COM positions ``(3,)`` and ``(direction (3,), length)`` spans in
    the reference pose whose points (joints, then End Sites) are ``points (J + E, 3)`` (module docstring,
    *Placement* and *Inertia*)."""
    placer = _Placer(skeleton, points)
    table, lengths = DE_LEVA[sex], DE_LEVA_LENGTHS[sex]
    names: list[str] = []
    joints: list[int] = []
    positions: list[np.ndarray] = []
    spans: list[tuple[np.ndarray, float]] = []

    def add(name: str, chain: list[int], extra: list[np.ndarray], fraction: float, span) -> None:
        joint, position = placer.place(chain, extra, fraction)
        names.append(name)
        joints.append(joint)
        positions.append(position)
        spans.append(span)

    neck_base = body.neck[0] if body.neck else body.head
    # Head: vertex -> head -> neck -> C7, placed from C7 upwards (fraction measured from C7).
    head_chain = skeleton.chain(neck_base, body.head)
    vertex = _vertex(skeleton, body, points, neck_base, lengths["head"] * height)
    head = vertex - points[neck_base]
    add("head", head_chain, [vertex], 1.0 - table["head"][1], (head, float(np.linalg.norm(head))))
    # Trunk: C7 -> ... -> pelvis -> mid-hip, by the sub-segment lengths.
    trunk_chain = skeleton.chain(body.pelvis, neck_base)[::-1]
    mid_hip = points[[body.left_leg.upper, body.right_leg.upper]].mean(axis=0)
    total = sum(lengths["trunk"])
    arc = placer.length(trunk_chain, [mid_hip])
    start = 0.0
    for part, length in zip(_TRUNK_PARTS, lengths["trunk"]):
        ends = [placer.place(trunk_chain, [mid_hip], at / total)[1] for at in (start, start + length)]
        add(part, trunk_chain, [mid_hip], (start + table[part][1] * length) / total,
            (ends[0] - ends[1], arc * length / total))
        start += length
    for side in ("left", "right"):
        arm, leg = body.limb(f"{side}_arm"), body.limb(f"{side}_leg")
        for name, upper, lower in (("upper_arm", arm.upper, arm.middle), ("forearm", arm.middle, arm.end),
                                   ("thigh", leg.upper, leg.middle), ("shank", leg.middle, leg.end)):
            span = points[upper] - points[lower]
            add(f"{side}_{name}", placer.chain(upper, lower), [], table[name][1], (span, float(np.linalg.norm(span))))
        met3 = _third_metacarpal(skeleton, points, arm, lengths["hand"] * height)
        add(f"{side}_hand", [arm.end], [met3], table["hand"][1], (met3 - points[arm.end], lengths["hand"] * height))
        foot = [leg.end] if leg.tip is None else placer.chain(leg.end, leg.tip)
        toe_end = toe_end_point(skeleton, leg.tip)
        foot_extra = [points[toe_end]] if toe_end is not None and toe_end != leg.tip else []
        front = points[toe_end if toe_end is not None else leg.end] - points[leg.end]
        add(f"{side}_foot", foot, foot_extra, (table["foot"][1] - HEEL_SHARE) / (1.0 - HEEL_SHARE),
            (front, lengths["foot"] * height))
    return names, joints, positions, spans


def _segment_kind(name: str) -> str:
    return re.sub(r"^(left|right)_", "", name)


class _Placer:
    """Puts a point at a fraction of the arc length of a polyline of skeleton points (reference pose)."""

    def __init__(self, skeleton: Skeleton, points: np.ndarray) -> None:
        self.skeleton = skeleton
        self.points = points

    def owner(self, point: int) -> int:
        """The joint a point is fixed to: itself, or an End Site's parent joint."""
        joints = self.skeleton.num_joints
        return point if point < joints else int(self.skeleton.end_site_parents[point - joints])

    def chain(self, start: int, end: int) -> list[int]:
        """Point indices from joint ``start`` down to point ``end`` (a joint or an End Site below it)."""
        path = self.skeleton.chain(start, self.owner(end))
        return path + ([end] if end != path[-1] else [])

    def length(self, chain: list[int], extra: list[np.ndarray]) -> float:
        """The arc length of the polyline ``chain`` (point indices) then ``extra`` (world points), file units."""
        vertices = np.concatenate((self.points[chain], np.reshape(extra, (-1, 3))))
        return float(np.linalg.norm(np.diff(vertices, axis=0), axis=1).sum())

    def place(self, chain: list[int], extra: list[np.ndarray], fraction: float) -> tuple[int, np.ndarray]:
        """``(joint, world point)`` at ``fraction`` of the polyline ``chain`` (point indices) then ``extra``
        (world points fixed to the last point's joint). A piece between two consecutive points belongs to the
        joint nearer the skeleton's root; the points beyond the chain to the chain's last joint."""
        vertices = np.concatenate((self.points[chain], np.reshape(extra, (-1, 3))))
        owners = [
            self.owner(a) if self._below(self.owner(b), self.owner(a)) else self.owner(b) for a, b in zip(chain, chain[1:])
        ]
        owners += [self.owner(chain[-1])] * len(extra)
        if len(vertices) == 1:
            return self.owner(chain[0]), vertices[0]
        pieces = np.linalg.norm(np.diff(vertices, axis=0), axis=1)
        total = pieces.sum()
        if total <= 0:
            return owners[0], vertices[0]
        target = np.clip(fraction, 0.0, 1.0) * total
        ends = np.cumsum(pieces)
        k = int(min(np.searchsorted(ends, target), len(pieces) - 1))
        along = (target - (ends[k] - pieces[k])) / pieces[k] if pieces[k] > 0 else 0.0
        return owners[k], vertices[k] + along * (vertices[k + 1] - vertices[k])

    def _below(self, joint: int, ancestor: int) -> bool:
        while joint >= 0:
            if joint == ancestor:
                return True
            joint = self.skeleton.parents[joint]
        return False


def _vertex(skeleton: Skeleton, body: BodyMap, points: np.ndarray, neck_base: int, head_length: float) -> np.ndarray:
    """Top of the head: the End Site above the head or a child joint named like ``HeadTop_End``; else a point on
    the line C7 → head at the head length from C7."""
    if body.head_top is not None:
        return points[body.head_top]
    for child in skeleton.children[body.head]:
        if re.search(r"top|end", skeleton.names[child], re.IGNORECASE):
            return points[child]
    direction = points[body.head] - points[neck_base]
    norm = np.linalg.norm(direction)
    if norm < 1e-12:
        # The head sits on C7: no direction to extend along, the vertex is taken at the head joint.
        return points[body.head]
    return points[neck_base] + direction / norm * max(head_length, 1.2 * norm)


def _third_metacarpal(skeleton: Skeleton, points: np.ndarray, arm, hand_length: float) -> np.ndarray:
    """The head of the third metacarpal: a middle-finger base joint, else the hand's tip point, else a point
    beyond the wrist along the forearm at the hand length."""
    joints = skeleton.num_joints
    if arm.end < joints:
        for child in skeleton.children[arm.end]:
            if _MET3.search(skeleton.names[child]):
                return points[child]
        if arm.tip is not None:
            return points[arm.tip]
        fingers = [c for c in skeleton.children[arm.end] if not re.search(r"thumb", skeleton.names[c], re.IGNORECASE)]
        if fingers:
            return points[fingers[0]]
    elif arm.tip is not None:
        return points[arm.tip]
    direction = points[arm.end] - points[arm.middle]
    norm = np.linalg.norm(direction)
    return points[arm.end] + (direction / norm * hand_length if norm > 1e-12 else 0.0)


def toe_end_point(skeleton: Skeleton, tip: int | None) -> int | None:
    """The far end of the toes as a point index.

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton.
    tip : int or None
        The toe point (``Limb.tip``).

    Returns
    -------
    int or None
        The toe joint's End Site or first child joint (the tip itself if it is an End Site); None without a tip.
    """
    if tip is None or tip >= skeleton.num_joints:
        return tip
    sites = np.flatnonzero(skeleton.end_site_parents == tip)
    if len(sites):
        return skeleton.num_joints + int(sites[0])
    children = skeleton.children[tip]
    return children[0] if children else None

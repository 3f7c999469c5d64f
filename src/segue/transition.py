"""Transitions between clips and in-betweening inside one clip: one engine, four methods.

Both forms fill a *gap*: ``N`` new frames between a seam frame ``A`` (the last kept frame before) and a seam
frame ``B`` (the first kept frame after). Normalised time over the gap is ``s = k / (N + 1)`` for the new
frame ``k = 1 … N``; the gap lasts ``T = (N + 1) / fps`` seconds. Every method treats all joints alike: local
rotations ``(F, J, 4)`` and local translations ``(F, J, 3)`` (the root's world transform included), vectorised
over frames and joints.

Methods (``method=``)
---------------------
``interp``
    LaFAN1's baseline: translations by linear interpolation, rotations by slerp from ``A`` to ``B``.
``hermite``
    C1 at both seams: cubic Hermite offsets added to ``interp``. Translations: ``p = lerp + h10 m0 + h11 m1``
    with tangents ``m = v T - (p_B - p_A)``. Rotations in the quaternion tangent space:
    ``q = slerp(q_A, q_B, s) · exp(h10 m0 + h11 m1)`` with ``m = ω T - log(q_A⁻¹ q_B)`` (``ω`` the body-frame
    angular velocity at the seam). The slerp's body angular velocity is the constant ``log(q_A⁻¹ q_B) / T``,
    and ``exp(δ)`` adds ``δ'`` to it where ``δ = 0``, so both seams match the source velocities exactly.
``crossfade``
    Blends a track continuing ``A`` into a track leading into ``B`` with ``w = 10s³ - 15s⁴ + 6s⁵`` (zero
    first and second derivatives at both ends, so each seam keeps its own track's velocity). A track is the
    real motion where the clip has it — the frames of clip ``A`` after the cut and of clip ``B`` before it, in a
    transition — and an extrapolation elsewhere (always in in-betweening, where the gap may not be read):
    the seam pose moved on with the seam velocity decaying with ``halflife`` (the root's ground translation
    keeps its velocity: momentum), as in dead blending.
``inertialize``
    ``interp`` plus the velocity offset at each seam decayed to zero (value, velocity and acceleration)
    within ``blend_time`` by Bollo's quintic (inertialization, GDC 2016/18): at seam ``A`` the source is
    ``A`` and the target the interpolation, so the offset starts at value 0 with velocity ``v_A - v_interp``;
    seam ``B`` is the same backwards in time. The correction stays near the seams, where the source velocity
    predicts the motion, instead of spreading over the whole gap as ``hermite`` does.
``match``
    Real motion: the segments of a library (the clip itself outside its gaps, the two clips of a transition,
    and clips the caller passes as ``library=``) that best match the poses, velocities and root trajectory at
    both seams, each stretched to the gap and warped to meet both seams, blended (:mod:`segue.matching`);
    ``inertialize`` where nothing matches well enough.

Velocities at a seam come from the frames on the seam's own side only (second-order one-sided differences,
first order with two frames). Where a side has a single frame (a clip's end, LaFAN1's lone target frame) its
velocity is unknown: ``hermite`` takes the natural end of its cubic there (zero acceleration of the offset,
``m_B = -m_A / 2``), ``inertialize`` no offset (the interpolation's own velocity: there is no source velocity
to carry).

Defaults: in-betweening fills with ``match`` (:data:`DEFAULT_INBETWEEN_METHOD`), transitions with ``inertialize``
(:data:`DEFAULT_METHOD`), both with the support feet held (below). On LaFAN1's transition protocol
(``python -m benchmarks.inbetween``, ``docs/evaluation.md``, four skeleton families) ``match`` with its feet held has lower L2Q
and L2P than ``interp`` at every length on every data set and, where a segment matches (gaps from 0.3 s), lower
than ``inertialize`` (CMU at 15 frames: L2Q 0.487 against 0.600), with touchdowns in the gap nearer the truth's on
the LaFAN1 take and Bandai; where nothing matches it is ``inertialize``. A clip's own frames outside its gaps are
a library in-betweening always has; a transition's library is only its two clips (and what the caller adds), where
matching has nothing to show that a ground truth could check, so transitions keep ``inertialize``, the best method
that needs no library: alone it has lower L2Q and L2P than ``interp`` at every length on every data set, whether
it sees only the target frame or also the frames after it; ``hermite`` is better on the shortest gaps but its
whole-gap tangents overshoot on long ones (L2P at 45 frames 30 % to twice as bad as ``interp``), and ``crossfade``
can only extrapolate where the gap may not be read. Of the blend times tried, 0.5 s loses to ``interp`` on
LaFAN1's L2Q at 15 to 45 frames and 0.15 s gains less than 0.3 s wherever the gap is longer than the blend.
Holding the support feet costs a little L2Q (the legs differ from the interpolated ones) and removes most foot
skate; the evaluation states where the default with its feet held still misses the goal.

Support feet (the paper's spacetime constraints)
-------------------------------------------------
After the method, :func:`plant_support` holds the support feet still: on the new frames, each contact
interval pins the foot's ankle at one world position and orientation and the leg is solved by the analytic
limb IK (:func:`segue.footskate.plant_feet` over :mod:`segue.ik`: swivel continuity, corrections fading in
and out, the body moved only where a goal is out of reach). Intervals come from the user (``support=``,
frames of the transition or of the clip) or from the sources, through the blend (:class:`CarriedContacts`):
each source's contacts are detected on the source itself, where its feet are real — clip ``A`` after the cut
and ``B`` before its seam in a transition, the known frames ``<= A`` and ``>= B`` in in-betweening (nothing
inside a gap is read; a seam's state goes on for :data:`SEAM_CONTACT_S` where the side has no frames of its
own), the blended segments' own for ``match`` — and weighed as the blend weighs the sources; detection on the
new frames stands in where no source knows, and a foot the new frames rest on the ground is a support whatever
the sources say. They are then adjusted so that a plant never fights the sources (see :func:`plant_support`;
a plant reaching a seam is cut where the foot drifts farther than :data:`PLANT_DRIFT` from its seam pose, and
one the body walks away from splits into steps), and a swing the blend drags over the floor (a blend of a
standing and a walking clip shuffles its feet, too fast for a contact) becomes a step from plant to plant
(:func:`step_path`). The seams are held at their own poses, so the seams stay continuous and only the new
frames change.

Transitions
-----------
``transition(a, b, from_frame, to_frame, length)`` gives ``a[:from_frame + 1]``, ``length`` new frames, then
``b[to_frame:]``, with ``b`` resampled to ``a``'s frame rate and rigidly moved (a rotation about the up axis
and a shift on the ground) so that it continues from ``a``. The heading of a frame is the root's forward
direction projected on the ground; the root's forward axis (in its own frame) is the average over frames of
the body's facing (hip axis × up). Frame ``to_frame - length - 1`` of ``b`` corresponds to ``from_frame`` of
``a`` (``b`` advances ``length + 1`` frames to reach its seam), so ``b`` is placed to arrive at its seam after
the mean of the two clips' own progress over those frames: root ground displacement and heading change of
``a`` after the cut and of ``b`` before its seam, each extrapolated at its end velocity where the clip is too
short.

Choosing the cut (:func:`find_cut`): for candidate pairs ``(i, k)`` the point clouds of all joints over a
short window around frame ``i`` of ``a`` and frame ``k`` of ``b`` are compared after the optimal rotation about
the up axis and shift on the ground (Kovar, Gleicher, Pighin 2002, closed form), on a coarse grid of pairs
and then at full resolution around the best ones; the cut is ``from_frame = i``, ``to_frame = k + length +
1``. The length, where not given, is the time to change the root's ground speed from ``a``'s at the cut to
``b``'s at ``k`` at :data:`COMFORTABLE_ACCELERATION`, at least :data:`MIN_LENGTH_S`.

In-betweening
-------------
``inbetween(motion, gaps=[(A, B), …])`` regenerates the frames strictly inside each gap from frames ``<= A``
and ``>= B`` only: gaps are filled in order, each from the frames before it (earlier gaps already filled)
back to the previous gap's end and the frames after it up to the next gap's start, never from a frame inside a
gap. Frames outside gaps keep their values exactly; both ends stay where they are in the world.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .balance import BalanceReport, BalanceWarning, SupportPoint, balance_model, balance_window
from .bodymap import BodyMap, BodyMapError, body_root, find_body_map
from .contacts import Contacts, clean_runs, detect_contacts, intervals
from .footskate import BLEND_SECONDS, FEET, FootTargets, pin_targets, plant_feet, smootherstep
from .kinematics import end_site_positions, forward_kinematics, world_positions
from .metrics import CM_PER_BODY_HEIGHT
from .motion import Motion, resample
from .rotation import (
    quat_conj,
    quat_from_axis_angle,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
    quat_rotate,
    quat_slerp,
    quat_to_rotvec,
)
from .scene import Scene, infer_scene
from .skeleton import Skeleton

METHODS = ("interp", "hermite", "crossfade", "inertialize", "match")
#: the default method of transitions (module docstring, *defaults*).
DEFAULT_METHOD = "inertialize"
#: the default method of in-betweening (module docstring, *defaults*).
DEFAULT_INBETWEEN_METHOD = "match"
#: ankle ground speed (body heights / s) above which a source foot is moving at a seam, not resting (the exit
#: speed of :func:`segue.contacts.detect_contacts`).
SEAM_REST_SPEED = 0.3
#: a detected plant spanning a whole gap, with the foot apart at the two seams, glides between them if that
#: is slower than this (body heights / s; 5 cm/s at 1.7 m); else it splits in two with a step between, or,
#: where the gap is too short for a step with blends (three blends), it makes a quick step (:data:`STEP_S`).
GLIDE_SPEED = 0.03
#: seconds a quick step takes to carry the foot from one seam's pose to the other's (clipped to the gap).
STEP_S = 0.1
#: how high a step lifts the ankle (:func:`step_path`): this share of the distance it carries the foot ...
STEP_LIFT = 0.25
#: ... but no more than this (body heights; 4.25 cm at 1.7 m): a shuffle, not a stride (LaFAN1's L2P counts a
#: foot held high against the truth's as much as a foot put far off, docs/transitions.md) ...
STEP_LIFT_MAX = 0.025
#: ... reaching that height over this share of the step, and coming down over the same at its end ...
STEP_RISE = 0.35
#: ... and moving along the ground only after this share of the step, and stopping this share before its end.
STEP_HOLD = 0.15
#: a swing of the new frames slides over the floor if the blend never lifts the ankle higher than this above
#: the straight path between the plants (body heights; 3.4 cm at 1.7 m, the contact height of
#: :func:`segue.contacts.detect_contacts`) ...
SLIDE_LIFT = 0.02
#: ... while carrying it farther than this (body heights; 1.7 cm at 1.7 m): it then becomes a step ...
SLIDE_MIN = 0.01
#: ... lasting at least this (seconds), its frames taken from the plants on either side where it needs more.
SWING_S = 0.3

#: a detected plant lets go of the foot where its pose lies farther from the hip than this share of the
#: leg's length and than the unconstrained ankle, plus :data:`PLANT_SHIFT`: the foot steps rather than drag
#: the body.
PLANT_REACH = 0.99
#: how far beyond that a plant's pose may lie and still be held (body heights; 1.7 cm at 1.7 m), the body
#: shifted towards it by :func:`segue.footskate.plant_feet` where the leg cannot reach: the blend's hips trail
#: a seam's straight standing leg (an idle's) by a centimetre or so in the frames before it.
PLANT_SHIFT = 0.01
#: how many times a detected plant out of reach is split into two plants with a step between (each split
#: halves it; 6 splits cut a plant into up to 64 steps).
MAX_PLANT_SPLITS = 6
#: seconds a side's contact state at a seam goes on into a gap where the side has no frames of its own (beyond
#: it the state is unknown and detection on the new frames stands in).
SEAM_CONTACT_S = 0.25
#: contact evidence (a blend weight, :class:`CarriedContacts`) at which a foot of the new frames is in contact.
CONTACT_EVIDENCE = 0.5
#: a plant reaching a seam is cut where the new frames' foot lies farther than this from its seam pose (body
#: heights; 8.5 cm at 1.7 m): the sources put the foot elsewhere there, so it steps.
PLANT_DRIFT = 0.05
#: whether :func:`transition` balances its new frames unless told (``docs/evaluation.md``, section "Balance").
DEFAULT_BALANCE = False
#: seconds over which ``inertialize`` decays a seam's velocity offset (capped at the gap's duration).
BLEND_TIME = 0.3
#: half-life (seconds) of the seam velocity in the extrapolated tracks of ``crossfade``.
HALFLIFE = 0.15
#: frames per side used to estimate a seam velocity.
SEAM_FRAMES = 3
#: relative frame-rate difference below which two clips count as having the same rate (BVH frame times are
#: written with about six digits).
SAME_RATE = 1e-4
#: ground acceleration (body heights / s²) assumed to choose a transition length from the root speeds.
COMFORTABLE_ACCELERATION = 2.0
#: shortest and longest transition chosen automatically (seconds).
MIN_LENGTH_S = 0.25
MAX_LENGTH_S = 1.5
#: half-width (seconds) of the pose window compared by the cut search, and the number of frames sampled in it.
CUT_WINDOW_S = 0.1
CUT_WINDOW_SAMPLES = 5
#: grid spacing (seconds) of the coarse cut search.
CUT_GRID_S = 0.1


# ---------------------------------------------------------------------------------------------- validation


def check_method(method: str) -> str:
    """Return ``method`` after checking it is one of :data:`METHODS`."""
    if method not in METHODS:
        raise ValueError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    return method


def _check_library(method: str, library) -> None:
    if library is not None and method != "match":
        raise ValueError(f"a motion library is searched by method 'match' only, not {method!r}")


#: share of joints that may be named differently in two clips of one hierarchy (they are matched by place).
RENAMED_SHARE = 0.1


def on_skeleton(skeleton: Skeleton, motion: Motion) -> Motion:
    """``motion`` on ``skeleton`` (the first clip's), raising ValueError naming the first difference when the
    two do not share a skeleton.

    They share it when they have the same joint names with the same parents, perhaps listed in another order
    (GAMES-105 clips list the same tree's branches differently): joints are reordered to ``skeleton``'s
    order. An identical parents array in which a few joints (at most :data:`RENAMED_SHARE` of them) are named
    differently (CMU conversions name the finger joint ``LFingers`` or ``LeftHandIndex1``) also counts, the
    joints matched by place, with a warning. The translations of joints without position channels in
    ``skeleton`` become its offsets (small offset differences between takes: ``skeleton`` wins).
    """
    theirs = motion.skeleton
    missing = [n for n in skeleton.names if n not in theirs._index_of]
    if missing:
        renamed = [j for j, (x, y) in enumerate(zip(skeleton.names, theirs.names)) if x != y]
        same_tree = skeleton.num_joints == theirs.num_joints and np.array_equal(skeleton.parents, theirs.parents)
        if not (same_tree and len(renamed) <= RENAMED_SHARE * skeleton.num_joints):
            raise ValueError(
                f"the clips have different skeletons: joint {missing[0]!r} of the first is missing from the "
                f"second ({skeleton.num_joints} and {theirs.num_joints} joints)"
            )
        warnings.warn(
            "matching joints by their place in the hierarchy: "
            + ", ".join(f"{skeleton.names[j]!r} = {theirs.names[j]!r}" for j in renamed),
            stacklevel=2,
        )
        order = np.arange(skeleton.num_joints)
    else:
        extra = [n for n in theirs.names if n not in skeleton._index_of]
        if extra:
            raise ValueError(f"the clips have different skeletons: the second has a joint {extra[0]!r} the first lacks")
        order = np.array([theirs.index(n) for n in skeleton.names])
        for j, name in enumerate(skeleton.names):
            parent, other = skeleton.parents[j], theirs.parents[order[j]]
            mine = skeleton.names[parent] if parent >= 0 else None
            their_parent = theirs.names[other] if other >= 0 else None
            if mine != their_parent:
                raise ValueError(f"the clips have different skeletons: joint {name!r} hangs from {mine!r} in the "
                                 f"first and from {their_parent!r} in the second")
    fixed = np.array([not skeleton.position_axes(j) for j in range(skeleton.num_joints)])
    translations = np.where(fixed[:, None], skeleton.offsets, motion.translations[:, order])
    return Motion(skeleton, motion.rotations[:, order], translations, motion.fps, motion.source)


def _frame_index(value, count: int, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{what} {value!r}: expected a whole frame number")
    if not 0 <= value < count:
        raise ValueError(f"{what} {value} is out of range: the clip has frames 0 to {count - 1}")
    return int(value)


def check_gaps(gaps: Sequence[tuple[int, int]], count: int) -> list[tuple[int, int]]:
    """Gaps ``(A, B)`` sorted by ``A`` after checking each lies in a clip of ``count`` frames, has at least one
    frame strictly inside, and no two overlap (they may share an end frame)."""
    checked = []
    for gap in gaps:
        try:
            start, end = gap
        except (TypeError, ValueError):
            raise ValueError(f"gap {gap!r}: expected a pair of frames (A, B)") from None
        for value in (start, end):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise ValueError(f"gap {gap!r}: expected whole frame numbers")
        start, end = int(start), int(end)
        if start >= end:
            raise ValueError(f"gap ({start}, {end}): A must come before B")
        if start < 0 or end >= count:
            raise ValueError(f"gap ({start}, {end}) lies outside the clip (frames 0 to {count - 1})")
        if end - start < 2:
            raise ValueError(f"gap ({start}, {end}) has no frames strictly between its ends (zero length)")
        checked.append((start, end))
    if not checked:
        raise ValueError("no gaps given")
    checked.sort()
    for (a0, b0), (a1, b1) in itertools.pairwise(checked):
        if a1 < b0:
            raise ValueError(f"gaps ({a0}, {b0}) and ({a1}, {b1}) overlap")
    return checked


# ----------------------------------------------------------------------------------------- heading on the ground


def _body_map(motion: Motion) -> BodyMap | None:
    try:
        return find_body_map(motion.skeleton)
    except BodyMapError:
        return None


def yaw(angle: np.ndarray, scene: Scene) -> np.ndarray:
    """Quaternions ``(..., 4)`` of rotations by ``angle`` (radians) about the positive up *axis* (not its sign).

    Headings are angles about this axis measured from the first ground axis towards the second
    (:attr:`Scene.ground_axes`): heading ``θ`` means the direction ``cos θ · g0 + sin θ · g1``.
    """
    axis = np.zeros(3)
    axis[scene.up_axis] = 1.0
    return quat_from_axis_angle(axis, np.asarray(angle, dtype=float))


@dataclass(frozen=True)
class Facing:
    """Where the body is and which way it faces: the body's root joint and its forward axis.

    Attributes:
        joint: the joint whose world transform is the character's (the pelvis where a body map is found: on
            some rigs the skeleton's root stays at the origin and the pelvis carries the motion).
        axis: the joint's forward direction in its own frame ``(3,)``.
        scene: the scene (up axis, ground plane).
    """

    joint: int
    axis: np.ndarray
    scene: Scene

    def world(self, skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray):
        """World rotations ``(F, 4)`` and positions ``(F, 3)`` of the facing joint."""
        world_rot, world_pos = forward_kinematics(skeleton, rotations, translations)
        return world_rot[..., self.joint, :], world_pos[..., self.joint, :]

    def headings(self, skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """Heading angles ``(F,)`` (radians about the positive up axis, see :func:`yaw`, unwrapped)."""
        forward = quat_rotate(self.world(skeleton, rotations, translations)[0], self.axis)
        g0, g1 = self.scene.ground_axes
        return np.unwrap(np.arctan2(forward[..., g1], forward[..., g0]))

    def momentum(self, skeleton: Skeleton) -> Momentum:
        """The joints carrying the body through the world (see :meth:`Momentum.of`)."""
        return Momentum.of(skeleton, self.joint, self.scene.up)


@dataclass(frozen=True)
class Momentum:
    """Joints whose horizontal translation keeps its velocity when a side is extrapolated; ``up`` is the world
    up vector."""

    skeleton: Skeleton
    joints: np.ndarray
    up: np.ndarray

    @classmethod
    def of(cls, skeleton: Skeleton, body_root: int, up: np.ndarray) -> Momentum:
        """The joints from the skeleton's root down to ``body_root`` (the pelvis) that have position channels."""
        chain = skeleton.chain(_root_of(skeleton, body_root), body_root)
        return cls(skeleton, np.array([j for j in chain if skeleton.position_axes(j)], dtype=np.intp), up)

    def up_in_parents(self, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """The up direction in each joint's parent frame ``(M, 3)`` at one pose (``(J, 4)``, ``(J, 3)``)."""
        world_rot = forward_kinematics(self.skeleton, rotations, translations)[0]
        parents = self.skeleton.parents[self.joints]
        ups = quat_rotate(quat_conj(world_rot[np.maximum(parents, 0)]), self.up)
        return np.where((parents < 0)[:, None], self.up, ups).reshape(-1, 3)


def _root_of(skeleton: Skeleton, joint: int) -> int:
    while skeleton.parents[joint] >= 0:
        joint = int(skeleton.parents[joint])
    return joint


def find_facing(motion: Motion, scene: Scene | None = None, body: BodyMap | None = None, sample: int = 200) -> Facing:
    """The :class:`Facing` of ``motion``: the pelvis (else the first root) and its forward axis, the body's
    facing (left-to-right hip axis crossed with up) brought into the joint's frame and averaged over
    ``sample`` frames at most; without a body map, the scene's forward direction at the first frame."""
    body = _body_map(motion) if body is None else body
    scene = infer_scene(motion, body) if scene is None else scene
    joint = body.pelvis if body is not None else int(motion.skeleton.roots[0])
    frames = np.unique(np.linspace(0, motion.num_frames - 1, min(sample, motion.num_frames)).astype(int))
    if body is None:
        frames = frames[:1]
    world_rot, world_pos = forward_kinematics(motion.skeleton, motion.rotations[frames], motion.translations[frames])
    if body is not None:
        hips = world_pos[:, body.left_leg.upper] - world_pos[:, body.right_leg.upper]
        facing = scene.horizontal(np.cross(hips, scene.up))
    else:
        facing = scene.forward[None]
    facing = facing / np.maximum(np.linalg.norm(facing, axis=-1, keepdims=True), 1e-300)
    local = quat_rotate(quat_conj(world_rot[:, joint]), facing).mean(axis=0)
    norm = np.linalg.norm(local)
    if norm < 1e-9:
        raise ValueError("cannot find which way the body faces (its facing averages to nothing over the clip)")
    return Facing(joint, local / norm, scene)


def turn_on_ground(
    rotations: np.ndarray, translations: np.ndarray, roots: np.ndarray, angle: float, pivot: np.ndarray,
    target: np.ndarray, scene: Scene,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotate motion arrays ``(F, J, ·)`` about the vertical line through ground point ``pivot (3,)`` by
    ``angle`` (radians, see :func:`yaw`) and move that line to ``target (3,)``; heights are kept.

    Only the roots' values change (their rotations and translations are world values)."""
    turn = yaw(angle, scene)
    rotations = rotations.copy()
    translations = translations.copy()
    shift = scene.horizontal(target - pivot)
    rotations[:, roots] = quat_mul(turn, rotations[:, roots])
    relative = scene.horizontal(translations[:, roots] - pivot)
    vertical = translations[:, roots] - relative
    translations[:, roots] = vertical + quat_rotate(turn, relative) + shift
    return rotations, translations


# ------------------------------------------------------------------------------------------------- seams


@dataclass(frozen=True)
class _Side:
    """Known frames on one side of a gap, ordered away from the seam (the seam frame first).

    ``rotations (k, J, 4)``, ``translations (k, J, 3)``; ``direction`` is -1 before the gap (going away from
    the seam goes back in time) and +1 after it.
    """

    rotations: np.ndarray
    translations: np.ndarray
    direction: int

    @classmethod
    def before(cls, rotations: np.ndarray, translations: np.ndarray) -> _Side:
        return cls(rotations[::-1][:SEAM_FRAMES], translations[::-1][:SEAM_FRAMES], -1)

    @classmethod
    def after(cls, rotations: np.ndarray, translations: np.ndarray) -> _Side:
        return cls(rotations[:SEAM_FRAMES], translations[:SEAM_FRAMES], 1)

    @property
    def rotation(self) -> np.ndarray:
        return self.rotations[0]

    @property
    def translation(self) -> np.ndarray:
        return self.translations[0]

    def velocities(self, fps: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Body-frame angular velocities ``(J, 3)`` (rad/s) and translation velocities ``(J, 3)`` (units/s) at
        the seam, forward in time; None with a single frame."""
        count = len(self.rotations)
        if count < 2:
            return None
        steps = quat_to_rotvec(quat_mul(quat_conj(self.rotations[:-1]), self.rotations[1:]))
        moves = np.diff(self.translations, axis=0)
        if count >= 3:  # second-order one-sided difference: (3 d1 - d2) / 2
            omega, velocity = 1.5 * steps[0] - 0.5 * steps[1], 1.5 * moves[0] - 0.5 * moves[1]
        else:
            omega, velocity = steps[0], moves[0]
        scale = self.direction * fps
        return omega * scale, velocity * scale

    def extrapolate(self, count: int, fps: float, halflife: float, momentum: Momentum):
        """``count`` frames going from the seam into the gap (nearest first): the seam pose moved on with the
        seam velocity decaying with ``halflife`` seconds, except that the joints of ``momentum`` keep the
        horizontal part of their translation velocity. Returns rotations and translations ``(count, J, ·)``."""
        joints = self.rotations.shape[1]
        velocities = self.velocities(fps)
        if velocities is None:
            return (np.broadcast_to(self.rotation, (count, joints, 4)).copy(),
                    np.broadcast_to(self.translation, (count, joints, 3)).copy())
        omega, velocity = (-self.direction * v for v in velocities)  # into the gap
        times = np.arange(1, count + 1)[:, None, None] / fps
        tau = halflife / np.log(2.0)
        travel = tau * (1.0 - np.exp(-times / tau))
        rotations = quat_mul(self.rotation, quat_from_rotvec(travel * omega))
        moved = travel * velocity
        kept, up = momentum.joints, momentum.up_in_parents(self.rotation, self.translation)
        vertical = np.sum(velocity[kept] * up, axis=-1, keepdims=True) * up
        moved[:, kept] = travel * vertical + times * (velocity[kept] - vertical)
        return rotations, self.translation + moved


def _decay(u: np.ndarray) -> np.ndarray:
    """Bollo's quintic offset decay with value 0, unit slope and zero curvature at ``u = 0`` and value, slope
    and curvature 0 at ``u >= 1``: ``u (1 + 3u) (1 - u)³``."""
    u = np.clip(u, 0.0, 1.0)
    return u * (1.0 + 3.0 * u) * (1.0 - u) ** 3


def _tangents(before: _Side, after: _Side, fps: float, duration: float, natural: bool):
    """Interpolation chords and seam tangent offsets in normalised time, for rotations and translations.

    Returns ``(chord_rot, chord_trans, (m0_rot, m0_trans), (m1_rot, m1_trans))``: chords ``(J, 3)``
    (``log(q_A⁻¹ q_B)`` and ``p_B - p_A``) and the seam velocities minus the chord's, times the gap's
    duration. A side with one frame has no velocity of its own: with ``natural`` it takes the natural end of
    the cubic (zero acceleration, ``-m_other / 2``), else no offset (the chord's velocity).
    """
    chord_rot = quat_to_rotvec(quat_mul(quat_conj(before.rotation), after.rotation))
    chord_trans = after.translation - before.translation
    zero = (np.zeros_like(chord_rot), np.zeros_like(chord_trans))
    start = before.velocities(fps)
    end = after.velocities(fps)
    m0 = zero if start is None else (start[0] * duration - chord_rot, start[1] * duration - chord_trans)
    m1 = zero if end is None else (end[0] * duration - chord_rot, end[1] * duration - chord_trans)
    if natural and start is None:
        m0 = (-0.5 * m1[0], -0.5 * m1[1])
    elif natural and end is None:
        m1 = (-0.5 * m0[0], -0.5 * m0[1])
    return chord_rot, chord_trans, m0, m1


def _with_offsets(before: _Side, chord_rot, chord_trans, s, offset_rot, offset_trans):
    """``slerp(q_A, q_B, s) · exp(offset_rot)`` and ``lerp(p_A, p_B, s) + offset_trans`` over ``(N, J, ·)``."""
    s = s[:, None, None]
    # The offset multiplies on the right of the slerp (not inside its exponential), so that where it is
    # zero it adds its rate to the slerp's body angular velocity at both seams.
    rotations = quat_mul(quat_mul(before.rotation, quat_from_rotvec(s * chord_rot)), quat_from_rotvec(offset_rot))
    translations = before.translation + s * chord_trans + offset_trans
    return quat_normalize(rotations), translations


def fill_gap(
    before: _Side,
    after: _Side,
    count: int,
    fps: float,
    method: str,
    momentum: Momentum | None = None,
    *,
    blend_time: float = BLEND_TIME,
    halflife: float = HALFLIFE,
    lead_out: tuple[np.ndarray, np.ndarray] | None = None,
    lead_in: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(count, J, 4)`` and translations ``(count, J, 3)`` of the frames strictly between two seams.

    ``before`` and ``after`` hold the known frames on each side; ``lead_out`` (frames continuing ``before``
    into the gap, nearest first) and ``lead_in`` (frames leading into ``after``, in time order, ending just
    before the seam) are real source frames that ``crossfade`` uses where they exist (up to ``count`` each).
    ``momentum`` names the joints whose horizontal translation keeps its velocity in ``crossfade``'s
    extrapolations (needed by that method only).
    """
    check_method(method)
    duration = (count + 1) / fps
    s = np.arange(1, count + 1) / (count + 1)
    if method == "interp":
        rotations = quat_slerp(before.rotation, after.rotation, s[:, None])
        translations = before.translation + s[:, None, None] * (after.translation - before.translation)
        return rotations, translations
    if method == "crossfade":
        if momentum is None:
            raise ValueError("crossfade needs the joints that carry the body (momentum)")
        out_rot, out_trans = _track(before, lead_out, count, fps, halflife, momentum)
        in_rot, in_trans = _track(after, None if lead_in is None else tuple(x[::-1] for x in lead_in), count, fps,
                                  halflife, momentum)
        w = smootherstep(s)
        rotations = quat_slerp(out_rot, in_rot[::-1], np.broadcast_to(w[:, None], out_rot.shape[:2]))
        translations = (1.0 - w)[:, None, None] * out_trans + w[:, None, None] * in_trans[::-1]
        return rotations, translations
    chord_rot, chord_trans, m0, m1 = _tangents(before, after, fps, duration, natural=method == "hermite")
    if method == "hermite":
        h10 = (s * (1.0 - s) ** 2)[:, None, None]
        h11 = (-(s**2) * (1.0 - s))[:, None, None]
        offsets = [h10 * a + h11 * b for a, b in zip(m0, m1)]
    else:  # inertialize
        reach = min(1.0, blend_time / duration)
        rise = (reach * _decay(s / reach))[:, None, None]
        fall = (reach * _decay((1.0 - s) / reach))[:, None, None]
        offsets = [rise * a - fall * b for a, b in zip(m0, m1)]
    return _with_offsets(before, chord_rot, chord_trans, s, *offsets)


def _track(side: _Side, real, count: int, fps: float, halflife: float, momentum):
    """``count`` frames going from ``side``'s seam into the gap (nearest first): the ``real`` source frames
    (same order) where given, then the extrapolation of the last of them (or of the seam itself)."""
    if real is None or not len(real[0]):
        return side.extrapolate(count, fps, halflife, momentum)
    real_rot, real_trans = (np.asarray(x)[:count] for x in real)
    missing = count - len(real_rot)
    if missing <= 0:
        return real_rot, real_trans
    # Seen from the last real frame, the real frames and the side lie away from the gap.
    last = _Side(
        np.concatenate((real_rot[::-1], side.rotations))[:SEAM_FRAMES],
        np.concatenate((real_trans[::-1], side.translations))[:SEAM_FRAMES],
        side.direction,
    )
    rot, trans = last.extrapolate(missing, fps, halflife, momentum)
    return np.concatenate((real_rot, rot)), np.concatenate((real_trans, trans))


# ---------------------------------------------------------------------------------------------- in-betweening


def inbetween(motion: Motion, gaps: Sequence[tuple[int, int]], method: str | None = None, support=None,
              **options) -> Motion:
    """The motion of :func:`inbetween_result`: every gap's frames regenerated from the frames around it."""
    return inbetween_result(motion, gaps, method, support, **options).motion


@dataclass(frozen=True)
class InbetweenResult:
    """In-betweening and what it used.

    Attributes:
        motion: the motion with every gap filled.
        gaps: the gaps ``(A, B)``, sorted.
        contacts: the foot contacts of ``motion`` (:func:`support_contacts`); None without legs.
        balance: per gap, what balancing it did (:func:`segue.balance.balance_window`); empty when not asked.
    """

    motion: Motion
    gaps: tuple[tuple[int, int], ...]
    contacts: Contacts | None
    balance: tuple[BalanceReport, ...] = ()


def inbetween_result(
    motion: Motion,
    gaps: Sequence[tuple[int, int]],
    method: str | None = None,
    support=None,
    *,
    balance: bool = False,
    balance_target: str = "com",
    support_points: Sequence[SupportPoint] = (),
    scene: Scene | None = None,
    blend_time: float = BLEND_TIME,
    halflife: float = HALFLIFE,
    library=None,
) -> InbetweenResult:
    """Regenerate the frames strictly inside each gap ``(A, B)`` from the frames ``<= A`` and ``>= B``.

    Frames outside the gaps keep their values exactly; nothing inside a gap is read (it may hold garbage).
    Gaps may share an end frame but not overlap. ``method`` is one of :data:`METHODS`; None (the default) is
    :data:`DEFAULT_INBETWEEN_METHOD`, ``match``, which fills a gap no library segment matches with
    ``inertialize`` quietly (``method="match"`` warns :class:`segue.matching.MatchFallback` then, and
    :func:`segue.matching.match_inbetween` reports what filled each gap). ``support`` holds the support feet still
    (:func:`plant_support`): None carries them from the frames around each gap through the blend
    (:class:`CarriedContacts`; with ``match``, the segments' own contacts); ``False`` leaves the feet as the
    method made them; intervals given as ``"left:41-55,right:60-70"`` or ``{"left": [(41, 55)], ...}`` are frames of
    the motion (inclusive), each inside one gap ``A..B``. ``balance`` balances each gap's frames
    (:func:`balance_gaps`, with ``balance_target`` and the extra ``support_points``, frames of the motion).
    ``scene`` (default: inferred from the frames outside the gaps) gives the up axis and body height.
    ``library`` (method ``match`` only): clips or a :class:`segue.matching.MotionLibrary` of the same skeleton
    searched besides the clip itself, or a :class:`segue.matching.GapMatcher` (which records what filled each
    gap). See the module docstring for the methods. Returns the filled motion with the contacts it used and the
    balance reports.
    """
    quiet = method is None
    method = check_method(DEFAULT_INBETWEEN_METHOD if method is None else method)
    check_balance_target(balance_target)
    _check_library(method, library)
    gaps = check_gaps(gaps, motion.num_frames)
    outside = np.ones(motion.num_frames, dtype=bool)
    for start, end in gaps:
        outside[start + 1 : end] = False
    known = motion[np.flatnonzero(outside)]
    body = _body_map(known)
    if scene is None:
        scene = infer_scene(known, body)
    body_root = body.pelvis if body is not None else int(motion.skeleton.roots[0])
    momentum = Momentum.of(motion.skeleton, body_root, scene.up)
    masks = _gap_support(support, gaps)
    matcher = None
    if method == "match":
        from .matching import GapMatcher, MatchFallback  # matching builds on this module

        matcher = library if isinstance(library, GapMatcher) else GapMatcher.for_inbetween(
            motion, gaps, library, scene=scene, blend_time=blend_time)
    if body is None and any(m is not None for m in masks):
        raise ValueError("support feet need a body map (legs) of the skeleton")
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    held: list[dict[str, np.ndarray] | None] = [None] * len(gaps)
    for index, (start, end) in enumerate(gaps):
        # Known frames only: back to the previous gap's end (filled already) and up to the next gap's start.
        first = gaps[index - 1][1] if index else 0
        last = gaps[index + 1][0] if index + 1 < len(gaps) else motion.num_frames - 1
        before = _Side.before(rotations[max(first, start - SEAM_FRAMES + 1) : start + 1],
                              translations[max(first, start - SEAM_FRAMES + 1) : start + 1])
        after = _Side.after(rotations[end : min(last, end + SEAM_FRAMES - 1) + 1],
                            translations[end : min(last, end + SEAM_FRAMES - 1) + 1])
        carried = None
        if matcher is not None:
            with warnings.catch_warnings():
                if quiet:  # the default's fallback is part of it (docstring)
                    warnings.simplefilter("ignore", MatchFallback)
                new_rot, new_trans = matcher.fill(before, after, end - start - 1, (start, end))
            carried = matcher.fills[-1].carried()
        else:
            new_rot, new_trans = fill_gap(before, after, end - start - 1, motion.fps, method, momentum,
                                          blend_time=blend_time, halflife=halflife)
        if support is None and body is not None and carried is None:
            carried = _seam_contacts(motion.with_arrays(rotations, translations), first, start, end, last, body, scene)
        rotations[start + 1 : end] = new_rot
        translations[start + 1 : end] = new_trans
        if support is not False and body is not None and masks[index] != {}:
            filled, held[index] = hold_support(motion.with_arrays(rotations, translations), start, end,
                                               masks[index], context=(first, last), body=body, scene=scene,
                                               carried=carried)
            rotations, translations = filled.rotations, filled.translations
    filled = motion.with_arrays(rotations, translations)
    contacts = None if body is None else support_contacts(filled, gaps, held, body, scene)
    reports: tuple[BalanceReport, ...] = ()
    if balance:
        filled, reports = balance_gaps(filled, gaps, contacts, target=balance_target, support_points=support_points,
                                       body=body, scene=scene)
    return InbetweenResult(filled, tuple(gaps), contacts, reports)


def _seam_contacts(motion: Motion, first: int, start: int, end: int, last: int, body: BodyMap,
                   scene: Scene) -> CarriedContacts:
    """The contacts of the known frames ``first..start`` and ``end..last`` around a gap (detected on those two
    pieces only: nothing inside the gap is read) carried into the gap's frames ``start..end``
    (:func:`carried_from_seams`)."""
    frames = np.r_[first : start + 1, end : last + 1]
    feet = foot_contacts(detect_contacts(motion[frames], body, scene, breaks=[start - first + 1]))
    return carried_from_seams(feet[start - first], feet[start - first + 1], end - start - 1, motion.fps)


def _gap_support(support, gaps: list[tuple[int, int]]) -> list[dict[str, np.ndarray] | None]:
    """Per gap, the masks over frames ``A..B`` of user support intervals (frames of the motion; ``{}`` for a
    gap without any: its feet are left alone), or None everywhere to detect them."""
    if support is None or support is False:
        return [None] * len(gaps)
    spans = parse_support(support) if isinstance(support, str) else support
    per_gap: list[dict] = [{} for _ in gaps]
    for foot, items in spans.items():
        for span in items:
            start, stop = (int(v) for v in span)
            home = [k for k, (a, b) in enumerate(gaps) if a <= start and stop <= b]
            if not home:
                raise ValueError(f"support {foot}:{start}-{stop} lies in no gap (each interval must lie within "
                                 "the frames A to B of one gap)")
            per_gap[home[0]].setdefault(foot, []).append((start, stop))
    return [_support_masks(s, a, b, f"the gap has frames {a} to {b}") if s else {}
            for s, (a, b) in zip(per_gap, gaps)]


# ------------------------------------------------------------------------------------------------- the cut


@dataclass(frozen=True)
class Cut:
    """Where a transition leaves clip ``a`` and joins clip ``b``.

    Attributes:
        from_frame: last frame of ``a`` kept (a frame of ``a``).
        to_frame: first frame of ``b`` kept (a frame of ``b`` as given, at ``b``'s own frame rate).
        length: number of new frames between them (at ``a``'s frame rate).
        cost: pose distance between frame ``from_frame`` of ``a`` and the frame of ``b`` ``length + 1`` frames
            before ``to_frame``: root mean square distance of the joints over the compared window after the
            best alignment on the ground, in body heights; None where that frame of ``b`` does not exist.
        reason: one line saying what was chosen and why.
    """

    from_frame: int
    to_frame: int
    length: int
    cost: float | None
    reason: str


def _window_offsets(fps: float) -> np.ndarray:
    half = max(1, round(CUT_WINDOW_S * fps))
    return np.unique(np.round(np.linspace(-half, half, CUT_WINDOW_SAMPLES)).astype(int))


def _clouds(positions: np.ndarray, offsets: np.ndarray, scene: Scene):
    """Per frame: the joint point cloud over the window ``frame + offsets`` (clipped to the clip), split into
    centred ground coordinates ``(F, P, 2)``, their squared norm ``(F,)`` and heights ``(F, P)``."""
    frames = np.clip(np.arange(len(positions))[:, None] + offsets, 0, len(positions) - 1)
    cloud = positions[frames].reshape(len(positions), -1, 3)
    ground = scene.ground(cloud)
    ground = ground - ground.mean(axis=1, keepdims=True)
    return ground, np.sum(ground**2, axis=(1, 2)), scene.height_of(cloud)


def _pair_costs(a, b, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Squared point-cloud distances of the frame pairs ``(rows[n], columns[n])`` after the best rotation about
    the up axis and shift on the ground (Kovar, Gleicher, Pighin 2002): with centred ground clouds the best
    rotation leaves ``|a|² + |b|² - 2 |(Σ a·b, Σ a × b)|``; heights do not move."""
    ga, na, ha = (x[rows] for x in a)
    gb, nb, hb = (x[columns] for x in b)
    dot = np.einsum("npk,npk->n", ga, gb)
    cross = np.einsum("np,np->n", ga[..., 1], gb[..., 0]) - np.einsum("np,np->n", ga[..., 0], gb[..., 1])
    return na + nb - 2.0 * np.hypot(dot, cross) + np.sum((ha - hb) ** 2, axis=1)


def _grid_costs(a, b, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """The same for every pair of ``rows × columns`` ``(R, C)``, by matrix products over the points."""
    ga, na, ha = (x[rows] for x in a)
    gb, nb, hb = (x[columns] for x in b)
    dot = ga[..., 0] @ gb[..., 0].T + ga[..., 1] @ gb[..., 1].T
    cross = ga[..., 1] @ gb[..., 0].T - ga[..., 0] @ gb[..., 1].T
    heights = np.sum(ha**2, axis=1)[:, None] + np.sum(hb**2, axis=1)[None] - 2.0 * ha @ hb.T
    return na[:, None] + nb[None] - 2.0 * np.hypot(dot, cross) + heights


def _ground_speeds(facing: Facing, motion: Motion) -> np.ndarray:
    """Ground speed of the body's root ``(F,)`` in body heights per second (central differences)."""
    position = facing.scene.ground(facing.world(motion.skeleton, motion.rotations, motion.translations)[1])
    if len(position) < 2:
        return np.zeros(len(position))
    return np.linalg.norm(np.gradient(position, axis=0), axis=-1) * motion.fps / facing.scene.height


def length_for(speed_from: np.ndarray, speed_to: np.ndarray, fps: float) -> np.ndarray:
    """Transition lengths (frames) for root ground speeds (body heights / s): the time to change speed at
    :data:`COMFORTABLE_ACCELERATION`, between :data:`MIN_LENGTH_S` and :data:`MAX_LENGTH_S`."""
    seconds = np.clip(np.abs(speed_to - speed_from) / COMFORTABLE_ACCELERATION, MIN_LENGTH_S, MAX_LENGTH_S)
    return np.maximum(1, np.round(seconds * fps)).astype(int)


def find_cut(
    a: Motion,
    b: Motion,
    from_frame: int | None = None,
    to_frame: int | None = None,
    length: int | None = None,
    *,
    facing: Facing | None = None,
) -> Cut:
    """Choose what is not given of ``from_frame`` (of ``a``), ``to_frame`` and ``length`` (of ``b``, which
    must be at ``a``'s frame rate here) by the smallest pose distance (see the module docstring).

    Frame ``k = to_frame - length - 1`` of ``b`` is compared with ``from_frame`` of ``a``: the transition then
    replays ``b``'s progress from a pose like ``a``'s. Pairs are searched on a grid of :data:`CUT_GRID_S`
    seconds, then at every frame around the five best grid pairs.
    """
    facing = find_facing(a) if facing is None else facing
    scene = facing.scene
    fps = a.fps
    offsets = _window_offsets(fps)
    clouds_a = _clouds(world_positions(a), offsets, scene)
    clouds_b = _clouds(world_positions(b), offsets, scene)
    speed_a, speed_b = _ground_speeds(facing, a), _ground_speeds(facing, b)
    count_b = b.num_frames

    def evaluate(rows: np.ndarray, columns: np.ndarray):
        """Valid candidates ``(i, k, length, squared cost)`` as flat arrays: ``rows × columns`` (frames of
        ``a`` and frames ``k`` of ``b``), or with ``to_frame`` given one ``k`` per row, set by the length."""
        if to_frame is not None:
            n = np.full(len(rows), length) if length is not None else length_for(speed_a[rows], speed_b[to_frame], fps)
            k = to_frame - n - 1
            keep = k >= 0
            rows, k, n = rows[keep], k[keep], n[keep]
            return rows, k, n, _pair_costs(clouds_a, clouds_b, rows, k)
        i, k = (x.ravel() for x in np.meshgrid(rows, columns, indexing="ij"))
        n = np.full(len(i), length) if length is not None else length_for(speed_a[i], speed_b[k], fps)
        cost = _grid_costs(clouds_a, clouds_b, rows, columns).ravel()
        keep = k + n + 1 <= count_b - 1
        return i[keep], k[keep], n[keep], cost[keep]

    step = max(1, round(CUT_GRID_S * fps))
    rows = np.array([from_frame]) if from_frame is not None else np.arange(0, a.num_frames, step)
    i, k, _, cost = evaluate(rows, np.arange(0, count_b, step))
    if not len(i):
        if to_frame is not None:
            raise ValueError(
                f"to_frame {to_frame} leaves too few frames of the second clip before it to compare poses: "
                "give from_frame and length as well"
            )
        needed = (length if length is not None else int(length_for(np.zeros(1), np.zeros(1), fps)[0])) + 2
        raise ValueError(f"the second clip is too short for a transition: it needs at least {needed} frames")
    examined = len(i)
    near_rows, near_columns = set(), set()
    for index in np.argsort(cost)[:5]:
        near_rows.update(range(max(0, i[index] - step + 1), min(a.num_frames, i[index] + step)))
        near_columns.update(range(max(0, k[index] - step + 1), min(count_b, k[index] + step)))
    fine_rows = rows if from_frame is not None else np.array(sorted(near_rows))
    fine = evaluate(fine_rows, np.array(sorted(near_columns)))
    examined += len(fine[0])
    pick = int(np.argmin(fine[3]))
    chosen_i, chosen_k, chosen_n = (int(x[pick]) for x in fine[:3])
    points = clouds_a[2].shape[1]
    distance = float(np.sqrt(max(fine[3][pick], 0.0) / points) / scene.height)
    searched = [name for name, value in (("from", from_frame), ("to", to_frame), ("length", length)) if value is None]
    reason = (
        f"searched {'/'.join(searched)} over {examined} frame pairs: frame {chosen_i} of the first clip is closest "
        f"to frame {chosen_k} of the second (pose distance {distance:.3f} body heights RMS over {len(offsets)} "
        f"frames x {points // len(offsets)} joints, aligned on the ground)"
    )
    if length is None:
        reason += (
            f"; length {chosen_n} frames ({chosen_n / fps:.2f} s) to change the root's ground speed from "
            f"{speed_a[chosen_i]:.2f} to {speed_b[chosen_k if to_frame is None else to_frame]:.2f} body heights/s "
            f"at {COMFORTABLE_ACCELERATION:g} body heights/s² (at least {MIN_LENGTH_S:g} s)"
        )
    return Cut(chosen_i, chosen_k + chosen_n + 1, chosen_n, distance, reason)


# ------------------------------------------------------------------------------------------------ transitions


@dataclass(frozen=True)
class TransitionResult:
    """A transition and what was chosen for it.

    Attributes:
        motion: ``a[:from_frame + 1]``, ``length`` new frames, then ``b`` from its seam on (at ``a``'s rate,
            on ``a``'s skeleton, moved to continue from ``a``).
        cut: the frames and length used, with the reason.
        method: the method that made the new frames.
        seams: the two seam frames of ``motion``: ``(from_frame, from_frame + length + 1)``.
        generated: the frames of ``motion`` made by the method.
        turn: rotation of ``b`` about the up axis (radians, see :func:`yaw`).
        shift: translation of ``b``'s roots ``(3,)`` (file units): on the ground, plus the difference of the
            two clips' floors along the up axis (``b`` stands on ``a``'s floor).
        contacts: the foot contacts of ``motion`` (:func:`support_contacts`: detected on the sources, the
            support feet held on the new frames); None for a skeleton without legs.
        balance: what balancing the new frames did (:func:`segue.balance.balance_window`), None when not
            asked for.
        blend: the same frames as the method made them, before the support feet and balance (what
            ``support=False, balance=False`` returns); ``motion`` itself when neither was applied.
    """

    motion: Motion
    cut: Cut
    method: str
    seams: tuple[int, int]
    generated: range
    turn: float
    shift: np.ndarray
    contacts: Contacts | None = None
    balance: BalanceReport | None = None
    blend: Motion | None = None


def _same_rate(a: float, b: float) -> bool:
    return abs(a - b) <= SAME_RATE * a


def _at_rate(b: Motion, fps: float, seam: int) -> tuple[Motion, int]:
    """``b`` at ``fps`` with a frame exactly at ``b``'s frame ``seam``; returns it and that frame's index."""
    if _same_rate(b.fps, fps):
        return b, seam
    after = resample(b[seam:], fps)
    before = resample(b[seam::-1], fps)[::-1] if seam else b[:0]
    joined_rot = np.concatenate((before.rotations[:-1], after.rotations)) if seam else after.rotations
    joined_trans = np.concatenate((before.translations[:-1], after.translations)) if seam else after.translations
    return Motion(b.skeleton, joined_rot, joined_trans, fps), max(0, len(before) - 1)


def _progress(heading: np.ndarray, ground: np.ndarray, start: int, stop: int, fps: float):
    """Heading change and ground displacement ``(3,)`` from frame ``start`` to ``stop`` of a clip, the part
    beyond the clip's ends extrapolated at the end frame's rates."""
    last = len(heading) - 1
    def at(frame: int):
        if 0 <= frame <= last:
            return heading[frame], ground[frame]
        edge, inner = (0, min(1, last)) if frame < 0 else (last, max(last - 1, 0))
        steps = abs(frame - edge)
        return (heading[edge] + steps * (heading[edge] - heading[inner]),
                ground[edge] + steps * (ground[edge] - ground[inner]))
    h0, g0 = at(start)
    h1, g1 = at(stop)
    return h1 - h0, g1 - g0


def transition(
    a: Motion,
    b: Motion,
    from_frame: int | None = None,
    to_frame: int | None = None,
    length: int | None = None,
    method: str = DEFAULT_METHOD,
    support=None,
    *,
    balance: bool = DEFAULT_BALANCE,
    balance_target: str = "com",
    support_points: Sequence[SupportPoint] = (),
    blend_time: float = BLEND_TIME,
    halflife: float = HALFLIFE,
    library=None,
) -> TransitionResult:
    """A transition from clip ``a`` into clip ``b`` (see the module docstring).

    Args:
        a, b: clips of the same skeleton (joint names and hierarchy; ``a``'s offsets are used). ``b`` is
            resampled to ``a``'s frame rate if they differ.
        from_frame: last frame of ``a`` kept; searched when None.
        to_frame: first frame of ``b`` kept (a frame of ``b`` as given); searched when None.
        length: new frames (at ``a``'s rate, >= 1); from the root speeds when None.
        method: one of :data:`METHODS`.
        support: the support feet over the frames of the transition, numbered from 0 (``from_frame``, the
            last frame of ``a``) to ``length + 1`` (the first frame of ``b``): ``"left:0-12,right:8-30"`` or
            ``{"left": [(0, 12)], "right": [(8, 30)]}`` (inclusive); None detects them on the blended
            frames; ``False`` leaves the feet as the method made them (:func:`plant_support`).
        balance: balance the new frames and the seams (:func:`balance_gaps`); default :data:`DEFAULT_BALANCE`.
        balance_target: ``'com'`` (static balance) or ``'zmp'`` (dynamic balance).
        support_points: extra support points for the balance (a seat, a hand on a table), frames of the result.
        blend_time, halflife: parameters of ``inertialize`` and ``crossfade``.
        library: method ``match`` only: clips or a :class:`segue.matching.MotionLibrary` of the same skeleton
            searched besides ``a`` and ``b``.
    """
    check_method(method)
    check_balance_target(balance_target)
    _check_library(method, library)
    b = on_skeleton(a.skeleton, b)
    if from_frame is not None:
        from_frame = _frame_index(from_frame, a.num_frames, "from_frame")
    if to_frame is not None:
        to_frame = _frame_index(to_frame, b.num_frames, "to_frame")
    if length is not None:
        if isinstance(length, bool) or not isinstance(length, (int, np.integer)) or length < 1:
            raise ValueError(f"length {length!r}: expected a whole number of new frames, at least 1")
        length = int(length)
    skeleton = a.skeleton
    body = _body_map(a)  # b and the result are on a's skeleton
    facing = find_facing(a, body=body)
    if from_frame is None or to_frame is None or length is None:
        on_rate = b if _same_rate(b.fps, a.fps) else resample(b, a.fps)
        to_on_rate = None if to_frame is None else round(to_frame * a.fps / b.fps)
        if to_on_rate is not None:
            to_on_rate = min(to_on_rate, on_rate.num_frames - 1)
        cut = find_cut(a, on_rate, from_frame, to_on_rate, length, facing=facing)
        to_frame = to_frame if to_frame is not None else min(b.num_frames - 1, round(cut.to_frame * b.fps / a.fps))
        cut = Cut(cut.from_frame, to_frame, cut.length, cut.cost, cut.reason)
    else:
        cut = Cut(from_frame, to_frame, length, None, "given")
    b, seam = _at_rate(b, a.fps, cut.to_frame)
    count = cut.length
    start = cut.from_frame
    # Place b: its seam arrives after the mean progress of both clips over count + 1 frames.
    heading_a = facing.headings(skeleton, a.rotations, a.translations)
    heading_b = facing.headings(skeleton, b.rotations, b.translations)
    ground_a = facing.scene.horizontal(facing.world(skeleton, a.rotations, a.translations)[1])
    ground_b = facing.scene.horizontal(facing.world(skeleton, b.rotations, b.translations)[1])
    turn_a, move_a = _progress(heading_a, ground_a, start, start + count + 1, a.fps)
    turn_b, move_b = _progress(heading_b, ground_b, seam - count - 1, seam, a.fps)
    turn = float(heading_a[start] + 0.5 * (turn_a + turn_b) - heading_b[seam])
    target = ground_a[start] + 0.5 * (move_a + quat_rotate(yaw(turn, facing.scene), move_b))
    rotations, translations = turn_on_ground(b.rotations, b.translations, skeleton.roots, turn, ground_b[seam],
                                             target, facing.scene)
    # b's floor onto a's: clips captured (or cleaned) apart may stand a few centimetres higher or lower.
    lift = (facing.scene.floor - infer_scene(b, body).floor) * facing.scene.up
    translations[:, skeleton.roots] += lift
    before = _Side.before(a.rotations[max(0, start - SEAM_FRAMES + 1) : start + 1],
                          a.translations[max(0, start - SEAM_FRAMES + 1) : start + 1])
    after = _Side.after(rotations[seam : seam + SEAM_FRAMES], translations[seam : seam + SEAM_FRAMES])
    lead_out = (a.rotations[start + 1 : start + 1 + count], a.translations[start + 1 : start + 1 + count])
    lead_in = (rotations[max(0, seam - count) : seam], translations[max(0, seam - count) : seam])
    carried = None
    if method == "match":
        from .matching import GapMatcher  # matching builds on this module

        matcher = GapMatcher.for_transition(a, b, library, blend_time=blend_time)
        new_rot, new_trans = matcher.fill(before, after, count, (start, start + count + 1))
        carried = matcher.fills[-1].carried()
    else:
        new_rot, new_trans = fill_gap(before, after, count, a.fps, method, facing.momentum(skeleton),
                                      blend_time=blend_time, halflife=halflife, lead_out=lead_out, lead_in=lead_in)
    motion = Motion(
        skeleton,
        np.concatenate((a.rotations[: start + 1], new_rot, rotations[seam:])),
        np.concatenate((a.translations[: start + 1], new_trans, translations[seam:])),
        a.fps,
    )
    end = start + count + 1
    blend = motion
    held = None
    if support is None and body is not None and carried is None:
        # The sources' own contacts, detected on each clip where its feet are real: a's after the cut and b's
        # before its seam, carried through the blend.
        feet_a = foot_contacts(detect_contacts(a, body, facing.scene))
        feet_b = foot_contacts(detect_contacts(b, body, facing.scene))
        carried = carried_from_seams(feet_a[start], feet_b[seam], count, a.fps, feet_a[start + 1 : start + 1 + count],
                                     feet_b[max(0, seam - count) : seam])
    if support is not False:
        masks = None if support is None else _support_masks(
            support, 0, count + 1, f"the transition has frames 0 (the last of A) to {count + 1} (the first of B)")
        margin = round(a.fps)
        motion, held = hold_support(motion, start, end, masks, context=(max(0, start - margin),
                                                                      min(motion.num_frames - 1, end + margin)),
                                    body=body, scene=facing.scene, carried=carried)
    contacts = None if body is None else support_contacts(motion, [(start, end)], [held], body, facing.scene)
    report = None
    if balance:
        motion, (report,) = balance_gaps(motion, [(start, end)], contacts, target=balance_target,
                                         support_points=support_points, body=body, scene=facing.scene)
    return TransitionResult(motion, cut, method, (start, end), range(start + 1, end), turn,
                            target - ground_b[seam] + lift, contacts, report, blend)


# ---------------------------------------------------------------------------------------------- support feet


def parse_support(text: str) -> dict[str, list[tuple[int, int]]]:
    """Support intervals from ``left:0-12,right:8-30`` (frames inclusive; ``left:5`` is one frame; a foot may
    appear several times)."""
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


def _support_masks(support, first: int, last: int, where: str) -> dict[str, np.ndarray]:
    """Masks ``(last - first + 1,)`` per foot of user intervals (inclusive frames within ``first..last``)."""
    if isinstance(support, str):
        support = parse_support(support)
    masks = {}
    for foot, spans in support.items():
        if foot not in FEET:
            raise ValueError(f"support for {foot!r}: expected 'left' or 'right'")
        mask = np.zeros(last - first + 1, dtype=bool)
        for span in spans:
            start, stop = (int(v) for v in span)
            if start > stop:
                raise ValueError(f"support {foot}:{start}-{stop}: the interval ends before it starts")
            if start < first or stop > last:
                raise ValueError(f"support {foot}:{start}-{stop} is out of range: {where}")
            mask[start - first : stop - first + 1] = True
        masks[foot] = mask
    return masks


def _split_drifting(mask: np.ndarray, drift: Sequence[np.ndarray], handover: int) -> np.ndarray:
    """``mask (N,)`` with a plant reaching a seam cut where the foot of the new frames has drifted farther than
    :data:`PLANT_DRIFT` from its seam pose (``drift``: the distances ``(N,)`` from the pose at the first and at
    the last frame, body heights), ``handover`` frames cleared there: the part beyond becomes a plant of its own
    (a step between them) rather than be dragged to the seam's pose."""
    cut = mask.copy()
    for first, stop in intervals(mask):
        for touching, away, distance in ((first == 0, 1, drift[0]), (stop == len(mask), -1, drift[1])):
            if not touching:
                continue
            frames = np.arange(first, stop)[::away]
            beyond = frames[distance[frames] > PLANT_DRIFT]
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


def step_path(count: int, first: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """A step over frames ``first .. first + steps`` of ``count``: per frame the progress ``s (N,)`` along the
    ground (0 before, 1 after) and the lift ``(N,)`` (0 on the ground, 1 at the step's height). Of the step's
    phase ``u`` (0 → 1), the foot first only rises (``u <`` :data:`STEP_HOLD`), then moves on with a
    smootherstep while in the air, and only lowers at the end, as a captured foot lifts off and touches
    down; the lift rises over :data:`STEP_RISE` of the phase and falls back the same way. Both are
    smootherstep pieces: no jump in velocity or acceleration anywhere."""
    phase = np.clip((np.arange(count, dtype=float) - first) / steps, 0.0, 1.0)
    progress = smootherstep((phase - STEP_HOLD) / (1.0 - 2.0 * STEP_HOLD))
    lift = np.minimum(smootherstep(phase / STEP_RISE), smootherstep((1.0 - phase) / STEP_RISE))
    return progress, lift


def stepped_positions(start: np.ndarray, end: np.ndarray, progress: np.ndarray, lift: np.ndarray,
                      scene: Scene) -> np.ndarray:
    """Ankle positions ``(N, 3)`` from pose ``start (3,)`` to ``end (3,)`` along ``progress (N,)``, lifted by
    ``lift (N,)`` times the step's height: :data:`STEP_LIFT` of the horizontal distance, at most
    :data:`STEP_LIFT_MAX` body heights (:func:`step_path`)."""
    distance = np.linalg.norm(scene.horizontal(end - start))
    height = min(STEP_LIFT * distance, STEP_LIFT_MAX * scene.height)
    return (1.0 - progress[:, None]) * start + progress[:, None] * end + (height * lift)[:, None] * scene.up


def _step_over_slides(targets: dict[str, FootTargets], masks: dict[str, np.ndarray], points: np.ndarray,
                      body: BodyMap, scene: Scene, fps: float, hips: np.ndarray, reach: dict[str, np.ndarray],
                      arriving: float, blend_frames: int) -> tuple[dict[str, FootTargets], np.ndarray]:
    """``targets`` with every swing that slides over the floor made a step (``docs/transitions.md``), and the
    frames ``(N, 2)`` of the steps (left, right), taken from the plants where a step needed more.

    A swing is a run of frames between two contacts of a foot (``masks``), where the foot is free. It slides
    where the blend carries the ankle (``points (N, P, 3)``, the window's world positions) farther than
    :data:`SLIDE_MIN` between the two plants' poses without lifting it :data:`SLIDE_LIFT` above the
    straight path: a blend of standing and walking clips shuffles its feet over the floor too fast for a
    contact, which holding the contacts does not touch. Such a swing becomes a step from the first plant's
    pose to the second's (:func:`step_path`), followed exactly by the leg. A step lasts at least
    :data:`SWING_S`: a shorter swing takes the frames it lacks from the plants on either side (at most half
    of each, never a seam, always leaving a plant a frame). It also leaves before the frames at the end of the
    first plant, and lands after those at the start of the second, where the plant's pose is out of the leg's
    reach (``reach (N,)`` per foot from the hips ``hips (N, 2, 3)``, ``arriving`` more for a plant reaching
    the last seam, as :func:`hold_support` holds it): a foot is set down where the body can stand on it,
    though not within ``blend_frames`` of the last seam (a leg that reaches its seam's pose only there lets
    the foot blend into it rather than land at the last moment)."""
    count = len(points)
    result = dict(targets)
    stepping = np.zeros((count, 2), dtype=bool)
    shortest = max(2, round(SWING_S * fps))
    for side, (foot, leg) in enumerate(zip(FEET, body.legs)):
        goal = result[foot]
        positions, planted, orientations = goal.positions.copy(), goal.planted.copy(), goal.orientations
        orientations = None if orientations is None else orientations.copy()
        plants = intervals(masks[foot])
        landed = 0  # the frame the last step landed on: the next one leaves after it
        for first, stop in intervals(~masks[foot]):
            if first == 0 or stop == count:  # a swing into or out of a seam is the source's own
                continue
            start_pose, end_pose = positions[first - 1].copy(), positions[stop].copy()
            s = (np.arange(first, stop) - first + 1) / (stop - first + 1)
            straight = (1.0 - s) * scene.height_of(start_pose) + s * scene.height_of(end_pose)
            lifted = np.max(scene.height_of(points[first:stop, leg.end]) - straight)
            if (np.linalg.norm(scene.horizontal(end_pose - start_pose)) < SLIDE_MIN * scene.height
                    or lifted >= SLIDE_LIFT * scene.height):
                continue
            before = next(b - a for a, b in plants if b == first)
            after = next(b - a for a, b in plants if a == stop)
            lacking = max(0, shortest - (stop - first))
            lo = first - min(lacking // 2, (before - 1) // 2, first - 1)
            hi = stop + min(lacking - (first - lo), (after - 1) // 2, count - 2 - stop)
            # Out of reach at the end of the first plant, or at the start of the second: step there too, over the
            # run of such frames next to the swing (never a plant's outermost frame, seam A, or the last blend).
            earliest, latest = max(1, first - before + 1), max(hi, min(count - 1 - blend_frames, stop + after - 1))
            leaving = _out_of_reach(start_pose, hips[:, side], reach[foot])
            lo -= int(np.logical_and.accumulate(leaving[earliest:lo][::-1]).sum())
            last_plant = stop + after == count
            landing = _out_of_reach(end_pose, hips[:, side], reach[foot] + (arriving if last_plant else 0.0))
            hi += int(np.logical_and.accumulate(landing[hi:latest]).sum())
            # A plant between two steps keeps a frame of its own: the last step's landing.
            lo = max(lo, landed + 1)
            landed = hi
            progress, lift = step_path(count, lo - 1, hi - lo + 1)
            span = slice(lo, hi)
            positions[span] = stepped_positions(start_pose, end_pose, progress[span], lift[span], scene)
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


def seam_to_seam_path(count: int, fps: float, step: bool, first_away: np.ndarray | None = None,
                      last_away: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """How a foot planted over a whole gap of ``count`` frames (seams included) goes from the first seam's
    pose to the last's: per frame the progress ``s (N,)`` from 0 to 1 and the lift ``(N,)`` (see
    :func:`step_path` and :func:`stepped_positions`).

    A glide (``step=False``) progresses uniformly on the ground. A quick step holds the first seam's pose,
    steps over :data:`STEP_S` (at least two frames) in the middle of the gap (:func:`step_path`), and holds
    the last seam's pose: the foot leaves the ground and lands rather than slide, as a captured foot does
    between two places (``docs/transitions.md``). Where a seam's pose is out of the leg's reach
    (``first_away``, ``last_away``: masks ``(N,)`` of the frames where the first and the last seam's pose is
    out of reach; their seam frames are ignored), the step leaves before the first such frame or lands after
    the last one."""
    if not step:
        return np.arange(count) / (count - 1), np.zeros(count)
    steps = int(np.clip(round(STEP_S * fps), 2, count - 1))
    first, end = (count - steps) // 2, (count - steps) // 2 + steps
    if first_away is not None and first_away[1:-1].any():
        first = min(first, int(np.flatnonzero(first_away[1:-1])[0]))
    if last_away is not None and last_away[1:-1].any():
        end = max(end, int(np.flatnonzero(last_away[1:-1])[-1]) + 2)
    return step_path(count, first, end - first)


def plant_support(motion: Motion, start: int, end: int, support=None, **options) -> Motion:
    """Hold the support feet still on the new frames strictly between seams ``start`` and ``end``: the
    motion of :func:`hold_support`."""
    return hold_support(motion, start, end, support, **options)[0]


def hold_support(
    motion: Motion,
    start: int,
    end: int,
    support=None,
    *,
    context: tuple[int, int] | None = None,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    blend_frames: int | None = None,
    carried: CarriedContacts | None = None,
) -> tuple[Motion, dict[str, np.ndarray] | None]:
    """Hold the support feet still on the new frames strictly between seams ``start`` and ``end``.

    Returns the motion and the support held: per foot a mask over frames ``start..end`` of the frames on
    which the foot is planted (the seams as the masks say, though every correction fades to zero there), or
    None without a body map.

    ``support`` gives, per foot, boolean masks over frames ``start..end`` (``{"left": mask, ...}``, the
    seams included); None takes them from ``carried``, the sources' contacts carried through the blend
    (:class:`CarriedContacts`), the share the sources do not know detected
    (:func:`segue.contacts.detect_contacts`) on frames ``context = (lo, hi)`` of ``motion`` (default: the gap
    and one second around it), which hold the new frames; without ``carried``, all of it is detected there.
    The contacts detected on the new frames join them in any case. Each interval of a mask pins the foot
    (ankle position and world orientation) at one pose: the seam's own where it touches a seam, so that the foot leaves or joins the
    source without a jump, else the median of its positions and the mean of its orientations over the
    interval (:func:`segue.footskate.pin_targets`).

    Detected intervals are adjusted so that a plant never fights the sources: no frame within
    ``blend_frames`` of a seam where the source's foot moves (faster than :data:`SEAM_REST_SPEED`, a toe-off
    right at the seam) is planted, so the foot rejoins the source at the source's speed; one spanning the
    whole gap with the seams' feet apart glides uniformly from one seam pose to the other if that is slower
    than :data:`GLIDE_SPEED`, else splits in the middle (a step), or, where the gap is too short for two
    plants and a step with their blends, takes a quick step between the seam poses
    (:func:`seam_to_seam_path`); one reaching a seam is cut where the foot drifts farther than
    :data:`PLANT_DRIFT` from the seam's pose; and a plant whose pose lies farther from the hip than
    :data:`PLANT_REACH` of the leg's length and than the unconstrained ankle (plus :data:`PLANT_SHIFT` for
    the plant reaching the last seam, which the body is arriving at), or which the solver can only approach,
    splits in the middle (its parts again, at most :data:`MAX_PLANT_SPLITS` times, while a part lasts at
    least three blends), then lets go where its pose is still out of reach (the foot steps rather than drag
    the body). A swing between two plants that the blend slides over the floor becomes a step
    (:func:`_step_over_slides`). A plant that would end (or start) fewer than ``blend_frames`` before (after)
    a seam it does not reach is shortened to leave a blend's time (:func:`_clear_near_seams`). The support
    returned is the planted frames the foot is held still on, without the steps. A given interval is held
    as given; one spanning the whole transition with the feet apart at its seams is an error.

    The legs are solved by :func:`segue.footskate.plant_feet` (analytic limb IK with swivel continuity,
    corrections fading in and out over ``blend_frames``, default :data:`segue.footskate.BLEND_SECONDS`). The
    seams are planted at their own poses, so every correction fades to zero there, and a body shift the
    solver needs is tapered to zero at the seams (the legs then solved again under it). Only frames strictly
    inside the gap change; a warning names the frames where a given support foot stays out of reach.
    """
    body = body or _body_map(motion)
    if body is None:
        if support is not None:
            raise ValueError("support feet need a body map (legs) of the skeleton")
        return motion, None
    scene = scene or infer_scene(motion, body)
    window = motion[start : end + 1]
    count = window.num_frames
    blend_frames = max(1, round(BLEND_SECONDS * motion.fps)) if blend_frames is None else blend_frames
    world_rot, world_pos = forward_kinematics(motion.skeleton, window.rotations, window.translations)
    points = np.concatenate((world_pos, end_site_positions(motion.skeleton, world_rot, world_pos)), axis=1)
    given = support is not None
    if given:
        masks = {foot: np.asarray(support.get(foot, np.zeros(count, dtype=bool)), dtype=bool) for foot in FEET}
    else:
        lo, hi = context if context is not None else (max(0, start - int(motion.fps)),
                                                        min(motion.num_frames - 1, end + int(motion.fps)))
        carried = carried if carried is not None else CarriedContacts.nothing_known(count)
        masks = _detected_support(motion, start, end, lo, hi, body, scene, blend_frames, carried)
    # Per foot, how one detected plant over the whole gap goes from seam pose to seam pose: "glide" or "step"
    # (None: no such plant).
    crossing: dict[str, str | None] = dict.fromkeys(FEET)
    for foot, leg in zip(FEET, body.legs):
        if masks[foot].all():
            apart = np.linalg.norm(points[0, leg.end] - points[-1, leg.end]) / scene.height
            if given and apart > 1e-6:
                raise ValueError(
                    f"the {foot} foot cannot stay still over the whole transition: it stands "
                    f"{apart * CM_PER_BODY_HEIGHT:.1f} cm (for a 1.7 m person) apart at the two seams"
                )
            room = count - 2 >= 3 * blend_frames  # a plant, a step and a plant
            fast = apart * motion.fps / (count - 1) > GLIDE_SPEED
            if not given and room and fast:
                masks[foot] = _split_at_middle(masks[foot], blend_frames)
            elif not given:
                crossing[foot] = "step" if fast else "glide"
        if not given and crossing[foot] is None:
            drift = [np.linalg.norm(scene.horizontal(points[:, leg.end] - points[k, leg.end]), axis=-1) / scene.height
                     for k in (0, count - 1)]
            masks[foot] = _split_drifting(masks[foot], drift, blend_frames)
    # How far from the hip a detected plant's pose may lie ``(N,)``: PLANT_REACH of the leg, or the source's
    # ankle; PLANT_SHIFT more for the pose of the last seam, which the body arrives at.
    reach = {}
    for foot, leg in zip(FEET, body.legs):
        hip, knee, ankle = world_pos[:, leg.upper], world_pos[:, leg.middle], points[:, leg.end]
        length = np.linalg.norm(knee - hip, axis=-1) + np.linalg.norm(ankle - knee, axis=-1)
        reach[foot] = np.maximum(PLANT_REACH * length, np.linalg.norm(ankle - hip, axis=-1))
    arriving = PLANT_SHIFT * scene.height  # the more a pose the body arrives at may lie beyond the reach

    def goals(
        masks: dict[str, np.ndarray],
    ) -> tuple[dict[str, FootTargets], dict[str, np.ndarray], np.ndarray]:
        """Per foot, the goals of the plants of ``masks`` (seams at their own poses) and of the steps that
        replace swings sliding over the floor (:func:`_step_over_slides`); the frames ``(N,)`` where a
        detected plant's pose lies beyond :data:`PLANT_REACH` (all False for given support); and the frames
        ``(N, 2)`` of the steps."""
        contacts = Contacts(masks["left"], masks["left"], masks["right"], masks["right"])
        targets = pin_targets(window, contacts, body, blend_frames)
        far_frames = {}
        for foot, leg in zip(FEET, body.legs):
            mask, goal = masks[foot], targets[foot]
            positions = goal.positions.copy()
            orientations = None if goal.orientations is None else goal.orientations.copy()
            seam_poses = [(points[k, leg.end], None if orientations is None else world_rot[k, leg.end])
                          for k in (0, count - 1)]
            for first, stop in intervals(mask):
                if first == 0 or stop == count:  # a plant reaching a seam is pinned at the seam's pose
                    seam_pose = seam_poses[0 if first == 0 else 1]
                    positions[first:stop] = seam_pose[0]
                    if orientations is not None:
                        orientations[first:stop] = seam_pose[1]
            if crossing[foot] is not None:  # the one plant over the whole gap goes from seam pose to seam pose
                hip = world_pos[:, leg.upper]
                s, lift = seam_to_seam_path(count, motion.fps, crossing[foot] == "step",
                                            _out_of_reach(seam_poses[0][0], hip, reach[foot]),
                                            _out_of_reach(seam_poses[1][0], hip, reach[foot] + arriving))
                positions[:] = stepped_positions(seam_poses[0][0], seam_poses[1][0], s, lift, scene)
                if orientations is not None:
                    orientations[:] = quat_slerp(seam_poses[0][1], seam_poses[1][1], s)
            planted = mask.copy()
            for k, seam in enumerate((0, count - 1)):  # the seams hold their own poses
                planted[seam] = True
                positions[seam] = seam_poses[k][0]
                if orientations is not None:
                    orientations[seam] = seam_poses[k][1]
            targets[foot] = FootTargets(planted, positions, orientations)
        stepping = np.zeros((count, 2), dtype=bool)
        if not given:
            hips = world_pos[:, [leg.upper for leg in body.legs]]
            targets, stepping = _step_over_slides(targets, masks, points, body, scene, motion.fps, hips, reach,
                                                  arriving, blend_frames)
        for side, (foot, leg) in enumerate(zip(FEET, body.legs)):
            goal = targets[foot]
            far = np.zeros(count, dtype=bool)
            if not given:
                # The plant reaching the last seam is held as far as PLANT_SHIFT beyond the reach.
                last = intervals(masks[foot])[-1] if masks[foot][-1] else (count, count)
                allowed = reach[foot] + np.where(np.arange(count) >= last[0], arriving, 0.0)
                far = _out_of_reach(goal.positions, world_pos[:, leg.upper], allowed)
                far[[0, -1]] = False
            planted = goal.planted & ~far if given else _clear_near_seams(goal.planted & ~far, blend_frames)
            targets[foot] = FootTargets(planted, goal.positions, goal.orientations)
            far_frames[foot] = far
        return targets, far_frames, stepping

    def solve(targets: dict[str, FootTargets]):
        """The legs solved for ``targets``, a body shift the solver needs tapered to zero at the seams."""
        solved = plant_feet(window, body=body, targets=targets, blend_frames=blend_frames)
        if np.abs(solved.root_offset[[0, -1]]).max() > 1e-9 * scene.height:
            frame = np.arange(count)
            taper = smootherstep(np.minimum(frame, count - 1 - frame) / max(1, blend_frames))
            shifted = _shift_body(window, body, solved.root_offset * taper[:, None], world_rot)
            solved = plant_feet(shifted, body=body, targets=targets, blend_frames=blend_frames, move_root=False)
        return solved

    # A detected plant the body walks away from (its pose beyond the leg's reach at some frame, or met only
    # as closely as the solver's soft reach allows) becomes two plants with a step between, each pinned where
    # the foot is over its own frames, until every plant is held or too short to split (then the foot is let
    # go where its pose is out of reach).
    for attempt in range(MAX_PLANT_SPLITS + 1):
        targets, far, stepping = goals(masks)
        result = solve(targets)
        if given or attempt == MAX_PLANT_SPLITS:
            break
        split = False
        for side, foot in enumerate(FEET):
            missed = far[foot] | result.unreachable[:, side]
            for first, stop in intervals(masks[foot]):
                if crossing[foot] is None and missed[first:stop].any() and stop - first >= 3 * blend_frames:
                    masks[foot][first:stop] = _split_at_middle(masks[foot][first:stop], blend_frames)
                    split = True
        if not split:
            break
    held = {foot: masks[foot] & targets[foot].planted & ~stepping[:, side] for side, foot in enumerate(FEET)}
    # Frames blending in or out of a given plant may be out of reach; the plant's own frames are what was asked.
    out_of_reach = result.unreachable & np.stack([masks[foot] for foot in FEET], axis=1)
    if given and out_of_reach[1:-1].any():
        frames = np.flatnonzero(out_of_reach[1:-1].any(axis=1)) + start + 1
        warnings.warn(f"a support foot is out of the leg's reach on {len(frames)} frame(s) from {frames[0]}: "
                      "held as closely as the leg allows", stacklevel=3)
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    rotations[start + 1 : end] = result.motion.rotations[1:-1]
    translations[start + 1 : end] = result.motion.translations[1:-1]
    return motion.with_arrays(rotations, translations), held


@dataclass(frozen=True)
class CarriedContacts:
    """The sources' foot contacts carried into the frames ``A..B`` of a gap (seams included), per foot
    (columns left, right).

    Attributes:
        known: ``(N, 2)`` the contact evidence the sources know: the sum over the sources of their blend weight
            where the source's foot is in contact.
        unknown: ``(N, 2)`` the summed weight of the sources that do not know the foot's state there (beyond
            their frames and :data:`SEAM_CONTACT_S`): detection on the new frames stands in for them.

    A foot is in contact where ``known + unknown · detected`` reaches :data:`CONTACT_EVIDENCE`; short gaps are
    closed and short contacts dropped as :func:`segue.contacts.detect_contacts` does
    (:func:`segue.contacts.clean_runs`), except runs reaching a seam (the source's contact goes on beyond it).
    """

    known: np.ndarray
    unknown: np.ndarray

    @classmethod
    def nothing_known(cls, count: int) -> CarriedContacts:
        """Nothing known over ``count`` frames: detection decides everywhere."""
        return cls(np.zeros((count, 2)), np.ones((count, 2)))

    @classmethod
    def blend(cls, tracks: Sequence[np.ndarray], weights: Sequence[np.ndarray]) -> CarriedContacts:
        """Contacts of source tracks ``(N, 2)`` (1 in contact, 0 not, NaN unknown) blended with ``weights``
        ``(N,)`` or ``(N, 2)`` (summing to one per frame)."""
        known = np.zeros(np.shape(tracks[0]))
        unknown = np.zeros(np.shape(tracks[0]))
        for track, weight in zip(tracks, weights):
            weight = np.asarray(weight, dtype=float)
            weight = weight[:, None] if weight.ndim == 1 else weight
            missing = np.isnan(track)
            known += np.where(missing, 0.0, weight * np.nan_to_num(track))
            unknown += np.where(missing, weight, 0.0)
        return cls(known, unknown)

    def masks(self, detected: np.ndarray, fps: float) -> dict[str, np.ndarray]:
        """Contact masks per foot ``(N,)`` given ``detected (N, 2)`` on the new frames (class docstring)."""
        evidence = self.known + self.unknown * np.asarray(detected, dtype=float)
        seams = np.zeros(len(evidence), dtype=bool)
        seams[[0, -1]] = True
        return {foot: clean_runs(evidence[:, side] >= CONTACT_EVIDENCE - 1e-9, fps, seams)
                for side, foot in enumerate(FEET)}


def source_track(feet: np.ndarray, frames: np.ndarray, horizon: int) -> np.ndarray:
    """A source's contacts ``(N, 2)`` at ``frames (N,)`` of it (``feet (F, 2)``, its left and right foot
    contacts): real where the frame exists, the nearest end frame's state up to ``horizon`` frames beyond the
    source's ends (the contact or swing the source is in goes on a little), NaN (unknown) farther."""
    feet = np.asarray(feet, dtype=float)
    inside = np.clip(frames, 0, len(feet) - 1)
    values = feet[inside]
    values[np.abs(frames - inside) > horizon] = np.nan
    return values


def foot_contacts(contacts: Contacts) -> np.ndarray:
    """``(F, 2)`` whether the left and the right foot (heel or toe) is in contact."""
    return np.stack((contacts.left, contacts.right), axis=1)


def carried_from_seams(at_a: np.ndarray, at_b: np.ndarray, count: int, fps: float,
                       lead_out: np.ndarray | None = None, lead_in: np.ndarray | None = None) -> CarriedContacts:
    """The contacts of the two sides of a gap of ``count`` new frames carried through the blend
    ``w = smootherstep(s)`` (as ``crossfade`` weighs its tracks) into the frames ``A..B``.

    ``at_a (2,)``: whether the left and right foot are in contact at seam ``A`` (detected on the source's
    known frames) and ``lead_out (k, 2)`` the same on the source's own frames after it, where it has them (a
    transition's clip ``A`` after its cut); ``at_b`` at seam ``B`` and ``lead_in`` on the source's frames just
    before ``B`` (in time order). Beyond those, each side's seam state goes on for :data:`SEAM_CONTACT_S`, then is
    unknown."""
    horizon = round(SEAM_CONTACT_S * fps)
    k = np.arange(count + 2)
    out = np.concatenate((np.reshape(at_a, (1, 2)), np.zeros((0, 2)) if lead_out is None else lead_out))
    into = np.concatenate((np.zeros((0, 2)) if lead_in is None else lead_in, np.reshape(at_b, (1, 2))))
    track_a = source_track(out, k, horizon)
    track_b = source_track(into, k - (count + 2 - len(into)), horizon)
    w = smootherstep(k / (count + 1))
    return CarriedContacts.blend([track_a, track_b], [1.0 - w, w])


def check_balance_target(target: str) -> str:
    """Return ``target`` after checking it is ``'com'`` or ``'zmp'``."""
    if target not in ("com", "zmp"):
        raise ValueError(f"balance target {target!r}: expected 'com' or 'zmp'")
    return target


def support_contacts(
    motion: Motion,
    gaps: Sequence[tuple[int, int]],
    held: Sequence[dict[str, np.ndarray] | None],
    body: BodyMap,
    scene: Scene,
) -> Contacts:
    """The foot contacts of a motion with filled gaps: detected (:func:`segue.contacts.detect_contacts`) on
    the motion, and on the frames ``A..B`` of each gap whose support feet were held, also the frames where
    :func:`hold_support` planted them (``held``, one per gap or None), heel and toe alike. (A foot the IK
    left alone, such as one under a straight leg, still counts where it rests on the ground.)"""
    contacts = detect_contacts(motion, body, scene).array.copy()
    for (start, end), masks in zip(gaps, held):
        if masks is None:
            continue
        for side, foot in enumerate(FEET):
            contacts[start : end + 1, 2 * side : 2 * side + 2] |= masks[foot][:, None]
    return Contacts.from_array(contacts)


def balance_gaps(
    motion: Motion,
    gaps: Sequence[tuple[int, int]],
    contacts: Contacts | None,
    *,
    target: str = "com",
    support_points: Sequence[SupportPoint] = (),
    body: BodyMap | None = None,
    scene: Scene | None = None,
) -> tuple[Motion, tuple[BalanceReport, ...]]:
    """Balance the frames ``A..B`` of each gap (paper §2) with :func:`segue.balance.balance_window`.

    The window of a gap runs from seam to seam: its displacement is held at zero at both (C2), also at a
    seam that is the clip's first or last frame, so the frames outside the gaps keep their values; no key
    frame lies within :data:`segue.balance.EDGE_SECONDS` of a seam (a gap shorter than twice that gets
    none). The support polygons come from ``contacts`` (the support feet held on the new frames,
    :func:`support_contacts`) and ``support_points``; the joint limits from the whole motion (its ranges
    widened by 10°). Key frames that cannot be balanced are left as they were and listed in
    each report's ``skipped`` (no warning per frame). Returns the motion and one report per gap.
    """
    if contacts is None:
        raise ValueError("balance needs a body map (legs and spine) of the skeleton")
    body = body or find_body_map(motion.skeleton)
    model = balance_model(motion, body, scene)
    reports = []
    for start, end in gaps:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BalanceWarning)
            report = balance_window(motion, contacts, start, end, model=model, support_points=list(support_points),
                                    target=target, held=(True, True))
        reports.append(report)
        motion = report.motion
    return motion, tuple(reports)


def _detected_support(motion: Motion, start: int, end: int, lo: int, hi: int, body: BodyMap, scene: Scene,
                      blend_frames: int, carried: CarriedContacts) -> dict[str, np.ndarray]:
    """Foot contact masks over frames ``start..end`` from the ``carried`` contacts (the share they leave
    unknown detected on frames ``lo..hi``), joined by the contacts detected on the new frames themselves;
    none within ``blend_frames`` of a seam where the source's foot moves (see :func:`hold_support`)."""
    found = detect_contacts(motion[lo : hi + 1], body, scene)
    detected = np.stack([getattr(found, foot)[start - lo : end - lo + 1] for foot in FEET], axis=1)
    carried_masks = carried.masks(detected, motion.fps)
    # A foot the new frames rest on the ground is a support too, whatever the sources say: the blend of a
    # standing and a walking clip shuffles its feet over the floor, and a shuffle held becomes steps.
    masks = {foot: carried_masks[foot] | detected[:, side] for side, foot in enumerate(FEET)}
    outside = motion[[max(lo, start - 1), start, end, min(hi, end + 1)]]
    for foot, speeds in _seam_foot_speeds(outside, body, scene).items():
        if masks[foot][0] and speeds[0] > SEAM_REST_SPEED:
            masks[foot][: blend_frames + 1] = False
        if masks[foot][-1] and speeds[1] > SEAM_REST_SPEED:
            masks[foot][-(blend_frames + 1) :] = False
    return masks


def _seam_foot_speeds(frames: Motion, body: BodyMap, scene: Scene) -> dict[str, tuple[float, float]]:
    """Ankle ground speeds (body heights / s) of the source at the two seams, from four frames: the one before
    seam A (or A itself), A, B and the one after B (or B itself)."""
    positions = world_positions(frames, end_sites=True)
    speeds = {}
    for foot, leg in zip(FEET, body.legs):
        ground = scene.ground(positions[:, leg.end])
        steps = np.linalg.norm(ground[[1, 3]] - ground[[0, 2]], axis=-1) * frames.fps / scene.height
        speeds[foot] = (float(steps[0]), float(steps[1]))
    return speeds


def _shift_body(motion: Motion, body: BodyMap, offset: np.ndarray, world_rot: np.ndarray) -> Motion:
    """``motion`` with the body moved by world ``offset (F, 3)``, on the joint
    :func:`segue.footskate.plant_feet` moves (in its parent's frame)."""
    mover = body_root(motion.skeleton, body)
    if mover is None:
        return motion
    parent = motion.skeleton.parents[mover]
    local = offset if parent < 0 else quat_rotate(quat_conj(world_rot[:, parent]), offset)
    translations = motion.translations.copy()
    translations[:, mover] += local
    return motion.with_arrays(translations=translations)

"""Analytic limb IK: hinge flexion from the reach, swivel angle, joint limits as swivel intervals, continuity.

A limb is ``S1`` (hip or shoulder: the *upper* joint) – ``F`` (knee or elbow: the *middle* joint) – ``S2`` (ankle
or wrist: the *end*). For a target position of the end, the solution is closed form (paper §1, eq. 1–7; Tolani,
Goswami, Badler 2000), vectorised over frames:

1. **Flexion.** BVH knees and elbows are 3-DOF joints, so the hinge axis ``h`` is estimated once per limb: the
   normalised sum over frames of ``a × c`` (thigh × shin, expressed in the frame of the middle joint's parent),
   so the most bent frames weigh most and a nearly straight frame adds almost nothing (:func:`hinge_axis`).
   The knee's local rotation becomes ``R(h, δ) · q_knee``: only the flexion about ``h`` changes, the rest of
   the joint's rotation is kept. With ``a`` the thigh vector and ``c`` the shin vector (both in the upper
   joint's frame), ``|a + R(h, δ) c|² = |a|² + |c|² + 2K + 2ρ cos(δ − δ0)`` (the paper's ``a cos θ4 + b sin θ4
   = c``, eq. 4), so the distance hip → target fixes ``|θ|``, ``θ = δ − δ0`` the flexion from the straightest
   pose; ``θ > 0`` (bending towards the side ``h`` says the limb bends to in the data) is the anatomical root.
   **Which side** (:func:`_flexion_sides`): a source knee that bends backwards by a few degrees (``θ_s < 0``:
   a hyperextended stance knee, or a hinge estimate off by a little) keeps its side where it can, so a target
   at the source's own end position gives back the source exactly and a target near it changes the knee
   little. The sign of θ can change continuously only at full extension, so the side is chosen per *backward
   span* (a maximal run of frames where the source bends backwards): the solved frames of a span keep the
   backward side if none of them would bend backwards more than ``backward_slack`` (:class:`segue.feet.settings.LimbSettings`) beyond the source's own
   bend, and if that joins the frames around the span (the source's, or solved ones on the anatomical side)
   with no larger jump than turning the span to the anatomical side would: the sum over the frame steps
   touching the span of ``|Δθ − Δθ_s|``, the step's departure from the source's. Otherwise they bend
   forwards by ``|θ|`` (the anatomical root).
2. **Swivel.** The limb axis is ``n = t / |t|`` (``t`` the target relative to the hip, in the frame of the hip's
   parent). The knee circle (eq. 5–7) is parameterised by the swivel angle ``φ`` of the limb's *bend direction*
   ``n × h`` about ``n``, measured from a reference ``u ⟂ n`` (``φ = 0``) towards ``v = n × u``. For a true hinge
   the bend direction points from the circle's centre to the knee, so ``φ`` is the paper's angle; unlike the
   knee position it stays defined when the limb is straight. ``u`` is a fixed direction ``u_ref`` (the mean
   bend direction of the data) carried from a fixed axis ``n_ref`` (the mean limb direction of the data) to
   ``n`` by the shortest rotation. The paper projects a fixed vector ``p`` onto the plane ``⟂ n`` instead,
   which breaks down when ``n`` passes ``±p``; the transport breaks down only at ``n = −n_ref``, the
   direction opposite the limb's mean direction (``docs/method.md`` says how near the shared clips come), where
   :func:`segue.model.rotation.quat_between` falls back to another axis. The hip rotation is then
   ``R1(φ) = R(n, φ) · R1(0)``: every hip rotation that puts the end on the target, one per ``φ``.
3. **End.** With a wished world orientation ``G`` of the end joint, its local rotation is
   ``T2 = (parent world rotation)⁻¹ · G`` (paper ``T2 = (T1 A Ty B)⁻¹ G``); without one it is kept.

Joints between hip and knee or between knee and ankle (twist bones, MakeHuman's ``upperleg02``) keep their
local rotations, so they are carried rigidly. Only rotations change: bone lengths never do.

**Which swivel.** The wished ``φ`` is the source motion's own (measured the same way) unless one is given.
Joint limits (:class:`JointLimits`: per joint, ranges of its Euler angles in its own channel order) of the
hip, and of the end joint when its orientation is prescribed, become feasible swivel intervals in closed form:
by the identity above every entry of their rotation matrices is ``ξ + β sin φ + α cos φ``, so the swivel
values where an Euler angle meets a bound are roots of such sinusoids (Tolani: ``sin θ = …`` for the middle
angle, ``atan2`` of two such expressions for the outer ones; plus the extrema of the middle angle, where a
Tait–Bryan decomposition passes its pole). Between consecutive roots feasibility is constant and is tested at
the midpoint, which gives exact intervals (no sampling, no bisection). The knee's flexion follows from the
target distance alone, so limits of the middle joint are not used.

**Continuity** (paper §1). Each frame takes the wished ``φ`` if it lies in the feasible interval that holds the
previous frame's ``φ`` (or, once the intervals have moved off it, the interval nearest it), else the point of
that interval nearest the wish; so the swivel never jumps across an infeasible gap unless its interval
vanishes. The first frame of each run of consecutive solved frames takes the feasible point nearest its wish.
A frame with no feasible ``φ`` takes the one minimising the summed excess over the bounds plus
``continuity_weight`` (:class:`segue.feet.settings.LimbSettings`) times its distance from the previous frame's ``φ`` (a grid, then golden-section
refinement), and is flagged. The recurrence visits only the frames where the wish is cut or changes interval;
everything else is vectorised over frames.

**Degenerate cases.** ``reach`` is the longest distance the limb spans about its hinge axis. A target farther
than ``(1 − m − s)·reach`` (``m = reach_margin``, ``s = softness``) and farther than the source frame's own
hip–end distance is pulled back along the limb axis by an exponential soft limit that tends to
``(1 − m)·reach`` (C¹: as a target sweeps through full extension the knee slows down and straightens smoothly
instead of stopping dead, the "pop" Kovar et al. 2002 avoid by stretching bones, which segue never does). The
zone never starts nearer than the source's distance, and the limit is never nearer than it either, so the
source's own end positions (a straight stance leg, even one straighter than ``1 − m``) are met exactly, and
beyond an already straight source limb the knee has little left to straighten. A
target nearer the hip than the folded limb reaches is pushed out. Both are flagged ``unreachable`` (and
``reached`` says where the end went); every other target is met to rounding. A target at the hip keeps the
current limb direction. NaN or infinite input raises ValueError naming the frame. No output is ever NaN.

API
---
* ``limb_chain(skeleton, limb, motion=None, *, hinge=None) -> LimbChain``: the unchanging model of one limb
  (joint indices, the joints carried between, and — from ``motion``, once — the hinge axis and swivel
  reference; without ``motion`` each solve estimates them from the motion it is given).
* ``solve_limb(motion, chain, targets, orientations=None, *, frames=None, limits=None, swivel=None,
  settings=LimbSettings()) -> IKResult``: targets ``(F, 3)`` world positions of the end;
  orientations ``(F, 4)`` quaternions or ``(F, 3, 3)`` matrices (world), None keeps the end's local rotation;
  ``frames`` a bool mask or indices (the others untouched, their targets ignored); ``swivel`` ``(F,)`` radians.
* ``LimbSettings`` (:mod:`segue.feet.settings`): the reach margin and soft zone, the backward slack and the
  continuity weight.
* ``IKResult``: ``motion`` (only the limb's upper, middle and end rotations changed, on the solved frames),
  ``swivel (F,)`` radians in ``[-π, π)`` (the source's on frames not solved), ``unreachable (F,)``,
  ``limits_violated (F,)`` and ``reached (F, 3)``, the world position the end reaches.
* ``JointLimits(lower, upper)`` ``(J, 3)`` degrees; ``JointLimits.from_motions(motions, margin=10.0)`` (the
  data's ranges, widened), ``JointLimits.read(path, skeleton, base=None)`` (a JSON file overriding ``base``),
  ``.write(path, skeleton)``, ``.violation(motion) -> (F, J, 3)`` degrees.
* ``swivel_angle(motion, chain) -> (F,)``, ``hinge_axis(motion, chain) -> (3,)``,
  ``limb_flexion(motion, chain) -> (F,)`` (signed, radians),
  ``swivel_reference(motion, chain) -> (n_ref, u_ref)``: what the solver measures.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..character.bodymap import LIMBS, Limb, find_body_map
from ..character.limbs import LIMB_FORMS, LimbChain, chain_of
from ..io.limits import read_limit_ranges, write_limit_ranges
from ..kinematics.forward import WorldPose
from ..model.checks import expect_instance
from ..model.intervals import label_runs
from ..model.motion import Motion, expect_motion
from ..model.rotation import (
    AXES,
    quat_between,
    quat_conj,
    quat_from_axis_angle,
    quat_from_matrix,
    quat_identity,
    quat_mul,
    quat_rotate,
    quat_to_matrix,
    wrap_angle,
)
from ..model.skeleton import Skeleton, expect_skeleton
from .settings import LimbSettings, with_overrides

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, eq=False)
class IKResult:
    """What :func:`solve_limb` returns (see the module docstring).

    Attributes
    ----------
    motion : Motion
        The input motion with only the limb's joints' local rotations changed on the solved frames.
    swivel : numpy.ndarray, shape (F,)
        Swivel angle used, radians in ``[-π, π)``; the source's own on frames not solved.
    unreachable : numpy.ndarray, shape (F,)
        True where the target was pulled back inside the reach (or pushed out of the folded limb's reach) by
        more than 1e-10 of the reach; the end then reaches ``reached``, not the target. Elsewhere it meets the
        target to rounding.
    limits_violated : numpy.ndarray, shape (F,)
        True where no swivel satisfies the joint limits (the least violating taken).
    reached : numpy.ndarray, shape (F, 3)
        World position of the end after the solve, file units (the source's on frames not solved).
    """

    motion: Motion
    swivel: np.ndarray
    unreachable: np.ndarray
    limits_violated: np.ndarray
    reached: np.ndarray


def limb_chain(
    skeleton: Skeleton,
    limb: str | Limb | tuple[int, int, int],
    motion: Motion | None = None,
    *,
    hinge: np.ndarray | None = None,
    pose: WorldPose | None = None,
) -> LimbChain:
    """The model of one limb, its hinge axis and swivel reference estimated once from a motion if one is given.

    With ``motion``, the hinge axis (unless ``hinge`` gives it) and the swivel reference are estimated from it
    once and kept, so that every later solve measures ``φ`` the same way; without, each solve estimates them
    from the motion it is given. A :class:`segue.character.Character` keeps its legs' chains
    (:attr:`segue.character.Character.legs`, estimated at each solve).

    Parameters
    ----------
    skeleton : Skeleton
        The skeleton of the limb.
    limb : str, Limb or (int, int, int)
        The limb: its name (``left_leg``, ``right_leg``, ``left_arm``, ``right_arm``: the body map found from
        ``motion``, else from the skeleton's joint names, says which joints it is), or its points
        (:func:`segue.character.limbs.chain_of`).
    motion : Motion, optional
        A motion of the skeleton to estimate the hinge axis and the swivel reference from.
    hinge : numpy.ndarray, shape (3,), optional
        The hinge axis, in the frame of the middle joint's parent (normalised here).
    pose : WorldPose, optional
        The world pose of ``motion``, where computed already (else forward kinematics here).

    Returns
    -------
    LimbChain
    """
    expect_skeleton(skeleton)
    if isinstance(limb, str):
        if limb not in LIMBS:
            raise ValueError(f"limb {limb!r}: expected {LIMB_FORMS}")
        limb = find_body_map(skeleton if motion is None else motion).limb(limb)
    chain = chain_of(skeleton, limb)
    if hinge is not None:
        hinge = np.asarray(hinge, dtype=float)
        norm = np.linalg.norm(hinge)
        if hinge.shape != (3,) or not np.isfinite(norm) or norm == 0:
            raise ValueError(f"hinge axis must be a non-zero vector (3,), got {hinge!r}")
        chain = replace(chain, hinge_axis=hinge / norm)
    if motion is not None:
        _, hinge, reference_axis, reference = _model(motion, chain, pose)
        chain = replace(chain, hinge_axis=hinge, reference_axis=reference_axis, reference=reference)
    return chain


@dataclass(frozen=True)
class _LimbPose:
    """Per-frame geometry of a limb in a motion, everything but the three solved rotations (arrays ``(F, …)``).

    ``parent_rot``: world rotation of the upper joint's parent (identity for a root); ``upper_pos``: world
    position of the upper joint; ``upper_rot``, ``middle_rot``, ``end_rot``: local rotations (``end_rot`` None
    for an End Site end); ``thigh``: upper → middle in the upper joint's frame; ``upper_to_middle``: rotation
    from the upper joint's frame to the middle joint's parent frame; ``shin``: middle → end in the middle
    joint's frame; ``middle_to_end``: rotation from the middle joint's frame to the end joint's parent frame.
    """

    parent_rot: np.ndarray
    upper_pos: np.ndarray
    upper_rot: np.ndarray
    middle_rot: np.ndarray
    end_rot: np.ndarray | None
    thigh: np.ndarray
    upper_to_middle: np.ndarray
    shin: np.ndarray
    middle_to_end: np.ndarray

    def take(self, frames: np.ndarray) -> _LimbPose:
        return _LimbPose(*(None if v is None else v[frames] for v in self.__dict__.values()))

    def shin_in_upper(self, middle_rot: np.ndarray | None = None) -> np.ndarray:
        """Middle → end in the upper joint's frame, with the given (or the source) middle rotation."""
        rot = self.middle_rot if middle_rot is None else middle_rot
        return quat_rotate(quat_mul(self.upper_to_middle, rot), self.shin)


def _limb_pose(motion: Motion, chain: LimbChain, pose: WorldPose | None = None) -> _LimbPose:
    """The limb's geometry in ``motion``, whose world pose ``pose`` is (computed here if None)."""
    skeleton = motion.skeleton
    if not skeleton.same_hierarchy(chain.skeleton):
        raise ValueError(f"limb {chain.name()}: the motion's skeleton is not the one the limb was made for")
    pose = WorldPose.of(motion) if pose is None else pose
    world_rot, world_pos = pose.rotations, pose.positions
    parent = skeleton.parents[chain.upper]
    parent_rot = world_rot[:, parent] if parent >= 0 else quat_identity((motion.num_frames,))
    upper_inv = quat_conj(world_rot[:, chain.upper])
    middle_inv = quat_conj(world_rot[:, chain.middle])
    end_pos = pose.points[:, chain.end]
    if chain.end_joint is not None:
        end_parent = skeleton.parents[chain.end_joint]
    else:
        end_parent = skeleton.end_site_parents[chain.end - skeleton.num_joints]
    return _LimbPose(
        parent_rot=parent_rot,
        upper_pos=world_pos[:, chain.upper],
        upper_rot=motion.rotations[:, chain.upper],
        middle_rot=motion.rotations[:, chain.middle],
        end_rot=None if chain.end_joint is None else motion.rotations[:, chain.end_joint],
        thigh=quat_rotate(upper_inv, world_pos[:, chain.middle] - world_pos[:, chain.upper]),
        upper_to_middle=quat_mul(upper_inv, world_rot[:, skeleton.parents[chain.middle]]),
        shin=quat_rotate(middle_inv, end_pos - world_pos[:, chain.middle]),
        middle_to_end=quat_mul(middle_inv, world_rot[:, end_parent]),
    )


def _unit(v: np.ndarray, tiny: float = 1e-300) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), tiny)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _perpendicular_axis(direction: np.ndarray) -> np.ndarray:
    """The coordinate axis most perpendicular to ``direction (3,)``, made exactly perpendicular and unit."""
    axis = np.eye(3)[int(np.argmin(np.abs(direction)))]
    return _unit(axis - np.dot(axis, direction) * direction)


def _estimate_hinge(pose: _LimbPose) -> np.ndarray:
    # a × c in the middle joint's parent frame; |a × c| / (|a| |c|) = sin(bend) weighs the most bent frames most.
    thigh = quat_rotate(quat_conj(pose.upper_to_middle), pose.thigh)
    shin = quat_rotate(pose.middle_rot, pose.shin)
    normals = (
        np.cross(thigh, shin)
        / np.maximum(np.linalg.norm(thigh, axis=-1) * np.linalg.norm(shin, axis=-1), 1e-300)[:, None]
    )
    total = normals.sum(axis=0)
    if np.linalg.norm(normals, axis=-1).max(initial=0.0) < 1e-6:
        # The limb is straight in every frame: any axis perpendicular to the thigh bends it.
        return _perpendicular_axis(_unit(thigh.mean(axis=0)))
    return _unit(total)


def hinge_axis(motion: Motion, chain: LimbChain) -> np.ndarray:
    """The limb's hinge axis: the chain's, else estimated from a motion.

    The estimate is the normalised sum of the bend-plane normals of all frames, the most bent frames weighing
    most; an axis perpendicular to the thigh when the limb is straight in every frame.

    Parameters
    ----------
    motion : Motion
        A motion of the chain's skeleton, the axis estimated from its frames.
    chain : LimbChain
        The limb, whose own hinge axis (if any) is taken instead.

    Returns
    -------
    numpy.ndarray, shape (3,)
        Unit axis in the frame of the middle joint's parent.
    """
    return _model(motion, chain)[1]


def limb_flexion(motion: Motion, chain: LimbChain, pose: WorldPose | None = None) -> np.ndarray:
    """The limb's signed flexion at every frame, from its straightest pose about its hinge axis.

    Parameters
    ----------
    motion : Motion
        The motion, ``F`` frames.
    chain : LimbChain
        The limb (its hinge axis, else the one :func:`hinge_axis` estimates from ``motion``).
    pose : WorldPose, optional
        ``motion``'s world pose (computed here if None).

    Returns
    -------
    numpy.ndarray, shape (F,)
        Radians: positive bends the anatomical way, negative backwards (a hyperextended knee).
    """
    limb, hinge = _model(motion, chain, pose)[:2]
    return _source_flexion(limb, hinge)


def _bend_direction(axis: np.ndarray, hinge: np.ndarray, knee: np.ndarray) -> np.ndarray:
    """``axis × hinge`` (unnormalised): the way the knee bulges from the limb axis; the knee offset where the
    hinge is parallel to the axis."""
    bend = np.cross(axis, hinge)
    weak = np.linalg.norm(bend, axis=-1) < 1e-9
    if np.any(weak):
        offset = knee - _dot(knee, axis)[..., None] * axis
        bend = np.where(weak[..., None], offset, bend)
    return bend


def _source_frame(pose: _LimbPose, hinge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Limb axis and bend direction of the source pose ``(F, 3)``, in the upper joint's parent frame."""
    hinge_upper = quat_rotate(pose.upper_to_middle, hinge)
    axis = _unit(quat_rotate(pose.upper_rot, pose.thigh + pose.shin_in_upper()))
    knee = quat_rotate(pose.upper_rot, pose.thigh)
    return axis, _bend_direction(axis, quat_rotate(pose.upper_rot, hinge_upper), knee)


def _estimate_reference(pose: _LimbPose, hinge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    axis, bend = _source_frame(pose, hinge)
    reference_axis = axis.mean(axis=0)
    if np.linalg.norm(reference_axis) < 1e-6:
        reference_axis = axis[0]
    reference_axis = _unit(reference_axis)
    # Mean bend direction, each frame's carried to the reference axis, so the data's swivel is about zero.
    carried = quat_rotate(quat_between(axis, np.broadcast_to(reference_axis, axis.shape)), _unit(bend))
    reference = carried.mean(axis=0)
    reference -= np.dot(reference, reference_axis) * reference_axis
    if np.linalg.norm(reference) < 1e-6:
        return reference_axis, _perpendicular_axis(reference_axis)
    return reference_axis, _unit(reference)


def _model(motion: Motion, chain: LimbChain,
           world: WorldPose | None = None) -> tuple[_LimbPose, np.ndarray, np.ndarray, np.ndarray]:
    """The limb's pose in ``motion`` (of world pose ``world``, computed if None), its hinge axis and swivel
    reference (the chain's, else estimated)."""
    pose = _limb_pose(motion, chain, world)
    hinge = chain.hinge_axis if chain.hinge_axis is not None else _estimate_hinge(pose)
    if chain.reference is not None:
        return pose, hinge, chain.reference_axis, chain.reference
    return pose, hinge, *_estimate_reference(pose, hinge)


def limb_reach(motion: Motion, chain: LimbChain) -> np.ndarray:
    """The longest distance the limb spans about its hinge axis (the solver's ``reach``, module docstring):
    targets within ``(1 − reach_margin)`` of it are met to rounding.

    Parameters
    ----------
    motion : Motion
        A motion of the chain's skeleton, ``F`` frames.
    chain : LimbChain
        The limb (its hinge axis, else estimated from ``motion``).

    Returns
    -------
    numpy.ndarray, shape (F,)
        File units.
    """
    pose, hinge, _, _ = _model(motion, chain)
    base, cos_part, sin_part = _flexion_parts(pose, hinge)
    return np.sqrt(base + 2.0 * np.hypot(cos_part, sin_part))


def swivel_reference(motion: Motion, chain: LimbChain) -> tuple[np.ndarray, np.ndarray]:
    """The swivel reference ``(n_ref, u_ref)``: the chain's, else estimated from a motion (mean limb direction,
    and mean bend direction carried to it).

    Parameters
    ----------
    motion : Motion
        A motion of the chain's skeleton, the reference estimated from its frames.
    chain : LimbChain
        The limb, whose own reference (if any) is taken instead.

    Returns
    -------
    reference_axis : numpy.ndarray, shape (3,)
        ``n_ref``, a unit vector in the upper joint's parent frame.
    reference : numpy.ndarray, shape (3,)
        ``u_ref ⟂ n_ref``, a unit vector in the same frame.
    """
    return _model(motion, chain)[2:]


def _swivel_basis(axis: np.ndarray, reference_axis: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``u`` (φ = 0) and ``v = n × u`` ``(F, 3)`` for limb axes ``n (F, 3)``: ``u_ref`` carried from ``n_ref``."""
    u = quat_rotate(quat_between(np.broadcast_to(reference_axis, axis.shape), axis), reference)
    return u, np.cross(axis, u)


def _swivel_of(axis: np.ndarray, bend: np.ndarray, reference_axis: np.ndarray, reference: np.ndarray) -> np.ndarray:
    u, v = _swivel_basis(axis, reference_axis, reference)
    return np.arctan2(_dot(bend, v), _dot(bend, u))


def swivel_angle(motion: Motion, chain: LimbChain) -> np.ndarray:
    """The swivel angle of the limb in every frame of a motion.

    Parameters
    ----------
    motion : Motion
        ``F`` frames of the chain's skeleton.
    chain : LimbChain
        The limb.

    Returns
    -------
    numpy.ndarray, shape (F,)
        Radians, in ``[-π, π)``.
    """
    pose, hinge, reference_axis, reference = _model(motion, chain)
    return wrap_angle(_swivel_of(*_source_frame(pose, hinge), reference_axis, reference))


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Ranges of every joint's Euler angles, in degrees, in the joint's own channel order.

    Column ``k`` of joint ``j`` is the angle about the ``k``-th axis of ``skeleton.rotation_order(j)``, in the
    BVH (intrinsic) convention of :mod:`segue.model.rotation`, on the branch scipy returns: the middle angle
    within ±90°, the outer angles compared modulo 360°, so a range may cross ±180° (``[170, 190]``).
    ``-inf``/``inf`` (or a span of 360° or more) leaves an angle free. Only joints with three rotation channels
    can be limited. The file form is :mod:`segue.io.limits`.

    Attributes
    ----------
    lower : numpy.ndarray, shape (J, 3)
        Lowest angles, degrees.
    upper : numpy.ndarray, shape (J, 3)
        Highest angles, degrees (``>= lower``).
    """

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float)
        upper = np.array(self.upper, dtype=float)
        if lower.ndim != 2 or lower.shape[1] != 3 or upper.shape != lower.shape:
            raise ValueError(f"joint limits must be two arrays shaped (J, 3), got {lower.shape} and {upper.shape}")
        if np.isnan(lower).any() or np.isnan(upper).any() or np.any(lower > upper):
            raise ValueError("joint limits: every lower bound must be a number no higher than its upper bound")
        if np.any(np.isfinite(lower) != np.isfinite(upper)):
            raise ValueError("joint limits: an angle is limited on both sides or on neither (a range on a circle)")
        free = (upper - lower) >= 360.0
        lower[free], upper[free] = -np.inf, np.inf
        for value in (lower, upper):
            value.setflags(write=False)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)

    @classmethod
    def free(cls, skeleton: Skeleton) -> JointLimits:
        """No limits on any joint.

        Parameters
        ----------
        skeleton : Skeleton
            ``J`` joints.

        Returns
        -------
        JointLimits
        """
        shape = (skeleton.num_joints, 3)
        return cls(np.full(shape, -np.inf), np.full(shape, np.inf))

    @classmethod
    def from_motions(cls, motions: Motion | Sequence[Motion], margin: float = 10.0) -> JointLimits:
        """The range of every Euler angle seen in some motions, widened.

        Outer angles take the shortest arc that holds every sample (so a range across ±180° stays short).

        Parameters
        ----------
        motions : Motion or sequence of Motion
            Motions of one skeleton.
        margin : float
            Degrees added on both sides of every range.

        Returns
        -------
        JointLimits
        """
        motions = [motions] if isinstance(motions, Motion) else list(motions)
        if not motions:
            raise ValueError("joint limits from motions: no motion given")
        skeleton = motions[0].skeleton
        if any(not skeleton.same_hierarchy(m.skeleton) for m in motions[1:]):
            raise ValueError("joint limits from motions: the motions have different skeletons")
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"joint limits margin must be a non-negative number of degrees, got {margin}")
        rotations = np.concatenate([m.rotations for m in motions])
        limits = cls.free(skeleton)
        lower, upper = np.array(limits.lower), np.array(limits.upper)
        for j in range(skeleton.num_joints):
            order = skeleton.rotation_order(j)
            if len(order) != 3:
                continue
            angles = np.degrees(_euler_angles(_matrix_entries(quat_to_matrix(rotations[:, j])), _euler_formulas(order)))
            low, span = _covering_arc(angles)
            lower[j], upper[j] = low - margin, low + span + margin
        return cls(lower, upper)

    @classmethod
    def read(cls, path: str | os.PathLike, skeleton: Skeleton, base: JointLimits | None = None) -> JointLimits:
        """Limits from a joint-limit JSON file (:mod:`segue.io.limits`), overriding ``base`` where it gives them.

        Parameters
        ----------
        path : path-like
            The file: ``{"joints": {"LeftUpLeg": {"X": [-120, 40], "Y": [-40, 40], "Z": null}}}``, ranges in
            degrees per axis letter of the joint's channel order, null for free.
        skeleton : Skeleton
            The skeleton the joint names refer to (``J`` joints).
        base : JointLimits, optional
            The limits of the joints and axes the file leaves out; default: free.

        Returns
        -------
        JointLimits
            ``(J, 3)`` ranges in degrees.

        Raises
        ------
        LimitFileError
            A ``ValueError`` naming the file, the line and what is wrong: its form, a joint not in the skeleton,
            a joint without three rotation channels, an axis that is not one of the joint's channels.
        """
        ranges = read_limit_ranges(path, {name: skeleton.rotation_order(j) for j, name in enumerate(skeleton.names)})
        base = cls.free(skeleton) if base is None else base
        lower, upper = np.array(base.lower), np.array(base.upper)
        for name, axes in ranges.items():
            j = skeleton.index(name)
            order = skeleton.rotation_order(j)
            for axis, bounds in axes.items():
                k = order.index(axis.upper())
                lower[j, k], upper[j, k] = (-np.inf, np.inf) if bounds is None else bounds
        return cls(lower, upper)

    def write(self, path: str | os.PathLike, skeleton: Skeleton) -> None:
        """Write the limits of every limited joint as a joint-limit JSON file that :meth:`read` reads back.

        Parameters
        ----------
        path : path-like
            The file to write (atomically).
        skeleton : Skeleton
            The skeleton of the limits (``J`` joints): its names and channel orders go into the file.
        """
        self._check(skeleton)
        joints = {}
        for j, name in enumerate(skeleton.names):
            order = skeleton.rotation_order(j)
            if len(order) == 3 and np.isfinite(self.lower[j]).any():
                joints[name] = {
                    axis: None if not np.isfinite(self.lower[j, k]) else (self.lower[j, k], self.upper[j, k])
                    for k, axis in enumerate(order)
                }
        write_limit_ranges(path, joints)

    def violation(self, motion: Motion) -> np.ndarray:
        """How far each Euler angle of each frame lies outside its range.

        Parameters
        ----------
        motion : Motion
            ``F`` frames of the limits' skeleton.

        Returns
        -------
        numpy.ndarray, shape (F, J, 3)
            Degrees (0 inside).
        """
        self._check(motion.skeleton)
        out = np.zeros((motion.num_frames, motion.skeleton.num_joints, 3))
        for j in range(motion.skeleton.num_joints):
            order = motion.skeleton.rotation_order(j)
            if len(order) != 3 or not np.isfinite(self.lower[j]).any():
                continue
            angles = _euler_angles(_matrix_entries(quat_to_matrix(motion.rotations[:, j])), _euler_formulas(order))
            out[:, j] = np.degrees(_excess(angles, *self.radians(j)))
        return out

    def _check(self, skeleton: Skeleton) -> None:
        if self.lower.shape[0] != skeleton.num_joints:
            raise ValueError(f"joint limits for {self.lower.shape[0]} joints, the skeleton has {skeleton.num_joints}")

    def limited(self, joint: int, skeleton: Skeleton) -> bool:
        """Whether any Euler angle of a joint is limited (it must have three rotation channels).

        Parameters
        ----------
        joint : int
            Joint index.
        skeleton : Skeleton
            The skeleton.

        Returns
        -------
        bool
        """
        return len(skeleton.rotation_order(joint)) == 3 and bool(np.isfinite(self.lower[joint]).any())

    def radians(self, joint: int) -> tuple[np.ndarray, np.ndarray]:
        """The bounds of a joint in radians.

        Parameters
        ----------
        joint : int
            The joint whose three Euler angles' bounds are wanted.

        Returns
        -------
        lower, upper : numpy.ndarray, shape (3,)
            Radians.
        """
        return np.radians(self.lower[joint]), np.radians(self.upper[joint])


def _covering_arc(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per column of ``angles (N, 3)`` (degrees), the shortest arc holding every sample: ``(start, span)``."""
    ordered = np.sort(np.mod(angles, 360.0), axis=0)
    gaps = np.diff(np.concatenate((ordered, ordered[:1] + 360.0)), axis=0)
    widest = np.argmax(gaps, axis=0)
    columns = np.arange(angles.shape[1])
    start = ordered[(widest + 1) % len(ordered), columns]
    # The arc runs from the sample after the widest gap round to the sample before it.
    span = np.maximum(ordered[widest, columns] + np.where(widest == len(ordered) - 1, 0.0, 360.0) - start, 0.0)
    start = np.where(start > 180.0, start - 360.0, start)
    return start, span


def _excess(angles: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Radians by which ``angles (..., 3)`` lie outside the circular ranges ``[lower, upper]`` (0 inside)."""
    span = upper - lower
    free = ~np.isfinite(span)
    low = np.where(free, 0.0, lower)
    above = np.mod(angles - low, TWO_PI)  # how far past the lower bound, going up
    outside = np.minimum(above - np.where(free, TWO_PI, span), TWO_PI - above)
    return np.where(free | (above <= np.where(free, TWO_PI, span)), 0.0, np.maximum(outside, 0.0))


# Each Euler angle as a function of the rotation matrix M, on scipy's branch: ("atan2", y, x) or ("asin", y, None),
# with y and x sums of signed entries (sign, row, column) of M. BVH orders name three different axes (a channel
# cannot repeat), so only Tait-Bryan orders occur: R = R_i(a) R_j(b) R_k(c).
def _euler_formulas(order: str) -> list[tuple[str, list[tuple[int, int, int]], list[tuple[int, int, int]] | None]]:
    i, j, k = (AXES.index(a) for a in order)
    sign = 1 if (j - i) % 3 == 1 else -1
    return [
        ("atan2", [(-sign, j, k)], [(1, k, k)]),
        ("asin", [(sign, i, k)], None),
        ("atan2", [(-sign, i, j)], [(1, i, i)]),
    ]


def _matrix_entries(matrix: np.ndarray):
    """An ``entry(row, column)`` accessor for matrices ``(..., 3, 3)``."""
    return lambda row, column: matrix[..., row, column]


def _combine(entry, terms) -> np.ndarray:
    return sum(sign * entry(row, column) for sign, row, column in terms)


def _euler_angles(entry, formulas) -> np.ndarray:
    """Euler angles ``(..., 3)`` (radians) from an entry accessor (see :func:`_euler_formulas`)."""
    out = []
    for kind, y, x in formulas:
        value = _combine(entry, y)
        if kind == "asin":
            out.append(np.arcsin(np.clip(value, -1.0, 1.0)))
        else:
            out.append(np.arctan2(value, _combine(entry, x)))
    return np.stack(out, axis=-1)


@dataclass(frozen=True)
class _SwivelFamily:
    """The rotation matrix of one joint as a function of the swivel: ``M(φ) = fixed + sin φ · sine + cos φ · cosine``
    (``(N, 3, 3)`` each), with the joint's Euler formulas and limits (radians ``(3,)``)."""

    fixed: np.ndarray
    sine: np.ndarray
    cosine: np.ndarray
    formulas: list
    lower: np.ndarray
    upper: np.ndarray

    def take(self, rows: np.ndarray) -> _SwivelFamily:
        return _SwivelFamily(
            self.fixed[rows], self.sine[rows], self.cosine[rows], self.formulas, self.lower, self.upper
        )

    def entry_at(self, phi: np.ndarray):
        """Entry accessor of ``M(φ)`` for swivel values ``phi (N, P)``: entries ``(N, P)``."""
        sin, cos = np.sin(phi), np.cos(phi)
        return lambda r, c: (
            self.fixed[:, r, c, None] + self.sine[:, r, c, None] * sin + self.cosine[:, r, c, None] * cos
        )

    def excess(self, phi: np.ndarray) -> np.ndarray:
        """Summed radians outside the limits ``(N, P)`` at swivel values ``phi (N, P)``."""
        return _excess(_euler_angles(self.entry_at(phi), self.formulas), self.lower, self.upper).sum(axis=-1)

    def breakpoints(self) -> np.ndarray:
        """Swivel values ``(N, K)`` where an Euler angle meets a bound, or the middle angle turns (NaN: none)."""
        entry = _matrix_entries
        points = []
        for (kind, y, x), low, high in zip(self.formulas, self.lower, self.upper, strict=True):
            if not np.isfinite(low):
                continue
            for bound in (low, high):
                if kind == "atan2":  # atan2(y, x) = bound  <=>  y cos(bound) - x sin(bound) = 0
                    terms = [(s * np.cos(bound), r, c) for s, r, c in y] + [(-s * np.sin(bound), r, c) for s, r, c in x]
                    value = 0.0
                else:  # asin(y) = bound  <=>  y = sin(bound)
                    terms, value = y, np.sin(bound)
                fixed, sine, cosine = (_combine(entry(m), terms) for m in (self.fixed, self.sine, self.cosine))
                points.append(_sinusoid_roots(sine, cosine, value - fixed))
            if kind == "asin":  # the extrema of the middle angle's sine (where it may pass its pole)
                sine, cosine = _combine(entry(self.sine), y), _combine(entry(self.cosine), y)
                turn = np.arctan2(sine, cosine)
                points.append(np.stack((turn, turn + np.pi), axis=-1))
        return np.concatenate(points, axis=-1) if points else np.zeros((len(self.fixed), 0))


def _sinusoid_roots(sine: np.ndarray, cosine: np.ndarray, value: np.ndarray) -> np.ndarray:
    """The two roots ``(N, 2)`` of ``sine · sin φ + cosine · cos φ = value`` (NaN where there are none)."""
    amplitude = np.hypot(sine, cosine)
    ratio = value / np.maximum(amplitude, 1e-300)
    spread = np.arccos(np.clip(ratio, -1.0, 1.0))
    centre = np.arctan2(sine, cosine)
    roots = np.stack((centre - spread, centre + spread), axis=-1)
    return np.where((np.abs(ratio) <= 1.0)[:, None], roots, np.nan)


def _skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``(N, 3, 3)`` of vectors ``(N, 3)``."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


@dataclass(frozen=True)
class _Intervals:
    """Feasible swivel intervals per frame: ``start``/``stop`` ``(N, K)`` radians (``start <= stop``, ``start`` in
    ``[0, 2π)``, ``stop`` possibly beyond ``2π`` for an interval across 0; NaN padding), ``full`` ``(N,)`` True
    where every swivel is feasible."""

    start: np.ndarray
    stop: np.ndarray
    full: np.ndarray

    def locate(self, phi: np.ndarray) -> np.ndarray:
        """Index ``(N,)`` of the interval holding ``phi (N,)`` (-1: none)."""
        offset = np.mod(phi[:, None] - self.start, TWO_PI)
        inside = offset <= self.stop - self.start
        index = np.where(inside.any(axis=1), np.argmax(inside, axis=1), -1)
        return np.where(self.full, 0, index)

    def clamp(self, phi: np.ndarray, index: np.ndarray) -> np.ndarray:
        """``phi (N,)`` moved to the nearest point of interval ``index (N,)`` (itself if inside)."""
        rows = np.arange(len(phi))
        start, stop = self.start[rows, index], self.stop[rows, index]
        above = start + np.mod(phi - start, TWO_PI)
        past_stop, before_start = above - stop, start + TWO_PI - above
        clamped = np.where(above <= stop, phi, np.where(past_stop <= before_start, stop, start))
        return np.where(self.full, phi, clamped)

    def nearest(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The feasible point nearest ``phi (N,)`` and its interval index, over all intervals (rows with at
        least one interval)."""
        start, stop = self.start, self.stop
        above = start + np.mod(phi[:, None] - start, TWO_PI)
        distance = np.where(above <= stop, 0.0, np.minimum(above - stop, start + TWO_PI - above))
        index = np.argmin(np.where(np.isnan(distance), np.inf, distance), axis=1)
        index = np.where(self.full, 0, index)
        return self.clamp(phi, index), index

    def take(self, rows: np.ndarray) -> _Intervals:
        return _Intervals(self.start[rows], self.stop[rows], self.full[rows])


def _intervals(families: list[_SwivelFamily], count: int) -> _Intervals:
    """Exact feasible swivel intervals of ``count`` frames from the joints' swivel families."""
    points = np.concatenate([f.breakpoints() for f in families], axis=-1)
    points = np.mod(np.where(np.isnan(points), 0.0, points), TWO_PI)
    points = np.sort(np.concatenate((np.zeros((count, 1)), points, np.full((count, 1), TWO_PI)), axis=-1), axis=-1)
    feasible = np.ones((count, points.shape[1] - 1), dtype=bool)
    middles = 0.5 * (points[:, 1:] + points[:, :-1])
    for family in families:
        feasible &= family.excess(middles) <= 0.0
    # A segment of zero length takes the state of the last non-empty segment before it (none: infeasible), so
    # that it neither splits nor opens an interval.
    nonempty = points[:, 1:] > points[:, :-1]
    last = np.maximum.accumulate(np.where(nonempty, np.arange(feasible.shape[1]), -1), axis=1)
    feasible = np.where(last >= 0, np.take_along_axis(feasible, np.maximum(last, 0), axis=1), False)
    full = ~(nonempty & ~feasible).any(axis=1)
    edge = np.zeros((count, 1), dtype=bool)
    begins = feasible & ~np.concatenate((edge, feasible[:, :-1]), axis=1)
    ends = feasible & ~np.concatenate((feasible[:, 1:], edge), axis=1)
    runs = begins.sum(axis=1)
    width = max(int(runs.max(initial=0)), 1)
    start = np.full((count, width), np.nan)
    stop = np.full((count, width), np.nan)
    rows, columns = np.nonzero(begins)
    start[rows, np.cumsum(begins, axis=1)[rows, columns] - 1] = points[rows, columns]
    rows, columns = np.nonzero(ends)
    stop[rows, np.cumsum(ends, axis=1)[rows, columns] - 1] = points[rows, columns + 1]
    # A run ending at 2π and one starting at 0 are one interval across 0: [start of the last, stop of the first + 2π].
    last_run = np.maximum(runs - 1, 0)
    index = np.arange(count)
    across = np.flatnonzero(~full & (runs > 1) & (start[:, 0] == 0.0) & (stop[index, last_run] == TWO_PI))
    start[across, 0] = start[across, last_run[across]]
    stop[across, 0] += TWO_PI
    start[across, last_run[across]] = np.nan
    stop[across, last_run[across]] = np.nan
    return _Intervals(start, stop, full)


def _circular_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(wrap_angle(a - b))


def _excess_of(families: list[_SwivelFamily], phi: np.ndarray) -> np.ndarray:
    return sum(f.excess(phi) for f in families)


def _refine_least_violating(
    families: list[_SwivelFamily], phi: np.ndarray, anchor: np.ndarray, step: float, weight: float,
    iterations: int = 48,
) -> np.ndarray:
    """Golden-section search of ``excess + weight · |φ − anchor|`` on ``[phi − step, phi + step]`` (``weight``:
    :attr:`LimbSettings.continuity_weight`)."""
    low, high = phi - step, phi + step
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(iterations):
        pair = np.stack((high - ratio * (high - low), low + ratio * (high - low)), axis=1)
        cost = _excess_of(families, pair) + weight * _circular_distance(pair, anchor[:, None])
        keep_low = cost[:, 0] <= cost[:, 1]
        high = np.where(keep_low, pair[:, 1], high)
        low = np.where(keep_low, low, pair[:, 0])
    return 0.5 * (low + high)


def _choose_swivel(
    desired: np.ndarray,
    intervals: _Intervals,
    families: list[_SwivelFamily],
    starts: np.ndarray,
    weight: float,
    samples: int = 360,
) -> tuple[np.ndarray, np.ndarray]:
    """The swivel of every frame ``(N,)`` by the continuity rule (module docstring), and the frames without a
    feasible swivel ``(N,)``. ``starts`` ``(N,)`` marks the first frame of each run of consecutive frames: it
    takes the feasible swivel nearest its wish, whatever the frame solved before. ``weight`` is
    :attr:`LimbSettings.continuity_weight`."""
    count = len(desired)
    violated = ~intervals.full & np.isnan(intervals.start).all(axis=1)
    # Frames without a feasible swivel: the excess on a grid now, the choice in the recurrence, refinement after.
    step = TWO_PI / samples
    grid = np.arange(samples) * step
    grid_excess = np.zeros((count, samples))
    if violated.any():
        grid_excess[violated] = _excess_of(
            [f.take(violated) for f in families], np.broadcast_to(grid, (violated.sum(), samples))
        )
    anchor = desired.copy()
    home = intervals.locate(desired)
    previous_home = np.where(starts, home, intervals.locate(np.concatenate((desired[:1], desired[:-1]))))
    # On these frames the wish is kept whenever the previous frame kept its own (no sequential work needed).
    keeps = (home >= 0) & (home == previous_home) & ~violated
    phi = desired.copy()
    pending = np.flatnonzero(~keeps)
    frame = int(pending[0]) if len(pending) else count
    while frame < count:
        previous = desired[frame : frame + 1] if starts[frame] else phi[frame - 1 : frame]
        row = intervals.take([frame])
        if violated[frame]:
            anchor[frame] = previous[0]
            phi[frame] = grid[np.argmin(grid_excess[frame] + weight * _circular_distance(grid, previous[0]))]
        elif starts[frame]:
            phi[frame] = row.nearest(previous)[0][0]
        else:
            holder = row.locate(previous)
            if holder[0] < 0:  # the interval moved off the previous swivel (or vanished): the one nearest it
                holder = row.nearest(previous)[1]
            phi[frame] = row.clamp(desired[frame : frame + 1], holder)[0]
        if phi[frame] == desired[frame]:  # back on the wish: skip ahead to the next frame that needs work
            later = pending[np.searchsorted(pending, frame, side="right") :]
            frame = int(later[0]) if len(later) else count
        else:
            frame += 1
    if violated.any():
        phi[violated] = _refine_least_violating(
            [f.take(violated) for f in families], phi[violated], anchor[violated], step, weight
        )
    return phi, violated


def _upper_family(zero_rot: np.ndarray, axis: np.ndarray, order: str, lower, upper) -> _SwivelFamily:
    """The hip's local rotation matrix as a function of φ: ``R(n, φ) · M0``, by Rodrigues' formula."""
    skew = _skew(axis)
    square = skew @ skew
    base = quat_to_matrix(zero_rot)
    return _SwivelFamily(base + square @ base, skew @ base, -square @ base, _euler_formulas(order), lower, upper)


def _end_family(before: np.ndarray, axis: np.ndarray, after: np.ndarray, order: str, lower, upper) -> _SwivelFamily:
    """The end joint's local rotation matrix as a function of φ: ``before · R(n, −φ) · after``."""
    skew = _skew(axis)
    square = skew @ skew
    left, right = quat_to_matrix(before), quat_to_matrix(after)
    return _SwivelFamily(
        left @ right + left @ square @ right,
        -(left @ skew @ right),
        -(left @ square @ right),
        _euler_formulas(order),
        lower,
        upper,
    )


def _frame_indices(frames, count: int) -> np.ndarray:
    """Sorted unique frame indices ``(N,)`` from a bool mask ``(F,)``, an index array, or None (all)."""
    if frames is None:
        return np.arange(count)
    frames = np.asarray(frames)
    if frames.dtype == bool:
        if frames.shape != (count,):
            raise ValueError(f"frames: a bool mask must be shaped ({count},), got {frames.shape}")
        return np.flatnonzero(frames)
    if frames.size and not np.issubdtype(frames.dtype, np.integer):
        raise ValueError(f"frames: expected a bool mask or integer frame indices, got {frames.dtype}")
    frames = frames.reshape(-1).astype(np.intp)
    bad = (frames < 0) | (frames >= count)
    if bad.any():
        raise ValueError(f"frames: index {int(frames[bad][0])} out of range for a motion of {count} frames")
    return np.unique(frames)


def _checked(values, shape: tuple[int, ...], what: str, frames: np.ndarray) -> np.ndarray:
    """``values`` as floats shaped ``shape``, finite on ``frames`` (ValueError naming the first bad frame)."""
    values = np.asarray(values, dtype=float)
    if values.shape != shape:
        raise ValueError(f"{what} must be shaped {shape}, got {values.shape}")
    finite = np.isfinite(values[frames]).all(axis=tuple(range(1, values.ndim)))
    if not finite.all():
        frame = int(frames[np.argmin(finite)])
        raise ValueError(f"{what}: frame {frame} is not finite ({values[frame]})")
    return values


def _goal_rotations(orientations, count: int, frames: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(F, 4)`` from quaternions ``(F, 4)`` or rotation matrices ``(F, 3, 3)``, checked on
    ``frames`` (ValueError naming the first bad frame)."""
    orientations = np.asarray(orientations, dtype=float)
    if orientations.shape == (count, 3, 3):
        matrices = _checked(orientations, (count, 3, 3), "orientations", frames)
        error = np.zeros(count)
        error[frames] = np.abs(np.linalg.det(matrices[frames]) - 1.0)
        if error.max() > 1e-6:
            frame = int(np.argmax(error))
            raise ValueError(
                f"orientations: frame {frame} is not a rotation matrix (determinant "
                f"{np.linalg.det(matrices[frame]):.6g})"
            )
        orientations = quat_identity((count,))
        orientations[frames] = quat_from_matrix(matrices[frames])
    orientations = _checked(orientations, (count, 4), "orientations", frames)
    norms = np.ones(count)
    norms[frames] = np.linalg.norm(orientations[frames], axis=-1)
    if norms.min() < 1e-9:
        raise ValueError(f"orientations: frame {int(np.argmin(norms))} is not a rotation (zero quaternion)")
    return orientations / norms[:, None]


def _reached_distance(distance, reach, fold, source, settings: LimbSettings) -> np.ndarray:
    """The hip–end distance ``(N,)`` the limb is solved for, given the target's (module docstring).

    Beyond the start of the soft zone the distance follows ``soft + width·(1 − exp(−excess / width))``: C¹,
    tending to the hard limit ``(1 − m)·reach``, so the knee slows down before full extension instead of
    stopping dead (the pop). Neither the zone nor the limit starts nearer than the source's own distance, so
    the source's end positions are met. Targets inside the folded limb's reach are pushed out to it.
    """
    reach_margin, softness = settings.reach_margin, settings.softness
    hard = np.maximum((1.0 - reach_margin) * reach, np.minimum(source, reach))
    soft = np.maximum(hard - softness * reach, np.minimum(source, hard))
    width = np.maximum(hard - soft, 1e-12 * reach)  # a zone of no width is a hard stop
    pulled = np.where(distance > soft, soft - width * np.expm1(-np.maximum(distance - soft, 0.0) / width), distance)
    return np.maximum(pulled, np.minimum(fold + reach_margin * reach, soft))


def _flexion_parts(pose: _LimbPose, hinge: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per frame ``(N,)``: ``base``, ``ρ cos δ0`` and ``ρ sin δ0`` of ``|thigh + R(h, δ) shin|² = base +
    2ρ cos(δ − δ0)`` (paper eq. 4; ``δ`` turns the middle joint about the hinge from the source's rotation)."""
    hinge_upper = quat_rotate(pose.upper_to_middle, hinge)
    thigh, shin = pose.thigh, pose.shin_in_upper()
    along = _dot(shin, hinge_upper)
    cos_part = _dot(thigh, shin - along[:, None] * hinge_upper)
    sin_part = _dot(thigh, np.cross(hinge_upper, shin))
    base = _dot(thigh, thigh) + _dot(shin, shin) + 2.0 * _dot(thigh, hinge_upper) * along
    return base, cos_part, sin_part


def _source_flexion(pose: _LimbPose, hinge: np.ndarray) -> np.ndarray:
    """The source's signed flexion ``θ_s = −δ0`` ``(F,)`` (radians): positive bends the anatomical way."""
    _, cos_part, sin_part = _flexion_parts(pose, hinge)
    return -np.arctan2(sin_part, cos_part)


def _flexion_sides(source: np.ndarray, index: np.ndarray, flex: np.ndarray, slack: float) -> np.ndarray:
    """The signed flexion ``(N,)`` of the solved frames ``index`` from its size ``flex (N,)``, given the source's
    signed flexion ``(F,)`` on every frame (module docstring, *which side*; ``slack``:
    :attr:`LimbSettings.backward_slack`, radians)."""
    backward = source < 0.0
    if not backward[index].any():
        return flex
    # Spans: maximal runs of backward frames, labelled 1, 2, … (0 off every span).
    label, spans = label_runs(backward)
    spans += 1
    forward = source.copy()
    forward[index] = flex
    kept = forward.copy()
    in_span = backward[index]
    kept[index[in_span]] = -flex[in_span]
    # A frame step belongs to the span of either of its frames (two different spans never touch).
    step_label = np.maximum(label[:-1], label[1:])
    source_step = np.diff(source)
    cost_forward = np.bincount(step_label, np.abs(np.diff(forward) - source_step), minlength=spans)
    cost_kept = np.bincount(step_label, np.abs(np.diff(kept) - source_step), minlength=spans)
    too_far = np.bincount(label[index], flex > -source[index] + slack, minlength=spans) > 0
    keep = (cost_kept <= cost_forward) & ~too_far
    keep[0] = False
    return np.where(keep[label[index]], -flex, flex)


def _same_sign(q: np.ndarray, like: np.ndarray) -> np.ndarray:
    """Quaternions ``q`` with their sign flipped where they point away from ``like`` (same rotations)."""
    return np.where((_dot(q, like) < 0)[:, None], -q, q)


def solve_limb(
    motion: Motion,
    chain: LimbChain,
    targets: np.ndarray,
    orientations: np.ndarray | None = None,
    *,
    frames: np.ndarray | None = None,
    limits: JointLimits | None = None,
    swivel: np.ndarray | None = None,
    reach_margin: float | None = None,
    softness: float | None = None,
    settings: LimbSettings | None = None,
    pose: WorldPose | None = None,
) -> IKResult:
    """Put the end of ``chain`` on ``targets`` in every solved frame of ``motion``, in closed form.

    Parameters
    ----------
    motion : Motion
        The source motion, ``F`` frames; only the chain's upper and middle rotations (and the end joint's, with
        ``orientations``) change, on the solved frames.
    chain : LimbChain
        The limb (:func:`limb_chain`).
    targets : numpy.ndarray, shape (F, 3)
        World positions for the end, file units (frames not solved are ignored).
    orientations : numpy.ndarray, shape (F, 4) or (F, 3, 3), optional
        World rotations wished for the end joint, unit quaternions ``(w, x, y, z)`` or rotation matrices; None
        keeps its local rotation.
    frames : numpy.ndarray, optional
        Bool mask ``(F,)`` or frame indices to solve; None: every frame.
    limits : JointLimits, optional
        Joint limits of the hip (and of the end joint with ``orientations``).
    swivel : numpy.ndarray, shape (F,), optional
        Wished swivel angles, radians; None: the source motion's own.
    reach_margin, softness : float, optional
        Override ``settings.reach_margin`` and ``settings.softness`` (fractions of the reach).
    settings : LimbSettings, optional
        The solver's settings (default :class:`segue.feet.settings.LimbSettings`): the reach margin ``m`` and
        the soft zone ``s`` before it (targets farther than ``(1 − m − s)·reach`` and than the source's own
        hip–end distance are pulled back smoothly; 0: a hard stop at ``(1 − m)·reach``, where the knee pops
        when a target sweeps through full extension), the backward slack and the continuity weight.
    pose : WorldPose, optional
        The world pose of ``motion``, or of any motion with the same rotations and translations on the chain's
        joints and their ancestors (another limb solved before changes nothing here), if the caller has it.

    Returns
    -------
    IKResult
        The solved motion, the swivel ``(F,)`` (radians), which frames were unreachable or violated the limits
        ``(F,)``, and where the end went ``(F, 3)``.

    Raises
    ------
    ValueError
        For non-finite targets, orientations or swivels on solved frames (naming the frame), badly shaped
        input, or an orientation asked of an End Site end.
    """
    expect_motion(motion)
    expect_instance(chain, LimbChain, "chain", "a LimbChain (segue.limb_chain(skeleton, \"left_leg\"))")
    count = motion.num_frames
    index = _frame_indices(frames, count)
    targets = _checked(targets, (count, 3), "targets", index)
    if orientations is not None:
        if chain.end_joint is None:
            raise ValueError(f"limb {chain.name()}: the end is an End Site; its orientation cannot be prescribed")
        orientations = _goal_rotations(orientations, count, index)
    if swivel is not None:
        swivel = _checked(swivel, (count,), "swivel", index)
    settings = with_overrides(LimbSettings, settings, reach_margin=reach_margin, softness=softness)
    if limits is not None:
        limits._check(motion.skeleton)

    everywhere, hinge, reference_axis, reference = _model(motion, chain, pose)
    swivel_used = wrap_angle(_swivel_of(*_source_frame(everywhere, hinge), reference_axis, reference))
    reached = everywhere.upper_pos + quat_rotate(
        quat_mul(everywhere.parent_rot, everywhere.upper_rot), everywhere.thigh + everywhere.shin_in_upper()
    )
    unreachable = np.zeros(count, dtype=bool)
    violated = np.zeros(count, dtype=bool)
    rotations = motion.rotations.copy()
    if not len(index):
        return IKResult(motion.with_arrays(rotations=rotations), swivel_used, unreachable, violated, reached)
    pose = everywhere.take(index)

    # Flexion: |thigh + R(h, δ) shin|² = base + 2ρ cos(δ − δ0) (paper eq. 4); θ = δ − δ0 > 0 bends the limb.
    thigh, hinge_upper = pose.thigh, quat_rotate(pose.upper_to_middle, hinge)
    base, cos_part, sin_part = _flexion_parts(pose, hinge)
    rho = np.hypot(cos_part, sin_part)
    reach = np.sqrt(base + 2.0 * rho)
    fold = np.sqrt(np.maximum(base - 2.0 * rho, 0.0))

    # Reach: far targets pulled back, near ones pushed out, along the limb axis.
    offset = quat_rotate(quat_conj(pose.parent_rot), targets[index] - pose.upper_pos)
    distance = np.linalg.norm(offset, axis=-1)
    length = _reached_distance(distance, reach, fold, np.linalg.norm(thigh + pose.shin_in_upper(), axis=-1), settings)
    unreachable[index] = np.abs(length - distance) > 1e-10 * reach
    flex = np.arccos(np.clip((length**2 - base) / np.maximum(2.0 * rho, 1e-300), -1.0, 1.0))
    flex = _flexion_sides(_source_flexion(everywhere, hinge), index, flex, settings.backward_slack)
    middle_new = quat_mul(quat_from_axis_angle(hinge, np.arctan2(sin_part, cos_part) + flex), pose.middle_rot)

    # Swivel: every hip rotation putting the end on the axis n is R(n, φ) · (the one at φ = 0).
    end_vector = thigh + pose.shin_in_upper(middle_new)
    current = quat_rotate(pose.upper_rot, end_vector)
    at_hip = distance <= 1e-12 * reach
    axis = np.where(at_hip[:, None], _unit(current), offset / np.where(at_hip, 1.0, distance)[:, None])
    aligned = quat_mul(quat_between(current, axis), pose.upper_rot)
    bend = _bend_direction(axis, quat_rotate(aligned, hinge_upper), quat_rotate(aligned, thigh))
    zero_rot = quat_mul(quat_from_axis_angle(axis, -_swivel_of(axis, bend, reference_axis, reference)), aligned)
    desired = wrap_angle(swivel[index] if swivel is not None else swivel_used[index])

    families = []
    skeleton = motion.skeleton
    if limits is not None and limits.limited(chain.upper, skeleton):
        families.append(
            _upper_family(zero_rot, axis, skeleton.rotation_order(chain.upper), *limits.radians(chain.upper))
        )
    if orientations is not None:
        goal_local = quat_mul(quat_conj(pose.parent_rot), orientations[index])
        below = quat_mul(quat_mul(pose.upper_to_middle, middle_new), pose.middle_to_end)
        if limits is not None and limits.limited(chain.end_joint, skeleton):
            families.append(
                _end_family(
                    quat_conj(quat_mul(zero_rot, below)),
                    axis,
                    goal_local,
                    skeleton.rotation_order(chain.end_joint),
                    *limits.radians(chain.end_joint),
                )
            )
    if families:
        starts = np.concatenate(([True], np.diff(index) > 1))
        phi, violated[index] = _choose_swivel(desired, _intervals(families, len(index)), families, starts,
                                             settings.continuity_weight)
    else:
        phi = desired
    upper_new = quat_mul(quat_from_axis_angle(axis, phi), zero_rot)

    rotations[index, chain.upper] = _same_sign(upper_new, pose.upper_rot)
    rotations[index, chain.middle] = _same_sign(middle_new, pose.middle_rot)
    if orientations is not None:
        end_new = quat_mul(quat_conj(quat_mul(upper_new, below)), goal_local)
        rotations[index, chain.end_joint] = _same_sign(end_new, pose.end_rot)
    swivel_used[index] = wrap_angle(phi)
    reached[index] = pose.upper_pos + quat_rotate(quat_mul(pose.parent_rot, upper_new), end_vector)
    return IKResult(motion.with_arrays(rotations=rotations), swivel_used, unreachable, violated, reached)

"""Analytic limb IK on real skeletons, checked against independent references.

References: :func:`segue.kinematics.forward.forward_kinematics` for positions, scipy's ``Rotation`` for rotation angles
and Euler angles, Rodrigues rotations (scipy ``from_rotvec``) for the swivel, and brute-force sampling of the
swivel for the feasibility of joint limits.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from segue import read_bvh
from segue.character.bodymap import LIMBS, Limb, find_body_map
from segue.character.character import Character
from segue.data import bundled_path
from segue.feet.ik import JointLimits, hinge_axis, limb_chain, solve_limb, swivel_angle, swivel_reference
from segue.io.limits import LimitFileError, read_limit_ranges, write_limit_ranges
from segue.kinematics.forward import WorldPose, forward_kinematics
from segue.model.intervals import intervals
from segue.model.motion import Motion
from segue.model.skeleton import Skeleton

from .conftest import corpus_params, shared

# Six rigs: CMU (ZYX), Bandai (6 channels per joint, zero pose not upright), Mixamo Beta (mixed per-joint Euler
# orders), GAMES-105 (XYZ, metres), iClone (twist bones), MakeHuman (joints between hip and knee and between
# knee and ankle, one frame).
CLIPS = [
    "cmu-cgspeed__01_01.bvh",
    "bandai__dataset-1_walk_normal_001.bvh",
    "mixamo-beta__idle.bvh",
    "games105__walk60.bvh",
    "iclone-cmu__002_01.bvh",
    "odd/rgbd__makehuman.bvh",
]
_cache: dict[str, Motion] = {}


def load(name: str) -> Motion:
    if name not in _cache:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _cache[name] = read_bvh(shared(name))
    return _cache[name]


def world(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World rotations and positions, End Sites appended to the positions (point indices)."""
    rot, pos = forward_kinematics(motion.skeleton, motion.rotations, motion.translations)
    sk = motion.skeleton
    if not sk.num_end_sites:
        return rot, pos
    offsets = np.tile(sk.end_site_offsets, (len(pos), 1))
    sites = pos[:, sk.end_site_parents] + Rotation.from_quat(
        rot[:, sk.end_site_parents].reshape(-1, 4), scalar_first=True
    ).apply(offsets).reshape(len(pos), -1, 3)
    return rot, np.concatenate((pos, sites), axis=1)


def segment_lengths(points: np.ndarray, limb: Limb) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.linalg.norm(points[:, limb.middle] - points[:, limb.upper], axis=-1),
        np.linalg.norm(points[:, limb.end] - points[:, limb.middle], axis=-1),
    )


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (radians) of the rotation between quaternions ``a`` and ``b`` ``(..., 4)``, accurate near zero."""
    ra = Rotation.from_quat(a.reshape(-1, 4), scalar_first=True)
    rb = Rotation.from_quat(b.reshape(-1, 4), scalar_first=True)
    return (ra.inv() * rb).magnitude().reshape(a.shape[:-1])


def wrapped(angle: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(angle)))


def euler(q: np.ndarray, order: str) -> np.ndarray:
    """Euler angles (degrees) on scipy's branch, the branch :class:`JointLimits` states."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return (
            Rotation.from_quat(q.reshape(-1, 4), scalar_first=True)
            .as_euler(order, degrees=True)
            .reshape(q.shape[:-1] + (3,))
        )


def outside(angles: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Degrees by which angles lie outside the circular ranges [lower, upper] (0 inside), computed directly."""
    result = np.zeros(np.broadcast_shapes(angles.shape, lower.shape))
    for k in range(3):
        if not np.isfinite(lower[k]):
            continue
        centre = 0.5 * (lower[k] + upper[k])
        half = 0.5 * (upper[k] - lower[k])
        off = np.abs((angles[..., k] - centre + 180.0) % 360.0 - 180.0)
        result[..., k] = np.maximum(off - half, 0.0)
    return result


def targets_within_reach(points: np.ndarray, limb: Limb, rng: np.random.Generator) -> np.ndarray:
    """The source end positions displaced by random offsets (up to 15 % of the limb), kept within 40–90 % of it."""
    l1, l2 = segment_lengths(points, limb)
    length = (l1 + l2)[:, None]
    direction = rng.normal(size=(len(points), 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = points[:, limb.end] + direction * rng.uniform(0.0, 0.15, (len(points), 1)) * length
    offset = target - points[:, limb.upper]
    distance = np.linalg.norm(offset, axis=1, keepdims=True)
    return points[:, limb.upper] + offset * np.clip(distance, 0.4 * length, 0.9 * length) / distance


def bends_backwards(motion: Motion, chain, rot: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``(F,)`` True where the source limb bends against the chain's hinge axis (a hyperextended knee)."""
    parent = Rotation.from_quat(rot[:, motion.skeleton.parents[chain.middle]], scalar_first=True).inv()
    normal = np.cross(
        parent.apply(points[:, chain.middle] - points[:, chain.upper]),
        parent.apply(points[:, chain.end] - points[:, chain.middle]),
    )
    return normal @ hinge_axis(motion, chain) < 0


def bone_lengths(points: np.ndarray, skeleton: Skeleton) -> np.ndarray:
    children = np.flatnonzero(skeleton.parents >= 0)
    return np.linalg.norm(points[:, children] - points[:, skeleton.parents[children]], axis=-1)


@pytest.mark.parametrize("name", CLIPS)
def test_reaches_random_targets_with_orientations_on_every_limb(name):
    motion = load(name)
    skeleton = motion.skeleton
    body = find_body_map(skeleton)
    rot, points = world(motion)
    rng = np.random.default_rng(3)
    for limb_name in LIMBS:
        limb = body.limb(limb_name)
        chain = limb_chain(skeleton, limb)
        targets = targets_within_reach(points, limb, rng)
        goals = None
        if chain.end_joint is not None:
            turn = Rotation.from_rotvec(rng.normal(scale=0.3, size=(motion.num_frames, 3)))
            goals = (turn * Rotation.from_quat(rot[:, chain.end_joint], scalar_first=True)).as_quat(scalar_first=True)
        result = solve_limb(motion, chain, targets, goals)
        new_rot, new_points = world(result.motion)
        l1, l2 = segment_lengths(points, limb)
        error = np.linalg.norm(new_points[:, limb.end] - targets, axis=-1) / (l1 + l2)
        assert not result.unreachable.any(), limb_name
        assert error.max() <= 1e-9, (limb_name, error.max())
        assert np.allclose(result.reached, targets, rtol=0, atol=1e-9 * (l1 + l2).max())
        if goals is not None:
            assert rotation_angle(new_rot[:, chain.end_joint], goals).max() <= 1e-9, limb_name
        # Only the limb's three rotations change; translations (hence offsets) and every bone length stay.
        assert np.array_equal(result.motion.translations, motion.translations)
        others = np.setdiff1d(np.arange(skeleton.num_joints), chain.joints)
        assert np.array_equal(result.motion.rotations[:, others], motion.rotations[:, others])
        assert (
            np.abs(bone_lengths(new_points, skeleton) - bone_lengths(points, skeleton)).max() <= 1e-9 * (l1 + l2).max()
        )
        assert np.isfinite(result.motion.rotations).all() and np.isfinite(result.swivel).all()
        assert np.allclose(np.linalg.norm(result.motion.rotations, axis=-1), 1.0, atol=1e-12)


@pytest.mark.parametrize("path", corpus_params(humans_only=True))
def test_every_shared_rig_solves_exactly_within_its_limits(path):
    """Every shared clip with a body map (at most 120 frames of it): random targets and the source's end
    orientations are met exactly, with and without the data's joint limits, which hold wherever feasible."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = read_bvh(path)
    body = find_body_map(motion.skeleton)
    motion = motion[np.unique(np.linspace(0, motion.num_frames - 1, 120).astype(int))]
    sk = motion.skeleton
    rot, points = world(motion)
    limits = JointLimits.from_motions(motion, margin=5.0)
    rng = np.random.default_rng(11)
    for limb_name in LIMBS:
        limb = body.limb(limb_name)
        chain = limb_chain(sk, limb, motion)
        targets = targets_within_reach(points, limb, rng)
        goals = None if chain.end_joint is None else rot[:, chain.end_joint]
        scale = sum(segment_lengths(points, limb)).max()
        for chosen in (None, limits):
            result = solve_limb(motion, chain, targets, goals, limits=chosen)
            new_rot, new_points = world(result.motion)
            assert np.isfinite(result.motion.rotations).all() and not result.unreachable.any()
            assert np.abs(new_points[:, limb.end] - targets).max() <= 1e-9 * scale, limb_name
            if goals is not None:
                assert rotation_angle(new_rot[:, chain.end_joint], goals).max() <= 1e-9
            if chosen is None:
                continue
            feasible = ~result.limits_violated
            for joint in (chain.upper, chain.end_joint):
                if joint is not None and len(sk.rotation_order(joint)) == 3:
                    angles = euler(result.motion.rotations[feasible, joint], sk.rotation_order(joint))
                    assert outside(angles, limits.lower[joint], limits.upper[joint]).max(initial=0.0) <= 1e-7


@pytest.mark.parametrize(
    "name", ["cmu-cgspeed__walk.bvh", "bandai__dataset-1_walk_normal_001.bvh", "games105__walk60.bvh"]
)
def test_source_targets_give_back_the_source(name):
    """With the source's own end positions and orientations, the solve changes nothing (φ stays the source's)."""
    motion = load(name)
    body = find_body_map(motion.skeleton)
    rot, points = world(motion)
    for limb_name in LIMBS:
        limb = body.limb(limb_name)
        chain = limb_chain(motion.skeleton, limb, motion)
        end = chain.end_joint
        result = solve_limb(motion, chain, points[:, limb.end], None if end is None else rot[:, end])
        # Kept exactly on every frame: straight limbs (straighter than the hard margin) and knees bending
        # backwards included.
        assert not result.unreachable.any(), limb_name
        _, new_points = world(result.motion)
        scale = sum(segment_lengths(points, limb)).max()
        assert np.abs(new_points - points).max() <= 1e-9 * scale, limb_name
        assert np.abs(wrapped(result.swivel - swivel_angle(motion, chain))).max() <= 1e-9


@pytest.mark.parametrize("name", ["games105__walk60.bvh", "iclone-cmu__002_01.bvh", "mixamo-beta__idle.bvh"])
def test_wished_swivel_turns_the_limb_about_its_axis(name):
    """Asking the source swivel plus Δ turns the source limb rigidly by Δ about the hip → target axis."""
    motion = load(name)
    body = find_body_map(motion.skeleton)
    _, points = world(motion)
    frames = np.arange(motion.num_frames)
    delta = 0.6 * np.sin(frames / 20.0) + 0.2
    for limb_name in ("left_leg", "right_arm"):
        limb = body.limb(limb_name)
        chain = limb_chain(motion.skeleton, limb, motion)
        target = points[:, limb.end]
        result = solve_limb(motion, chain, target, swivel=swivel_angle(motion, chain) + delta)
        assert not result.unreachable.any()  # every frame, straight and backward-bending knees included
        axis = target - points[:, limb.upper]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        expected = points[:, limb.upper] + Rotation.from_rotvec(axis * delta[:, None]).apply(
            points[:, limb.middle] - points[:, limb.upper]
        )
        _, new_points = world(result.motion)
        scale = sum(segment_lengths(points, limb)).max()
        assert np.abs(new_points[:, limb.middle] - expected).max() <= 1e-9 * scale
        assert np.abs(wrapped(result.swivel - swivel_angle(motion, chain) - delta)).max() <= 1e-9


def test_knees_bending_backwards_keep_their_side_for_the_source_targets():
    """A source knee bent backwards by a few degrees (walk60's stance knees against the estimated hinge) stays
    as it is when its end is asked to stay where it is: also when only some frames are solved."""
    motion = load("games105__walk60.bvh")
    rot, points = world(motion)
    for limb in find_body_map(motion.skeleton).legs:
        chain = limb_chain(motion.skeleton, limb, motion)
        backwards = bends_backwards(motion, chain, rot, points)
        assert backwards.any()
        scale = sum(segment_lengths(points, limb)).max()
        for frames in (None, np.flatnonzero(backwards)[::2], np.flatnonzero(backwards)[3:-3]):
            result = solve_limb(motion, chain, points[:, limb.end], rot[:, limb.end], frames=frames)
            _, new_points = world(result.motion)
            assert not result.unreachable.any()
            assert np.abs(new_points - points).max() <= 1e-9 * scale


def test_knees_bending_backwards_turn_forwards_when_the_target_needs_more_bend():
    """Targets 10 % nearer the hip need far more bend than the source's few degrees backwards: every knee
    bends the anatomical way, with the same interior angle on either side, the ends on their targets, and
    the knee moves per frame about as much as in the source."""
    motion = load("games105__walk60.bvh")
    rot, points = world(motion)
    for limb in find_body_map(motion.skeleton).legs:
        chain = limb_chain(motion.skeleton, limb, motion)
        backwards = bends_backwards(motion, chain, rot, points)
        targets = points[:, limb.upper] + 0.9 * (points[:, limb.end] - points[:, limb.upper])
        result = solve_limb(motion, chain, targets)
        new_rot, new_points = world(result.motion)
        assert not bends_backwards(motion, chain, new_rot, new_points).any()
        scale = sum(segment_lengths(points, limb)).max()
        assert np.abs(new_points[:, limb.end] - targets).max() <= 1e-9 * scale
        source_step = largest_step(motion.rotations[:, limb.middle])
        assert largest_step(result.motion.rotations[:, limb.middle]) <= 2.0 * source_step + 0.05
        # The source's backward frames, solved alone for their source targets, would keep their side.
        kept = solve_limb(motion, chain, points[:, limb.end], frames=backwards)
        assert bends_backwards(motion, chain, *world(kept.motion))[backwards].all()


def test_a_backward_knee_solved_on_some_frames_joins_its_neighbours():
    """Frames solved inside a span where the source knee bends backwards, for targets 1e-4 leg lengths off the
    source's: the knee keeps its side, so it joins the unsolved frames around without a jump (turning it
    forwards would jump by twice its backward bend at both ends)."""
    motion = load("games105__walk60.bvh")
    rot, points = world(motion)
    limb = find_body_map(motion.skeleton).left_leg
    chain = limb_chain(motion.skeleton, limb, motion)
    backwards = bends_backwards(motion, chain, rot, points)
    run = max(intervals(backwards), key=lambda span: span[1] - span[0])
    frames = np.arange(run[0] + 1, run[1] - 1)
    assert len(frames) >= 4
    scale = sum(segment_lengths(points, limb)).max()
    # 0.1 mm nearer the hip and to a side (for a 1 m leg): a little more bend.
    leg = points[:, limb.end] - points[:, limb.upper]
    side = np.cross(leg, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    targets = points[:, limb.upper] + 0.9999 * leg + 1e-4 * scale * side
    result = solve_limb(motion, chain, targets, rot[:, limb.end], frames=frames)
    new_rot, new_points = world(result.motion)
    assert bends_backwards(motion, chain, new_rot, new_points)[frames].all()
    assert np.abs(new_points[frames, limb.end] - targets[frames]).max() <= 1e-9 * scale
    steps = rotation_angle(result.motion.rotations[:-1, limb.middle], result.motion.rotations[1:, limb.middle])
    source_steps = rotation_angle(motion.rotations[:-1, limb.middle], motion.rotations[1:, limb.middle])
    bend = np.pi - knee_angle(points, limb)  # the source's backward bend
    for seam in (frames[0] - 1, frames[-1]):
        assert bend[seam] > np.radians(1.0)  # turning the knee forwards would jump by about twice this
        assert steps[seam] <= source_steps[seam] + 0.5 * bend[seam]


def knee_angle(points: np.ndarray, limb: Limb) -> np.ndarray:
    """Interior angle (radians) at the middle joint ``(F,)``."""
    thigh = points[:, limb.upper] - points[:, limb.middle]
    shin = points[:, limb.end] - points[:, limb.middle]
    cos = np.sum(thigh * shin, -1) / (np.linalg.norm(thigh, axis=-1) * np.linalg.norm(shin, axis=-1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def smooth_targets(motion: Motion, points: np.ndarray, limb: Limb, amplitude: float = 0.06) -> np.ndarray:
    """The source end positions plus a slow wave; no farther from the hip than 95 % of the limb, so the test
    is about the swivel and the limits, not about the singularity at full extension (tested apart)."""
    seconds = np.arange(motion.num_frames) / motion.fps
    length = sum(segment_lengths(points, limb))[:, None]
    wave = np.stack((np.sin(2.0 * seconds), np.cos(1.3 * seconds), np.sin(0.7 * seconds + 1.0)), axis=1)
    offset = points[:, limb.end] + amplitude * length * wave - points[:, limb.upper]
    distance = np.linalg.norm(offset, axis=1, keepdims=True)
    return points[:, limb.upper] + offset * np.minimum(distance, 0.95 * length) / distance


def largest_step(rotations: np.ndarray) -> float:
    """Largest rotation (radians) between consecutive frames of local rotations ``(F, 4)``."""
    return float(rotation_angle(rotations[:-1], rotations[1:]).max())


@pytest.mark.parametrize(
    "name", ["cmu-cgspeed__walk.bvh", "bandai__dataset-1_walk_normal_001.bvh", "games105__walk60.bvh"]
)
def test_continuity_for_smoothly_moving_targets(name):
    """No flips: φ and every joint of the limb move per frame about as much as in the source, with and without
    limits that cut the wished swivel."""
    motion = load(name)[1:]  # frame 0 of the CMU walk is another pose, a jump of the source itself
    body = find_body_map(motion.skeleton)
    _, points = world(motion)
    for limb_name in ("left_leg", "right_leg", "left_arm"):
        limb = body.limb(limb_name)
        chain = limb_chain(motion.skeleton, limb, motion)
        targets = smooth_targets(motion, points, limb)
        source_swivel = swivel_angle(motion, chain)
        free = solve_limb(motion, chain, targets)
        # Limits that hold a swivel 0.3 rad off the source's but not the wish 0.8 rad off: the wish is cut.
        shifted = solve_limb(motion, chain, targets, swivel=source_swivel + 0.3).motion
        limits = JointLimits.from_motions(shifted, margin=2.0)
        cut = solve_limb(motion, chain, targets, limits=limits, swivel=source_swivel + 0.8)
        assert not cut.limits_violated.any()
        assert (np.abs(wrapped(cut.swivel - source_swivel - 0.8)) > 1e-6).mean() > 0.5, "the limits must cut the wish"
        assert (
            outside(
                euler(cut.motion.rotations[:, limb.upper], motion.skeleton.rotation_order(limb.upper)),
                limits.lower[limb.upper],
                limits.upper[limb.upper],
            ).max()
            <= 1e-7
        )
        source_phi_step = np.abs(wrapped(np.diff(source_swivel))).max()
        for result in (free, cut):
            assert np.abs(wrapped(np.diff(result.swivel))).max() <= 2.0 * source_phi_step + 0.05, limb_name
            for joint in chain.joints:
                source_step = largest_step(motion.rotations[:, joint])
                assert largest_step(result.motion.rotations[:, joint]) <= 2.0 * source_step + 0.05, (limb_name, joint)


def brute_force_feasible(motion, chain, targets, goals, limits, frames, samples=720):
    """For each frame, whether any of ``samples`` swivels meets the limits of hip and end (solved unlimited)."""
    count = len(frames)
    repeated = motion[np.repeat(frames, samples)]
    phi = np.tile(np.arange(samples) * 2 * np.pi / samples, count)
    result = solve_limb(
        repeated,
        chain,
        np.repeat(targets[frames], samples, axis=0),
        np.repeat(goals[frames], samples, axis=0),
        swivel=phi,
    )
    sk = motion.skeleton
    excess = np.zeros(len(phi))
    for joint in (chain.upper, chain.end_joint):
        excess += outside(
            euler(result.motion.rotations[:, joint], sk.rotation_order(joint)), limits.lower[joint], limits.upper[joint]
        ).sum(-1)
    return (excess.reshape(count, samples) <= 1e-9).any(axis=1)


@pytest.mark.parametrize(
    ("name", "margin"), [("games105__walk60.bvh", 5.0), ("mixamo-beta__jump.bvh", 3.0), ("iclone-cmu__002_01.bvh", 5.0)]
)
def test_limits_are_respected_exactly_whenever_a_swivel_is_feasible(name, margin):
    motion = load(name)
    sk = motion.skeleton
    body = find_body_map(sk)
    rot, points = world(motion)
    limits = JointLimits.from_motions(motion, margin=margin)
    for limb_name in ("right_leg", "left_arm"):
        limb = body.limb(limb_name)
        chain = limb_chain(sk, limb, motion)
        targets = smooth_targets(motion, points, limb, amplitude=0.04)
        goals = rot[:, chain.end_joint]
        result = solve_limb(motion, chain, targets, goals, limits=limits)
        free = solve_limb(motion, chain, targets, goals)
        ok = ~result.limits_violated
        assert ok.mean() > 0.3
        active = np.zeros(motion.num_frames)
        for joint in (chain.upper, chain.end_joint):
            angles = euler(result.motion.rotations[:, joint], sk.rotation_order(joint))
            assert outside(angles[ok], limits.lower[joint], limits.upper[joint]).max() <= 1e-7, (limb_name, joint)
            # How near each frame's angles come to a bound: a cut swivel sits exactly on one (exact intervals).
            near = np.min(
                np.abs(
                    wrapped(
                        np.radians(angles[..., None] - np.stack((limits.lower[joint], limits.upper[joint]), axis=-1))
                    )
                ),
                axis=-1,
            )
            active = np.maximum(active, (near <= 1e-9).any(axis=-1))
        moved = ok & (np.abs(wrapped(result.swivel - free.swivel)) > 1e-9)
        assert moved.any() and active[moved].all()
        # The positions are still met exactly whatever the limits do.
        _, new_points = world(result.motion)
        reached = ~result.unreachable
        assert (
            np.abs(new_points[reached, limb.end] - targets[reached]).max()
            <= 1e-9 * sum(segment_lengths(points, limb)).max()
        )
        # Frames reported infeasible have no feasible swivel; a sample of feasible frames has one.
        sample = np.concatenate((np.flatnonzero(result.limits_violated)[:12], np.flatnonzero(ok)[:4]))
        feasible = brute_force_feasible(motion, chain, targets, goals, limits, sample)
        assert not feasible[: min(12, result.limits_violated.sum())].any()
        assert feasible[-min(4, ok.sum()) :].all()


def test_first_frame_takes_the_feasible_swivel_nearest_the_wish():
    motion = load("games105__walk60.bvh")[:40]
    body = find_body_map(motion.skeleton)
    rot, points = world(motion)
    limb = body.left_leg
    chain = limb_chain(motion.skeleton, limb, motion)
    limits = JointLimits.from_motions(motion, margin=3.0)
    wish = swivel_angle(motion, chain) + 1.0
    result = solve_limb(motion, chain, points[:, limb.end], rot[:, limb.end], limits=limits, swivel=wish)
    samples = 3600
    phi = np.arange(samples) * 2 * np.pi / samples
    single = motion[np.zeros(samples, dtype=int)]
    sweep = solve_limb(
        single, chain, np.repeat(points[:1, limb.end], samples, 0), np.repeat(rot[:1, limb.end], samples, 0), swivel=phi
    )
    sk = motion.skeleton
    excess = sum(
        outside(euler(sweep.motion.rotations[:, j], sk.rotation_order(j)), limits.lower[j], limits.upper[j]).sum(-1)
        for j in (chain.upper, chain.end_joint)
    )
    feasible = phi[excess <= 1e-9]
    assert len(feasible) and not result.limits_violated[0]
    nearest = feasible[np.argmin(np.abs(wrapped(feasible - wish[0])))]
    assert abs(wrapped(result.swivel[0] - nearest)) <= 2 * np.pi / samples


def test_separate_runs_of_frames_are_solved_independently():
    """Two runs of frames solved in one call give what each gives alone: continuity does not cross the gap.

    Only the hip's middle angle is limited (to the data's range), which leaves two feasible swivel intervals;
    the first run wishes the opposite swivel, so it ends in the other interval from the second run's wish."""
    motion = load("games105__walk60.bvh")
    body = find_body_map(motion.skeleton)
    _, points = world(motion)
    limb = body.left_leg
    chain = limb_chain(motion.skeleton, limb, motion)
    data = JointLimits.from_motions(motion, margin=3.0)
    lower, upper = np.full(data.lower.shape, -np.inf), np.full(data.upper.shape, np.inf)
    lower[limb.upper, 1], upper[limb.upper, 1] = data.lower[limb.upper, 1], data.upper[limb.upper, 1]
    limits = JointLimits(lower, upper)
    targets = smooth_targets(motion, points, limb, amplitude=0.04)
    first, second = np.arange(10, 60), np.arange(100, 150)
    wish = swivel_angle(motion, chain)
    wish[first] += np.pi
    both = solve_limb(motion, chain, targets, frames=np.concatenate((first, second)), limits=limits, swivel=wish)
    alone = solve_limb(motion, chain, targets, frames=second, limits=limits, swivel=wish)
    assert not both.limits_violated.any()
    assert abs(wrapped(both.swivel[first[-1]] - wish[second[0]])) > 0.5, "the runs must end and start apart"
    assert np.abs(wrapped(both.swivel[second] - alone.swivel[second])).max() <= 1e-12
    assert rotation_angle(both.motion.rotations[second], alone.motion.rotations[second]).max() <= 1e-9


def test_hinge_axis_is_the_bend_normal_of_a_true_hinge():
    """CMU knees and elbows bend about one axis of their parent's frame: the estimate is that axis."""
    motion = load("cmu-cgspeed__walk.bvh")
    sk = motion.skeleton
    rot, points = world(motion)
    for limb in find_body_map(sk).legs:
        chain = limb_chain(sk, limb)
        axis = hinge_axis(motion, chain)
        parent = Rotation.from_quat(rot[:, sk.parents[limb.middle]], scalar_first=True).inv()
        normal = np.cross(
            parent.apply(points[:, limb.middle] - points[:, limb.upper]),
            parent.apply(points[:, limb.end] - points[:, limb.middle]),
        )
        bent = np.linalg.norm(normal, axis=1) > 0.3 * np.linalg.norm(normal, axis=1).max()
        normal = normal[bent] / np.linalg.norm(normal[bent], axis=1, keepdims=True)
        assert np.abs(normal @ axis - 1.0).max() <= 1e-6


def test_frames_mask_solves_only_those_frames():
    motion = load("games105__walk60.bvh")
    limb = find_body_map(motion.skeleton).left_leg
    chain = limb_chain(motion.skeleton, limb)
    _, points = world(motion)
    targets = targets_within_reach(points, limb, np.random.default_rng(1))
    targets[::2] = np.nan  # frames not solved may hold anything
    mask = np.zeros(motion.num_frames, dtype=bool)
    mask[1::2] = True
    for frames in (mask, np.flatnonzero(mask)[::-1]):
        result = solve_limb(motion, chain, targets, frames=frames)
        assert np.array_equal(result.motion.rotations[::2], motion.rotations[::2])
        _, new_points = world(result.motion)
        assert np.abs(new_points[1::2, limb.end] - targets[1::2]).max() <= 1e-9 * 2
        assert np.array_equal(result.swivel[::2], swivel_angle(motion, chain)[::2])
        assert not result.unreachable[::2].any()


def test_an_empty_frames_mask_changes_nothing():
    motion = load("games105__walk60.bvh")
    limb = find_body_map(motion.skeleton).left_leg
    chain = limb_chain(motion.skeleton, limb)
    targets = np.full((motion.num_frames, 3), np.nan)  # never read: no frame is solved
    result = solve_limb(motion, chain, targets, frames=np.zeros(motion.num_frames, dtype=bool))
    assert np.array_equal(result.motion.rotations, motion.rotations)
    assert not result.unreachable.any() and not result.limits_violated.any()


# --- degenerate cases --------------------------------------------------------------------------------------


def test_targets_beyond_reach_are_pulled_back_softly():
    motion = load("games105__walk60.bvh")
    limb = find_body_map(motion.skeleton).left_leg
    chain = limb_chain(motion.skeleton, limb, motion)
    # One pose held still while the target sweeps outwards from 95 % to 150 % of the full length, then far beyond.
    still = motion[np.full(400, 30)]
    _, points = world(still)
    full = sum(segment_lengths(points, limb))[0]
    direction = points[0, limb.end] - points[0, limb.upper]
    direction /= np.linalg.norm(direction)
    stretch = np.linspace(0.95, 1.5, len(still))
    stretch[-5:] = [3.0, 10.0, 1e3, 1e6, 1e12]
    targets = points[:, limb.upper] + stretch[:, None] * full * direction
    result = solve_limb(still, chain, targets)
    _, new_points = world(result.motion)
    assert np.isfinite(new_points).all()
    reach = np.linalg.norm(new_points[:, limb.end] - points[:, limb.upper], axis=-1) / full
    assert (reach < 1.0).all() and result.unreachable[stretch >= 1.0].all()
    exact = ~result.unreachable
    assert exact[0] and np.abs(reach[exact] - stretch[exact]).max() <= 1e-9
    # The end stays on the hip → target ray, and its distance grows monotonically with the target's.
    ray = np.cross(new_points[:, limb.end] - points[:, limb.upper], direction)
    assert np.linalg.norm(ray, axis=-1).max() <= 1e-9 * full
    assert np.all(np.diff(reach) >= -1e-12)

    # Soft: the knee straightens in smaller and smaller steps once in the soft zone; a hard stop makes its last
    # steps the largest (the pop), several times larger than the soft zone's largest.
    def knee_steps(motion):
        return rotation_angle(motion.rotations[:-1, limb.middle], motion.rotations[1:, limb.middle])

    soft_steps = knee_steps(result.motion)
    entry = np.flatnonzero(result.unreachable)[0]
    assert soft_steps[entry:].max() <= soft_steps[entry - 1] * 1.01
    assert np.all(np.diff(soft_steps[entry:-5]) <= 1e-12)
    hard = solve_limb(still, chain, targets, softness=0.0)
    hard_reach = np.linalg.norm(world(hard.motion)[1][:, limb.end] - points[:, limb.upper], axis=-1) / full
    assert np.abs(hard_reach[~hard.unreachable] - stretch[~hard.unreachable]).max() <= 1e-9
    # The knee's deceleration (change of its step) stays well below the hard stop's.
    assert np.abs(np.diff(soft_steps[:-5])).max() * 2.0 <= np.abs(np.diff(knee_steps(hard.motion)[:-5])).max()


@pytest.mark.parametrize("offset", [0.0, 1e-12, 1e-6, 0.05, 0.3])
def test_targets_at_or_near_the_hip(offset):
    """Targets inside the folded limb's reach are pushed out to it (flagged); others are met. Never NaN."""
    motion = load("games105__walk60.bvh")[:30]
    limb = find_body_map(motion.skeleton).right_leg
    chain = limb_chain(motion.skeleton, limb, motion)
    _, points = world(motion)
    full = sum(segment_lengths(points, limb))
    targets = points[:, limb.upper] + offset * full[:, None] * np.array([0.0, -1.0, 0.0])
    result = solve_limb(motion, chain, targets)
    _, new_points = world(result.motion)
    assert np.isfinite(new_points).all() and np.isfinite(result.motion.rotations).all()
    assert np.isfinite(result.swivel).all()
    assert np.array_equal(result.motion.translations, motion.translations)
    distance = np.linalg.norm(new_points[:, limb.end] - points[:, limb.upper], axis=-1)
    met = np.linalg.norm(new_points[:, limb.end] - targets, axis=-1) <= 1e-9 * full
    assert np.array_equal(met, ~result.unreachable)
    assert (distance[result.unreachable] > offset * full[result.unreachable]).all()
    if offset < 1e-3:
        assert result.unreachable.all()
    if offset == 0.3:
        assert not result.unreachable.any()


def test_target_opposite_the_reference_axis():
    """The one direction where the swivel reference falls back to another axis: still exact, never NaN."""
    motion = load("games105__walk60.bvh")[:20]
    sk = motion.skeleton
    limb = find_body_map(sk).left_arm
    chain = limb_chain(sk, limb, motion)
    reference_axis, reference = swivel_reference(motion, chain)
    rot, points = world(motion)
    parent = Rotation.from_quat(rot[:, sk.parents[limb.upper]], scalar_first=True)
    full = sum(segment_lengths(points, limb))
    for direction in (-reference_axis, reference_axis, reference):
        targets = points[:, limb.upper] + parent.apply(np.tile(direction, (len(points), 1))) * 0.7 * full[:, None]
        result = solve_limb(motion, chain, targets)
        _, new_points = world(result.motion)
        assert np.isfinite(result.swivel).all()
        assert np.abs(new_points[:, limb.end] - targets).max() <= 1e-9 * full.max()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_names_the_frame(bad):
    motion = load("games105__walk60.bvh")[:20]
    limb = find_body_map(motion.skeleton).left_leg
    chain = limb_chain(motion.skeleton, limb)
    rot, points = world(motion)
    targets = points[:, limb.end].copy()
    targets[7, 1] = bad
    with pytest.raises(ValueError, match="targets: frame 7"):
        solve_limb(motion, chain, targets)
    goals = rot[:, limb.end].copy()
    goals[4, 0] = bad
    with pytest.raises(ValueError, match="orientations: frame 4"):
        solve_limb(motion, chain, points[:, limb.end], goals)
    swivel = np.zeros(20)
    swivel[11] = bad
    with pytest.raises(ValueError, match="swivel: frame 11"):
        solve_limb(motion, chain, points[:, limb.end], swivel=swivel)


def test_orientations_as_matrices():
    motion = load("games105__walk60.bvh")
    limb = find_body_map(motion.skeleton).right_leg
    chain = limb_chain(motion.skeleton, limb, motion)
    rot, points = world(motion)
    targets = targets_within_reach(points, limb, np.random.default_rng(8))
    turn = Rotation.from_rotvec(np.random.default_rng(9).normal(scale=0.3, size=(motion.num_frames, 3)))
    goals = turn * Rotation.from_quat(rot[:, limb.end], scalar_first=True)
    by_matrix = solve_limb(motion, chain, targets, goals.as_matrix())
    by_quaternion = solve_limb(motion, chain, targets, goals.as_quat(scalar_first=True))
    assert rotation_angle(by_matrix.motion.rotations, by_quaternion.motion.rotations).max() <= 1e-9
    new_rot, _ = world(by_matrix.motion)
    assert rotation_angle(new_rot[:, limb.end], goals.as_quat(scalar_first=True)).max() <= 1e-9
    squashed = goals.as_matrix()
    squashed[5] *= 0.5
    with pytest.raises(ValueError, match="orientations: frame 5 is not a rotation matrix"):
        solve_limb(motion, chain, targets, squashed)


def test_bad_input_is_rejected_clearly():
    motion = load("games105__walk60.bvh")[:20]
    sk = motion.skeleton
    limb = find_body_map(sk).left_leg
    chain = limb_chain(sk, limb)
    _, points = world(motion)
    with pytest.raises(ValueError, match=r"targets must be shaped \(20, 3\)"):
        solve_limb(motion, chain, points[:10, limb.end])
    with pytest.raises(ValueError, match="zero quaternion"):
        solve_limb(motion, chain, points[:, limb.end], np.zeros((20, 4)))
    with pytest.raises(ValueError, match="index 25 out of range"):
        solve_limb(motion, chain, points[:, limb.end], frames=[3, 25])
    for margin, softness in ((0.0, 0.01), (0.1, -0.1), (0.3, 0.3)):
        with pytest.raises(ValueError, match="reach_margin"):
            solve_limb(motion, chain, points[:, limb.end], reach_margin=margin, softness=softness)
    with pytest.raises(ValueError, match="not below"):
        limb_chain(sk, (limb.middle, limb.upper, limb.end))
    other = load("cmu-cgspeed__walk.bvh")
    with pytest.raises(ValueError, match="skeleton"):
        solve_limb(other, chain, np.zeros((other.num_frames, 3)))


def test_end_site_end_solves_positions_and_refuses_orientations():
    """A limb whose end is an End Site (the toe tip here): positions solve exactly; orientations cannot."""
    motion = load("cmu-cgspeed__walk.bvh")
    sk = motion.skeleton
    leg = find_body_map(sk).left_leg
    toe_site = sk.num_joints + int(np.flatnonzero(sk.end_site_parents == sk.index("LeftToeBase"))[0])
    chain = limb_chain(sk, (leg.upper, leg.middle, toe_site))
    assert chain.end_joint is None and chain.middle_to_end == (sk.index("LeftFoot"), sk.index("LeftToeBase"))
    rot, points = world(motion)
    limb = Limb(leg.upper, leg.middle, toe_site)
    targets = targets_within_reach(points, limb, np.random.default_rng(5))
    result = solve_limb(motion, chain, targets)
    _, new_points = world(result.motion)
    assert not result.unreachable.any()
    assert np.abs(new_points[:, toe_site] - targets).max() <= 1e-9 * sum(segment_lengths(points, limb)).max()
    with pytest.raises(ValueError, match="End Site"):
        solve_limb(motion, chain, targets, rot[:, leg.end])


def test_straight_limbs_get_a_hinge_perpendicular_to_the_thigh():
    """A clip in which the limbs never bend (a rest pose): the hinge falls back to an axis across the thigh."""
    motion = load("odd/rgbd__makehuman.bvh")
    sk = motion.skeleton
    _, points = world(motion)
    for limb in find_body_map(sk).legs:
        chain = limb_chain(sk, limb, motion)
        assert len(chain.upper_to_middle) == 1 and len(chain.middle_to_end) == 1  # upperleg02, lowerleg02
        rot, _ = world(motion)
        parent = Rotation.from_quat(rot[:, sk.parents[limb.middle]], scalar_first=True).inv()
        thigh = parent.apply(points[:, limb.middle] - points[:, limb.upper])[0]
        assert abs(np.dot(chain.hinge_axis, thigh)) <= 1e-9 * np.linalg.norm(thigh)


# --- joint limits ------------------------------------------------------------------------------------------


def test_limits_from_data_cover_the_data_and_files_override_them(tmp_path):
    motion = load("mixamo-beta__idle.bvh")
    sk = motion.skeleton
    limits = JointLimits.from_motions(motion, margin=0.0)
    assert limits.violation(motion).max() <= 1e-9
    for j in range(sk.num_joints):
        order = sk.rotation_order(j)
        if len(order) == 3:
            assert outside(euler(motion.rotations[:, j], order), limits.lower[j], limits.upper[j]).max() <= 1e-9
    widened = JointLimits.from_motions(motion, margin=10.0)
    finite = np.isfinite(limits.lower) & np.isfinite(widened.lower)
    assert np.allclose((widened.upper - widened.lower)[finite], (limits.upper - limits.lower)[finite] + 20.0)
    path = tmp_path / "limits.json"
    widened.write(path, sk)
    again = JointLimits.read(path, sk)
    assert np.allclose(again.lower, widened.lower, equal_nan=True) and np.allclose(again.upper, widened.upper)
    hip = "Beta:LeftUpLeg"
    order = sk.rotation_order(sk.index(hip))
    path.write_text(json.dumps({"joints": {hip: {order[0]: [-5, 5], order[1]: None}}}))
    overridden = JointLimits.read(path, sk, base=widened)
    j = sk.index(hip)
    assert list(overridden.lower[j, :2]) == [-5.0, -np.inf] and overridden.lower[j, 2] == widened.lower[j, 2]
    others = np.arange(sk.num_joints) != j
    assert np.array_equal(overridden.lower[others], widened.lower[others])


def test_limits_across_180_degrees_take_the_short_arc():
    names = ("root", "joint")
    skeleton = Skeleton(names, [-1, 0], np.zeros((2, 3)), (("Zrotation", "Xrotation", "Yrotation"),) * 2)
    angles = np.stack((np.linspace(170.0, 190.0, 21), np.zeros(21), np.zeros(21)), axis=1)
    rotation = Rotation.from_euler("ZXY", angles, degrees=True).as_quat(scalar_first=True)
    motion = Motion(skeleton, np.stack((rotation, rotation), axis=1), np.zeros((21, 2, 3)), 30.0)
    limits = JointLimits.from_motions(motion, margin=1.0)
    assert np.isclose(limits.upper[1, 0] - limits.lower[1, 0], 22.0)
    inside = Rotation.from_euler("ZXY", [[-175.0, 0.0, 0.0]], degrees=True).as_quat(scalar_first=True)
    out = Rotation.from_euler("ZXY", [[160.0, 0.0, 0.0]], degrees=True).as_quat(scalar_first=True)
    probe = Motion(skeleton, np.stack((np.concatenate((inside, out)),) * 2, axis=1), np.zeros((2, 2, 3)), 30.0)
    assert np.allclose(limits.violation(probe)[:, 1, 0], [0.0, 9.0])


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
def test_limit_violation_matches_scipy_euler_angles(order):
    channels = tuple(f"{a}rotation" for a in order)
    skeleton = Skeleton(("root",), [-1], np.zeros((1, 3)), (channels,))
    rotations = Rotation.random(500, random_state=7).as_quat(scalar_first=True)[:, None]
    motion = Motion(skeleton, rotations, np.zeros((500, 1, 3)), 30.0)
    lower = np.array([[-100.0, -40.0, 150.0]])
    upper = np.array([[30.0, 50.0, 250.0]])
    expected = outside(euler(rotations[:, 0], order), lower[0], upper[0])
    assert np.allclose(JointLimits(lower, upper).violation(motion)[:, 0], expected, atol=1e-9)


def test_limits_must_be_ranges():
    for lower, upper, message in [
        ([[0.0, 0.0, 5.0]], [[1.0, 1.0, 4.0]], "no higher"),
        ([[-np.inf, 0.0, 0.0]], [[30.0, 1.0, 1.0]], "both sides"),
        ([[np.nan, 0.0, 0.0]], [[1.0, 1.0, 1.0]], "a number"),
    ]:
        with pytest.raises(ValueError, match=message):
            JointLimits(np.array(lower), np.array(upper))
    wide = JointLimits(np.array([[-200.0, 0.0, 0.0]]), np.array([[200.0, 1.0, 1.0]]))
    assert not np.isfinite(wide.lower[0, 0]) and np.isfinite(wide.lower[0, 1])


def test_limits_file_errors_name_the_problem(tmp_path):
    sk = load("games105__walk60.bvh").skeleton
    path = tmp_path / "limits.json"
    for content, message in [
        ("{", "line 1: not valid JSON"),
        (json.dumps({"joints": {"nobody": {"X": [0, 1]}}}), "no joint named 'nobody'"),
        (json.dumps({"joints": {"lHip": {"W": [0, 1]}}}), "axis 'W'"),
        (json.dumps({"joints": {"lHip": {"X": [5, 1]}}}), "lowest, highest"),
        (json.dumps({"joints": {"lHip": {"X": "wide"}}}), "lowest, highest"),
        (json.dumps([1, 2]), "'joints'"),
    ]:
        path.write_text(content)
        with pytest.raises(ValueError, match=message) as caught:
            JointLimits.read(path, sk)
        assert str(path) in str(caught.value)


def test_limit_files_round_trip_as_plain_ranges(tmp_path):
    path = tmp_path / "limits.json"
    ranges = {"lHip": {"Z": (-30.0, 45.5), "X": None}, "rKnee": {"y": (0, 150)}}
    write_limit_ranges(path, ranges)
    assert read_limit_ranges(path) == {"lHip": {"Z": (-30.0, 45.5), "X": None}, "rKnee": {"y": (0.0, 150.0)}}
    path.write_text(json.dumps({"joints": {"lHip": [0, 1]}}))
    with pytest.raises(LimitFileError, match="limits.json, line 1: joint 'lHip': expected an object of axis ranges"):
        read_limit_ranges(path)


def test_a_pose_given_to_the_solver_is_one_limb_solved_before_it():
    """solve_limb given the world pose of a motion whose other leg was solved since gives exactly what it gives
    when it computes the pose itself (the legs share no joint)."""
    walk = read_bvh(bundled_path("cmu-cgspeed__walk"))[:120]
    left, right = (limb_chain(walk.skeleton, name, walk) for name in ("left_leg", "right_leg"))
    pose = WorldPose.of(walk)
    up = Character.of(walk).scene.up
    lowered = pose.points[:, [left.end, right.end]] - 0.01 * Character.of(walk).scene.height * up
    first = solve_limb(walk, left, lowered[:, 0]).motion
    assert not np.array_equal(first.rotations, walk.rotations)
    computed = solve_limb(first, right, lowered[:, 1])
    given = solve_limb(first, right, lowered[:, 1], pose=pose)
    assert np.array_equal(given.motion.rotations, computed.motion.rotations)
    assert np.array_equal(given.swivel, computed.swivel)
    assert np.array_equal(given.reached, computed.reached)

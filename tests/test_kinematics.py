"""Forward kinematics against independent computations: scipy joint by joint, and pinocchio where installed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from segue import read_bvh
from segue.kinematics.forward import (WorldPose, end_site_positions, fk, forward_kinematics, joint_world, point_positions,
                                      world_positions)

from .conftest import corpus_params, shared
from .reference import local_transforms, parse_raw, reference_fk

#: skeletons with different conventions: per-joint Euler orders (Mixamo Beta), 6 channels on every joint
#: (Bandai, Mia, makehuman), a Z-up rig stood up by its root (iClone), metres (GAMES-105), CMU, LaFAN1,
#: Arena, a custom rig with a non-zero root offset, no End Sites (Warrok, sinusoidal), a hand.
FK_FILES = [
    "cmu-cgspeed__01_01.bvh",
    "mixamo-beta__jump.bvh",
    "mixamo-beta__left_turn_90.bvh",
    "bandai__dataset-1_kick_normal_001.bvh",
    "iclone-cmu__002_01.bvh",
    "games105__walk_and_turn_left.bvh",
    "lafan1-skeleton__bvhTools_test2.bvh",
    "arena__louise.bvh",
    "mixamo-mia__sitToStand.bvh",
    "mocapbank__test_mocapbank.bvh",
    "odd/rgbd__makehuman.bvh",
    "odd/anim_utils__custom_skeleton_walk_example.bvh",
    "odd/mixamo-warrok__WarrokRun.bvh",
    "odd/fairmotion__sinusoidal.bvh",
    "odd/mocapnet__lhand.bvh",
]


def load(name: str):
    path = shared(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return path, read_bvh(path)


@pytest.mark.parametrize("name", FK_FILES)
def test_fk_matches_scipy_joint_by_joint(name):
    path, motion = load(name)
    raw = parse_raw(path)
    assert [j.name for j in raw.joints] == list(motion.skeleton.names)
    assert raw.values.shape == (motion.num_frames, motion.skeleton.num_channels)
    ref_rot, ref_pos, ref_sites = reference_fk(raw)
    world_rot, world_pos = fk(motion)
    extent = np.ptp(ref_pos.reshape(-1, 3), axis=0).max()
    assert np.abs(world_pos - ref_pos).max() <= 1e-9 * extent
    for j, reference in enumerate(ref_rot):
        ours = Rotation.from_quat(world_rot[:, j], scalar_first=True)
        assert (ours.inv() * reference).magnitude().max() < 1e-9, motion.skeleton.names[j]
    sites = end_site_positions(motion.skeleton, world_rot, world_pos)
    assert sites.shape == ref_sites.shape
    assert np.all(np.abs(sites - ref_sites) <= 1e-9 * extent)
    assert np.array_equal(world_positions(motion, end_sites=True), np.concatenate((world_pos, sites), axis=1))


def test_fk_broadcasts_over_leading_dimensions():
    _, motion = load("games105__walk60.bvh")
    rotations = motion.rotations[:12].reshape(3, 4, -1, 4)
    translations = motion.translations[:12].reshape(3, 4, -1, 3)
    world_rot, world_pos = forward_kinematics(motion.skeleton, rotations, translations)
    flat_rot, flat_pos = fk(motion[:12])
    assert np.allclose(world_pos.reshape(12, -1, 3), flat_pos)
    assert np.allclose(world_rot.reshape(12, -1, 4), flat_rot)
    # One pose broadcast against many root translations.
    _, many = forward_kinematics(motion.skeleton, motion.rotations[0], motion.translations[:5])
    assert many.shape == (5, motion.skeleton.num_joints, 3)


PINOCCHIO_FILES = ["mixamo-beta__jump.bvh", "bandai__dataset-1_walk_normal_001.bvh", "iclone-cmu__002_01.bvh"]


@pytest.mark.parametrize("name", PINOCCHIO_FILES)
def test_fk_matches_pinocchio(name):
    pin = pytest.importorskip("pinocchio", reason="pinocchio not installed (pip install pin)")
    path, motion = load(name)
    raw = parse_raw(path)
    frames = np.linspace(0, motion.num_frames - 1, 15).astype(int)
    model = pin.Model()
    joint_ids = []
    for j, joint in enumerate(raw.joints):
        parent_id = 0 if joint.parent < 0 else joint_ids[joint.parent]
        moves = any(c.lower().endswith("position") for c in joint.channels) or joint.parent < 0
        if moves:  # translation from the channels (offset in place of the missing ones)
            joint_ids.append(model.addJoint(parent_id, pin.JointModelFreeFlyer(), pin.SE3.Identity(), joint.name))
        else:
            placement = pin.SE3(np.eye(3), joint.offset)
            joint_ids.append(model.addJoint(parent_id, pin.JointModelSpherical(), placement, joint.name))
    data = model.createData()
    local_rot, local_pos = local_transforms(raw)
    world_rot, world_pos = fk(motion)
    for f in frames:
        q = []
        for j, joint in enumerate(raw.joints):
            quat = local_rot[j][f].as_quat()  # (x, y, z, w), pinocchio's order
            if model.joints[joint_ids[j]].nq == 7:
                q.extend([*local_pos[f, j], *quat])
            else:
                q.extend(quat)
        pin.forwardKinematics(model, data, np.array(q))
        scale = np.abs(world_pos).max()
        for j, joint_id in enumerate(joint_ids):
            placement = data.oMi[joint_id]
            assert np.abs(placement.translation - world_pos[f, j]).max() <= 1e-9 * scale
            ours = Rotation.from_quat(world_rot[f, j], scalar_first=True)
            assert (ours.inv() * Rotation.from_matrix(placement.rotation)).magnitude() < 1e-9


@pytest.mark.parametrize("name", ["cmu-cgspeed__01_01", "games105__walk_and_turn_left"])
def test_one_joints_world_transform_is_the_same_as_from_the_whole_skeleton(name):
    from segue.data import bundled_path

    motion = read_bvh(bundled_path(name))[:300]
    world_rot, world_pos = forward_kinematics(motion.skeleton, motion.rotations, motion.translations)
    for joint in range(motion.skeleton.num_joints):
        rotation, position = joint_world(motion.skeleton, motion.rotations, motion.translations, joint)
        assert np.array_equal(rotation, world_rot[:, joint]) and np.array_equal(position, world_pos[:, joint])
    # One pose, and poses sharing one set of translations (broadcast as forward_kinematics does).
    rotation, position = joint_world(motion.skeleton, motion.rotations[7], motion.translations[7], 9)
    assert np.array_equal(rotation, world_rot[7, 9]) and np.array_equal(position, world_pos[7, 9])
    shared_rot, shared_pos = forward_kinematics(motion.skeleton, motion.rotations, motion.translations[0])
    rotation, position = joint_world(motion.skeleton, motion.rotations, motion.translations[0], 9)
    assert np.array_equal(rotation, shared_rot[:, 9]) and np.array_equal(position, shared_pos[:, 9])


@pytest.mark.parametrize("path", corpus_params(humans_only=True))
def test_a_few_points_world_positions_are_those_of_the_whole_skeleton(path):
    """point_positions runs the forward kinematics of the joints above the points only: the same values, bit for
    bit, as the whole skeleton's (what contact detection relies on), on every real clip."""
    from segue.character import Character
    from segue.feet.detection import detect_contacts

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the odd files' own warnings (a frame count that is off)
        motion = read_bvh(path)[:400]
    skeleton = motion.skeleton
    pose = WorldPose.of(motion)
    every = range(skeleton.num_joints + skeleton.num_end_sites)
    assert np.array_equal(point_positions(skeleton, motion.rotations, motion.translations, every), pose.points)
    character = Character.of(motion)
    feet = character.contact_points
    assert np.array_equal(point_positions(skeleton, motion.rotations, motion.translations, feet), pose.points[:, feet])
    assert np.array_equal(point_positions(skeleton, motion.rotations[-1], motion.translations[-1], feet[::-1]),
                          pose.points[-1, feet[::-1]])
    assert np.array_equal(detect_contacts(motion, character=character).array,
                          detect_contacts(motion, character=character, pose=pose).array)


def test_point_positions_rejects_a_point_the_skeleton_does_not_have():
    from segue.data import bundled_path

    motion = read_bvh(bundled_path("games105__walk60"))
    count = motion.skeleton.num_joints + motion.skeleton.num_end_sites
    with pytest.raises(ValueError, match=f"points must be in 0..{count - 1}, got \\[{count}\\]"):
        point_positions(motion.skeleton, motion.rotations, motion.translations, [count])


@pytest.mark.parametrize("path", corpus_params())
def test_joint_depths_count_the_ancestors(path):
    """Each joint's depth is the number of steps up its parent chain to a root, on every real skeleton."""
    from segue.model.skeleton import joint_depths

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a truncated file's BVHWarning is not this test's
        skeleton = read_bvh(path).skeleton
    expected = []
    for joint in range(skeleton.num_joints):
        steps, parent = 0, skeleton.parents[joint]
        while parent >= 0:
            steps, parent = steps + 1, skeleton.parents[parent]
        expected.append(steps)
    assert joint_depths(skeleton.parents).tolist() == expected

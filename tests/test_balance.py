"""Support polygons, balance poses, key frames, window balancing and the ZMP."""

from __future__ import annotations

import importlib
import json
import warnings
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.path import Path as PolygonPath

from segue import read_bvh
from segue.balance.acceptance import quasi_static
from segue.balance.displacement import rotation_offsets
from segue.balance.feet import restore_support_feet
from segue.balance.keys import select_key_frames
from segue.balance.pose import _pose_problem, _PoseObjective, balance_model, balance_pose
from segue.balance.report import BalanceWarning
from segue.balance.settings import BalanceSettings, BalanceWeights, PoseSettings, SolverSettings
from segue.balance.support import (
    SupportPoint,
    convex_polygons,
    read_support_points,
    signed_distance,
    support_polygons,
    user_support_points,
)
from segue.balance.window import balance_window
from segue.balance.zmp import pose_zmp, zmp
from segue.character.character import Character
from segue.character.scene import infer_scene
from segue.character.settings import SoleSettings
from segue.data import bundled_path
from segue.feet.detection import detect_contacts, sole_contacts
from segue.kinematics.com import motion_com
from segue.kinematics.dofs import euler_angles
from segue.kinematics.forward import WorldPose, fk, world_positions
from segue.model.contacts import Contacts
from segue.model.motion import Motion
from segue.model.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate

from .conftest import shared


def idle():
    return read_bvh(bundled_path("games105__idle"))


def left_foot_only(frames: int) -> np.ndarray:
    contacts = np.zeros((frames, 4), dtype=bool)
    contacts[:, :2] = True
    return contacts


def tilt_upper_body(motion: Motion, model, frame: int, degrees: float) -> Motion:
    """Turn every spine joint forward by ``degrees`` about the world's lateral axis at ``frame``."""
    lateral = np.cross(model.scene.up, model.scene.forward)
    rotations = motion.rotations.copy()
    for joint in model.body_map.spine:
        world_rot = fk(motion.with_arrays(rotations=rotations)[frame])[0][0]
        axis = quat_rotate(quat_conj(world_rot[motion.skeleton.parents[joint]]), lateral)
        rotations[frame, joint] = quat_mul(quat_from_axis_angle(axis, np.radians(degrees)), rotations[frame, joint])
    return motion.with_arrays(rotations=rotations)


def tilted_idle(frame: int = 100):
    """GAMES-105 idle with the upper body turned 30 degrees forward at ``frame``, standing on the left foot:
    the balance model, the motion, the contacts, that frame's support polygon and the frame."""
    motion = idle()
    model = balance_model(motion)
    tilted = tilt_upper_body(motion, model, frame, 30.0)
    contacts = left_foot_only(motion.num_frames)
    return model, tilted, contacts, support_polygons(tilted, contacts, model.body_map, model.scene).polygon(frame), frame


def com_distance(motion, model, polygons, frame):
    com = model.scene.ground(motion_com(motion[frame], model.body))
    return signed_distance(polygons[frame : frame + 1], com)[0][0] / model.scene.height


# --- polygons -----------------------------------------------------------------------------------------------


def brute_signed_distance(polygon: np.ndarray, point: np.ndarray) -> float:
    """Distance to the nearest edge, negative inside (matplotlib's point-in-polygon test)."""
    best = np.inf
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        edge = b - a
        t = 0.0 if not edge.any() else min(max(np.dot(point - a, edge) / np.dot(edge, edge), 0.0), 1.0)
        best = min(best, float(np.linalg.norm(point - (a + t * edge))))
    inside = len(polygon) >= 3 and PolygonPath(polygon).contains_point(point)
    return -best if inside else best


def test_convex_polygons_hold_their_points_counter_clockwise():
    rng = np.random.default_rng(0)
    points = rng.normal(size=(40, 9, 2))
    active = rng.random((40, 9)) < 0.7
    active[0] = False
    active[1, :] = [True] + [False] * 8
    points[2] = np.linspace([0, 0], [3, 1], 9)  # collinear
    active[2] = True
    polygons = convex_polygons(points, active)
    assert polygons.counts[0] == 0 and polygons.counts[1] == 1 and polygons.counts[2] == 2
    assert np.allclose(np.sort(polygons.polygon(2), axis=0), [[0, 0], [3, 1]])
    for frame in np.flatnonzero(polygons.counts >= 3):
        polygon = polygons.polygon(frame)
        x, y = polygon.T
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
        assert all(any(np.allclose(v, p) for p in points[frame, active[frame]]) for v in polygon)
    distance, _ = signed_distance(polygons, points[:, 0])
    assert np.isnan(distance[0])
    for frame in np.flatnonzero(polygons.counts >= 1):
        frame_points = points[frame, active[frame]]
        assert np.all(signed_distance(polygons[[frame] * len(frame_points)], frame_points)[0] <= 1e-12)


def test_signed_distance_against_brute_force_and_finite_differences():
    rng = np.random.default_rng(1)
    frames = 300
    points = rng.normal(size=(frames, 6, 2))
    counts = rng.integers(1, 7, size=frames)
    active = np.arange(6)[None, :] < counts[:, None]
    polygons = convex_polygons(points, active)
    queries = rng.normal(scale=1.5, size=(frames, 2))
    distance, gradient = signed_distance(polygons, queries)
    expected = np.array([brute_signed_distance(polygons.polygon(f), queries[f]) for f in range(frames)])
    assert np.allclose(distance, expected, atol=1e-12)
    assert np.allclose(np.linalg.norm(gradient, axis=1), 1.0)
    step = 1e-6
    numeric = np.stack(
        [(signed_distance(polygons, queries + step * e)[0] - signed_distance(polygons, queries - step * e)[0]) / (2 * step)
         for e in np.eye(2)],
        axis=1,
    )
    # Away from the medial axis (where the nearest edge changes) the gradient is that of the distance.
    smooth = np.abs(np.linalg.norm(numeric, axis=1) - 1.0) < 1e-4
    assert smooth.mean() > 0.9
    assert np.allclose(numeric[smooth], gradient[smooth], atol=1e-5)


def test_sole_polygons_of_a_standing_frame():
    motion = idle()[100:101]
    model = balance_model(motion)
    scene, body = model.scene, model.body_map
    both = support_polygons(motion, np.ones((1, 4), dtype=bool), body, scene)
    points = world_positions(motion, end_sites=True)[0]
    for point in (body.left_leg.end, body.left_leg.tip, body.right_leg.end, body.right_leg.tip):
        assert signed_distance(both, scene.ground(points[point])[None])[0][0] < 0
    heel_only = support_polygons(motion, np.array([[True, False, False, False]]), body, scene)
    assert heel_only.counts[0] == 4  # the heel pad: back and front corners
    sole = SoleSettings()
    sides = np.sort(np.linalg.norm(heel_only.polygon(0) - np.roll(heel_only.polygon(0), 1, axis=0), axis=1))
    expected = np.sort([sole.heel_width * sole.width * scene.height] * 2
                       + [sole.heel_back * sole.foot_length * scene.height] * 2)
    assert np.allclose(sides, expected, rtol=0.05)
    one_foot = support_polygons(motion, left_foot_only(1), body, scene)
    ankle_to_toe = np.linalg.norm(scene.ground(points[body.left_leg.tip] - points[body.left_leg.end]))
    extent = np.ptp(one_foot.polygon(0), axis=0).max()
    assert ankle_to_toe < extent < 0.2 * scene.height


def test_user_support_points_from_a_file(tmp_path):
    motion = idle()[:50]
    path = tmp_path / "support.json"
    path.write_text(json.dumps({"points": [{"position": [0.5, 0.0, 0.3], "frames": [[10, 20]]}, {"joint": "lWrist"}]}))
    points = read_support_points(path)
    assert points == [SupportPoint((0.5, 0.0, 0.3), None, ((10, 20),)), SupportPoint(None, "lWrist", ())]
    positions, active = user_support_points(motion.skeleton, WorldPose.of(motion), points)
    assert active[:, 0].sum() == 10 and active[:, 1].all()
    assert np.allclose(positions[:, 1], world_positions(motion)[:, motion.skeleton.index("lWrist")])
    polygons = support_polygons(motion, np.zeros((50, 4), dtype=bool), support_points=points)
    assert polygons.counts[5] == 1 and polygons.counts[15] == 2
    path.write_text(json.dumps({"points": [{"position": [1, 2]}]}))
    with pytest.raises(ValueError, match=r"support.json, line 1: support point 0: position must be 3 finite numbers"):
        read_support_points(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="support.json"):
        read_support_points(path)
    with pytest.raises(ValueError, match="outside the clip"):
        user_support_points(motion.skeleton, WorldPose.of(motion), [SupportPoint((0, 0, 0), None, ((40, 80),))])


# --- key frames ---------------------------------------------------------------------------------------------


def test_key_frames_are_the_local_maxima_near_or_outside_the_edge():
    frames = np.arange(100)
    distance = -0.05 + 0.04 * np.sin(frames / 100 * 6 * np.pi)  # maxima at 8, 42, 75 (-0.01)
    distance[60:70] = np.nan  # flight
    distance[[30, 31]] = [0.02, 0.03]  # a sharp excursion
    keys = select_key_frames(distance, 0, 99, margin=0.02, max_keys=10)
    assert set(keys.tolist()) == {8, 31, 42, 75}
    assert select_key_frames(distance, 0, 99, margin=0.02, max_keys=2).tolist() == [31, 75]  # the two largest
    # A long stretch outside gets keys at most max_gap apart; none in flight or at the window's ends.
    plateau = np.full(100, 0.01)
    plateau[60:70] = np.nan
    keys = select_key_frames(plateau, 12, 88, max_gap=10, max_keys=50)
    assert keys.min() >= 12 and keys.max() <= 88 and not np.any((keys >= 60) & (keys < 70))
    covered = np.array([f for f in range(12, 89) if not 60 <= f < 70])
    assert np.min(np.abs(covered[:, None] - keys[None, :]), axis=1).max() <= 10


# --- balance poses ------------------------------------------------------------------------------------------


STANDING = [("bundled:games105__idle", 100), ("bandai__dataset-1_bow_normal_001.bvh", 0)]


def load(name):
    return read_bvh(bundled_path(name.split(":")[1]) if name.startswith("bundled:") else shared(name))


@pytest.mark.parametrize("clip,frame", STANDING)
def test_an_unbalanced_real_pose_is_balanced_close_to_itself(clip, frame):
    motion = load(clip)
    model = balance_model(motion)
    tilted = tilt_upper_body(motion, model, frame, 30.0)
    contacts = left_foot_only(motion.num_frames)
    polygons = support_polygons(tilted, contacts, model.body_map, model.scene)
    assert com_distance(tilted, model, polygons, frame) > 0.005  # the COM is outside the left sole
    dofs = model.dofs
    angles = euler_angles(dofs, tilted.rotations[frame : frame + 1])[0]
    # Joint limits per joint and channel (as segue.feet.ik.JointLimits holds them): the current angles +-5
    # degrees, given one turn up on every other channel (limits compare outer angles modulo 360 degrees).
    lower = np.degrees(angles) - 5.0
    upper = np.degrees(angles) + 5.0
    turn = 360.0 * (np.arange(dofs.num_rotations) % 2)
    per_joint = [np.full((motion.skeleton.num_joints, 3), -np.inf), np.full((motion.skeleton.num_joints, 3), np.inf)]
    per_joint[0][dofs.joint, dofs.slot] = lower + turn
    per_joint[1][dofs.joint, dofs.slot] = upper + turn
    model = balance_model(motion, model.body_map, model.scene, limits=SimpleNamespace(lower=per_joint[0], upper=per_joint[1]))
    result = balance_pose(model, tilted.rotations[frame], tilted.translations[frame], polygons.polygon(frame), contacts[frame])
    assert result.accepted, result.reason
    balanced = tilted.with_arrays(
        rotations=np.concatenate((tilted.rotations[:frame], result.rotations[None], tilted.rotations[frame + 1 :])),
        translations=np.concatenate((tilted.translations[:frame], result.translations[None], tilted.translations[frame + 1 :])),
    )
    assert com_distance(balanced, model, polygons, frame) <= 0.0
    assert result.distance_after <= 0.0 and result.distance_before > 0.005
    # The support foot stays (to the tolerance of the support term), the rest of the body moves little.
    assert result.drift <= 0.003
    before = world_positions(tilted[frame], end_sites=True)[0]
    after = world_positions(balanced[frame], end_sites=True)[0]
    body = model.body_map
    for point in (body.left_leg.end, body.left_leg.tip):
        assert np.linalg.norm(after[point] - before[point]) <= 0.003 * model.scene.height
    change = np.degrees(np.linalg.norm(rotation_offsets(tilted.rotations[frame], result.rotations), axis=-1))
    assert change.max() <= 15.0
    frozen = np.setdiff1d(np.arange(motion.skeleton.num_joints), model.free_joints)
    assert np.array_equal(result.rotations[frozen], tilted.rotations[frame, frozen])
    assert np.linalg.norm(result.translations - tilted.translations[frame]) <= 0.15 * model.scene.height
    # Bounds: every free channel within its limits.
    new_angles = np.degrees(euler_angles(model.dofs, result.rotations[None])[0])[model.free]
    assert np.all(new_angles >= lower[model.free] - 1e-6) and np.all(new_angles <= upper[model.free] + 1e-6)


@pytest.mark.parametrize("term", ["distance", "area"])
def test_analytic_gradient_matches_finite_differences(term):
    model, tilted, contacts, polygon, frame = tilted_idle()
    feet = Contacts.from_array(contacts).feet[frame]
    problem = _pose_problem(model, tilted.rotations[frame], tilted.translations[frame], polygon, feet,
                            np.array([0.01, -0.02]) * model.scene.height, term, 0.02)
    objective = _PoseObjective(problem, BalanceWeights())
    rng = np.random.default_rng(4)
    for x in (objective.x0, objective.x0 + rng.normal(scale=0.05, size=objective.x0.shape)):
        _, gradient = objective(x)
        step = 1e-6
        numeric = np.array(
            [(objective(x + step * e)[0] - objective(x - step * e)[0]) / (2 * step) for e in np.eye(len(x))]
        )
        assert np.abs(numeric - gradient).max() <= 1e-5 * np.abs(gradient).max()


def test_an_infeasible_target_leaves_the_pose_as_it_was():
    motion = idle()
    model = balance_model(motion)
    frame = 100
    far = np.array([[2.0, 2.0], [2.2, 2.0], [2.1, 2.2]]) * model.scene.height
    result = balance_pose(model, motion.rotations[frame], motion.translations[frame], far, np.ones(4, dtype=bool))
    assert not result.accepted and result.reason.startswith("infeasible")
    assert np.array_equal(result.rotations, motion.rotations[frame])
    assert np.array_equal(result.translations, motion.translations[frame])
    # Over a window: a support point far away is the only support; the motion is left exactly as it was.
    window = motion[60:140]
    seat = [SupportPoint((5.0 * model.scene.height, 0.0, 0.0), None, ())]
    with pytest.warns(BalanceWarning, match="infeasible"):
        report = balance_window(window, np.zeros((80, 4), dtype=bool), model=model, support_points=seat)
    assert np.array_equal(report.motion.rotations, window.rotations)
    assert np.array_equal(report.motion.translations, window.translations)
    assert all(reason.startswith("infeasible") for _, reason in report.skipped)


def test_a_balanced_pose_is_left_alone():
    motion = idle()
    model = balance_model(motion)
    polygons = support_polygons(motion[100:101], np.ones((1, 4), dtype=bool), model.body_map, model.scene)
    result = balance_pose(model, motion.rotations[100], motion.translations[100], polygons.polygon(0), np.ones(4, dtype=bool))
    assert result.reason == "already balanced" and result.evaluations == 1  # the one that measures it
    assert np.array_equal(result.rotations, motion.rotations[100])


def test_the_paper_area_term_also_balances():
    model, tilted, contacts, polygon, frame = tilted_idle()
    result = balance_pose(model, tilted.rotations[frame], tilted.translations[frame], polygon, contacts[frame], term="area")
    assert result.accepted, result.reason
    assert result.distance_after < 0.0


def test_a_dynamic_target_offset_moves_the_com_the_other_way():
    motion = idle()
    model = balance_model(motion)
    frame = 100
    contacts = left_foot_only(motion.num_frames)
    polygon = support_polygons(motion, contacts, model.body_map, model.scene).polygon(frame)
    offset = np.array([0.03, 0.0]) * model.scene.height
    result = balance_pose(model, motion.rotations[frame], motion.translations[frame], polygon, contacts[frame], target_offset=offset)
    assert result.accepted
    moved = motion.with_arrays(rotations=result.rotations[None], translations=result.translations[None])
    com = model.scene.ground(motion_com(moved, model.body))
    one = support_polygons(motion[frame : frame + 1], contacts[:1], model.body_map, model.scene)
    assert signed_distance(one, com + offset)[0][0] <= 0.0


# --- windows ------------------------------------------------------------------------------------------------


def raised(motion: Motion, side: int = 0) -> Motion:
    """``motion`` with one leg raised 40 degrees forward at the hip on every frame (the paper's Fig. 8 case)."""
    from benchmarks.balance_measure import raise_leg

    return raise_leg(motion, Character.of(motion), side=side)


def com_over_stance(motion: Motion, character: Character, contacts: Contacts) -> np.ndarray:
    """The signed distance ``(F,)`` of the COM's ground projection to the support polygons, body heights."""
    polygons = support_polygons(motion, contacts, character=character)
    com = character.scene.ground(motion_com(motion, character.segments()))
    return signed_distance(polygons, com)[0] / character.height


def stance_move(before: Motion, after: Motion, character: Character, side: int, frames=slice(None)) -> float:
    """The largest move of a foot's sole points between two motions on some frames, body heights."""
    points = [character.sole.points(WorldPose.of(m))[frames, side] for m in (before, after)]
    return float(np.linalg.norm(points[1] - points[0], axis=-1).max() / character.height)


def test_static_balance_puts_the_com_inside_the_stance_sole_with_the_stance_foot_exact():
    """Fig. 8: the idle with its left leg raised stands on its right foot with its COM where two feet held it.
    Balancing brings the COM inside the stance sole, towards the interior, on every supported frame, and the
    stance foot does not move (the hips are kept within the leg's reach: the leg IK meets it exactly). Frames
    without support are skipped."""
    motion = raised(idle())
    character = Character.of(motion)
    contacts = sole_contacts(motion, character=character).array
    assert not contacts[:, :2].any() and contacts[:, 2:].all()
    contacts[150:155] = False  # five frames of flight
    before = com_over_stance(motion, character, Contacts.from_array(contacts))
    assert np.nanmin(before) > 0.02  # outside on every frame
    with warnings.catch_warnings():
        warnings.simplefilter("error", BalanceWarning)
        report = balance_window(motion, contacts, character=character)
    after = com_over_stance(report.motion, character, Contacts.from_array(contacts))
    supported = ~np.isnan(after)
    assert np.mean(after[supported] < -0.005) >= 0.95 and report.after["com"]["share_outside"] == 0.0
    assert stance_move(motion, report.motion, character, 1, contacts[:, 2]) <= 1e-6 and not report.loose_feet
    assert any("flight" in reason for _, reason in report.skipped)
    assert not np.any((report.key_frames >= 150) & (report.key_frames < 155))
    assert report.jerk_after <= max(1.1 * report.jerk_before, report.jerk_before + 0.5)
    curvature = np.abs(np.diff(world_positions(report.motion), 2, axis=0))
    assert curvature.max() <= 0.005 * character.height
    assert report.limited == {}


@pytest.mark.parametrize("name, frames", [("games105__idle.bvh", None), ("mixamo-beta__idle.bvh", None),
                                           ("bandai__dataset-1_bow_normal_001.bvh", None),
                                           ("mocapbank__test_mocapbank.bvh", (0, 110))])
def test_static_balance_of_a_raised_leg_on_the_captured_idles(name, frames):
    """The four standing clips of ../shared/mocap with the left leg raised, as ``segue balance`` does it (contacts
    from the soles): the COM inside the stance sole by at least 0.5 % H on 95 % of the frames or more, the
    stance foot exact."""
    motion = read_bvh(shared(name))
    motion = raised(motion[slice(*frames)] if frames else motion)
    character = Character.of(motion)
    contacts = sole_contacts(motion, character=character)
    report = balance_window(motion, contacts, character=character)
    after = com_over_stance(report.motion, character, contacts)
    assert np.mean(after < -0.005) >= 0.95
    assert stance_move(motion, report.motion, character, 1) <= 1e-6 and not report.loose_feet


def test_the_body_is_lowered_into_the_legs_reach_and_nowhere_else():
    """The idle lifted by up to 0.1 H over frames 60..140: the hips lie beyond the legs' reach of the ankles'
    places in the idle. ``within_reach`` lowers the body (its translation alone, straight down: the COM's ground
    projection stays) until every supporting hip is within ``1 − reach_margin`` of the leg's reach of its goal
    (or within the idle's own distance), never less than a frame needs, and leaves the frames far from the lift
    as they were; the limb IK then meets the ankles exactly."""
    from segue.balance.feet import within_reach
    from segue.feet.ik import limb_chain, limb_reach

    source = idle()
    character = Character.of(source)
    scene, body = character.scene, character.body_map
    frames = source.num_frames
    lift = 0.1 * scene.height * np.clip(1.0 - np.abs(np.arange(frames) - 100) / 40.0, 0.0, 1.0)
    source_pose = WorldPose.of(source)
    from segue.feet.planting import shift_body

    lifted = shift_body(source, character.mover, lift[:, None] * scene.up, source_pose.rotations)
    supporting = np.ones((frames, 2), dtype=bool)
    margin = 0.005
    lowered = within_reach(source_pose, lifted, supporting, character, margin, 12)
    assert np.array_equal(lowered.rotations, lifted.rotations)
    moved = WorldPose.of(lowered).positions[:, character.mover] - WorldPose.of(lifted).positions[:, character.mover]
    assert np.allclose(scene.horizontal(moved), 0.0, atol=1e-9 * scene.height)
    drop = -(moved @ scene.up)
    assert drop.min() >= -1e-12 and drop[60:141].max() > 0.05 * scene.height
    assert np.allclose(drop[:30], 0.0) and np.allclose(drop[-30:], 0.0)  # far from the lift: untouched
    after = WorldPose.of(lowered)
    for leg in body.legs:
        reach = limb_reach(lowered, limb_chain(lowered.skeleton, leg, lowered))
        goal = source_pose.points[:, leg.end]
        own = np.linalg.norm(source_pose.positions[:, leg.upper] - goal, axis=-1)
        allowed = np.maximum((1.0 - margin) * reach, own)
        assert np.all(np.linalg.norm(after.positions[:, leg.upper] - goal, axis=-1) <= allowed * (1 + 1e-9))
    planted = restore_support_feet(source, lowered, Contacts.from_array(np.ones((frames, 4), dtype=bool)),
                                   character, 0, frames - 1, held=(False, False))
    ankles = [leg.end for leg in body.legs]
    gap = np.linalg.norm(WorldPose.of(planted).positions[:, ankles] - source_pose.positions[:, ankles], axis=-1)
    assert gap.max() <= 1e-6 * scene.height


def test_joint_limits_that_stop_static_balance_are_named_with_their_frames(capsys):
    """Joint limits at the clip's own ranges (no widening): the root and legs can barely move, the COM stays
    outside, and the report names the channels held at their limits and the key frames."""
    from segue.feet.ik import JointLimits

    motion = raised(idle())
    model = replace(balance_model(motion, limits=JointLimits.from_motions(motion, margin=0.0)), max_translation=0.0)
    contacts = sole_contacts(motion, character=model.character)
    with pytest.warns(BalanceWarning, match="held back by the joint limits of"):
        report = balance_window(motion, contacts, model=model)
    assert report.limited and all(frames for frames in report.limited.values())
    channel = next(iter(report.limited))
    assert channel.split()[0] in motion.skeleton.names and channel.split()[1] in "XYZ"
    assert report.summary()["limited"] == report.limited
    from pathlib import Path

    from segue.cli.commands import say_balance_window

    say_balance_window(report, Path("balanced.bvh"), quiet=False)
    frames = ", ".join(map(str, report.limited[channel]))
    assert f"joint limit of {channel} stops the balance at key frames {frames}" in capsys.readouterr().out


def test_zmp_of_a_still_pose_is_the_com_projection():
    motion = idle()
    still = motion.with_arrays(
        rotations=np.repeat(motion.rotations[100:101], 30, axis=0),
        translations=np.repeat(motion.translations[100:101], 30, axis=0),
    )
    model = balance_model(still)
    com = model.scene.ground(motion_com(still, model.body))
    for method in ("cart-table", "multibody"):
        assert np.allclose(zmp(still, model.body, model.scene, method), com, atol=1e-9 * model.scene.height)
    assert np.allclose(pose_zmp(WorldPose.of(still), still.fps, model.body, model.scene).load, 1.0)


@pytest.mark.parametrize("up", ["+Y", "+Z"])
def test_zmp_under_constant_acceleration(up):
    """The body translated by x(t) = a t² / 2: every segment accelerates by a, so both forms give
    p = c − (c_h / g) a (the multibody sum is linear in the heights; the segments do not turn). The zero-phase
    Butterworth filter keeps a quadratic exactly (its response is maximally flat), away from the ends."""
    motion = idle()
    frames = 240
    pose = motion[100:101]
    rotations = np.repeat(pose.rotations, frames, axis=0)
    translations = np.repeat(pose.translations, frames, axis=0)
    root = motion.skeleton.roots[0]
    if up == "+Z":  # stand the clip up along +Z: turn the root by +90 degrees about X
        turn = quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), np.pi / 2)
        rotations[:, root] = quat_mul(turn, rotations[:, root])
        translations[:, root] = quat_rotate(turn, translations[:, root])
    still = motion.with_arrays(rotations=rotations, translations=translations)[:frames]
    scene = infer_scene(still, balance_model(motion).body_map, up=up, unit="m")
    time = np.arange(frames) / motion.fps
    acceleration = 2.0 * scene.horizontal(np.array([1.0, 1.0, 1.0]))  # m/s², horizontal
    moved = still.with_arrays(translations=translations + 0.5 * time[:, None, None] ** 2 * acceleration * (np.arange(still.skeleton.num_joints) == root)[None, :, None])
    model = balance_model(moved, scene=scene)
    com = motion_com(moved, model.body)
    expected = scene.ground(com) - (scene.height_of(com) / 9.80665)[:, None] * scene.ground(acceleration)[None]
    inner = slice(60, -60)  # a second from the ends, where the filter's edge has died out
    for method in ("cart-table", "multibody"):
        assert np.allclose(zmp(moved, model.body, scene, method)[inner], expected[inner], atol=1e-6 * scene.height)


def test_finite_difference_gradient_reaches_the_same_pose():
    model, tilted, contacts, polygon, frame = tilted_idle()
    args = (model, tilted.rotations[frame], tilted.translations[frame], polygon, contacts[frame])
    analytic = balance_pose(*args)
    numeric = balance_pose(*args, gradient="finite-differences")
    assert analytic.accepted and numeric.accepted
    assert numeric.evaluations > 5 * analytic.evaluations
    assert abs(numeric.distance_after - analytic.distance_after) < 1e-3
    assert np.abs(rotation_offsets(analytic.rotations, numeric.rotations)).max() < np.radians(1.0)


def test_support_polygons_as_world_points_on_the_floor():
    motion = idle()[100:103]
    model = balance_model(motion)
    contacts = np.array([[True] * 4, [True, True, False, False], [False] * 4])
    polygons = support_polygons(motion, contacts, model.body_map, model.scene)
    world = polygons.world(model.scene)
    assert world.shape == polygons.vertices.shape[:2] + (3,)
    for frame in range(3):
        count = polygons.counts[frame]
        assert np.allclose(model.scene.ground(world[frame, :count]), polygons.polygon(frame))
        assert np.allclose(model.scene.height_of(world[frame, :count]), 0.0)
        assert np.isnan(world[frame, count:]).all()


def test_cli_balance(tmp_path):
    """``segue balance`` on a standing clip with a leg raised, as a user runs it (contacts detected from the
    soles): the COM comes over the stance foot, which does not move."""
    from typer.testing import CliRunner

    from segue.cli import app
    from segue.io.bvh import write_bvh

    runner = CliRunner()
    source = tmp_path / "raised.bvh"
    write_bvh(raised(idle()), source)
    output = tmp_path / "balanced.bvh"
    result = runner.invoke(app, ["balance", str(source), "-o", str(output), "--json"])
    assert result.exit_code == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["window"] == [0, 199] and summary["key_frames"] and summary["limited"] == {}
    assert summary["before"]["com"]["share_outside"] == 1.0 and summary["after"]["com"]["share_outside"] == 0.0
    original, balanced = read_bvh(source), read_bvh(output)
    assert balanced.skeleton.channels == original.skeleton.channels
    assert not np.allclose(world_positions(balanced[100]), world_positions(original[100]), atol=1e-3)
    character = Character.of(original)
    assert stance_move(original, balanced, character, 1) < 1e-5  # the file's six decimals
    result = runner.invoke(app, ["balance", str(source), "-o", str(tmp_path / "again.bvh")])
    assert result.exit_code == 0 and "COM outside the support polygon: 100% -> 0% of" in result.stdout, result.stdout
    contacts = tmp_path / "contacts.json"
    contacts.write_text(json.dumps({"frames": original.num_frames, "right": [[0, original.num_frames]]}))
    seat = tmp_path / "seat.json"
    seat.write_text("{}")
    for arguments, message in [
        (["-o", str(source)], "refusing to overwrite"),
        (["-o", str(tmp_path / "x.bvh"), "--support-points", str(seat)], "seat.json"),
        (["-o", str(tmp_path / "x.bvh"), "--balance", "cop"], "'cop'"),
        (["-o", str(tmp_path / "x.bvh"), "--frames", "0:1000:2"], "contiguous"),
    ]:
        result = runner.invoke(app, ["balance", str(source), "--contacts", str(contacts), *arguments])
        assert result.exit_code == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("segue: error:") and message in lines[0], result.stderr


def test_planting_puts_moved_support_feet_back_exactly():
    source = idle()
    model = balance_model(source)
    height = model.scene.height
    frames = np.arange(source.num_frames)
    lowered = source.translations.copy()
    bump = np.clip(np.sin(np.pi * (frames - 40) / 60.0), 0.0, None) * (frames >= 40) * (frames <= 100)
    lowered[:, model.dofs.translation_joint] -= 0.03 * height * bump[:, None] * model.scene.up
    moved = source.with_arrays(translations=lowered)
    contacts = np.ones((source.num_frames, 4), dtype=bool)
    planted = restore_support_feet(source, moved, contacts, model.character, 30, 110)
    before, after = world_positions(source, end_sites=True), world_positions(planted, end_sites=True)
    displaced = world_positions(moved, end_sites=True)
    for leg in model.body_map.legs:
        gap = np.linalg.norm(after[:, leg.end] - before[:, leg.end], axis=-1)
        drift = np.linalg.norm(displaced[:, leg.end] - before[:, leg.end], axis=-1)
        # Exact where planted; near the ends of the dip the blends' goals are out of the straight legs'
        # reach, and those frames keep the displacement: never worse than it.
        assert gap[60:81].max() <= 1e-9 * height
        assert np.all(gap <= drift + 1e-9 * height)
    assert np.array_equal(planted.rotations[:31], source.rotations[:31])
    assert np.array_equal(planted.rotations[110:], source.rotations[110:])
    # The body stays lowered: only the legs changed.
    pelvis = model.body_map.pelvis
    assert np.allclose(after[:, pelvis], world_positions(moved)[:, pelvis])


def test_nothing_to_correct_changes_nothing():
    """Support feet already where they were: planting them changes no leg (the pops balance used to make on
    straight stance legs). A balanced clip, with key frames named by the user, is given back as it was."""
    for source in (idle(), read_bvh(bundled_path("games105__walk60"))):
        model = balance_model(source)
        contacts = detect_contacts(source, model.body_map, model.scene).array
        planted = restore_support_feet(source, source, contacts, model.character, 0, source.num_frames - 1, (False, False))
        change = np.abs(world_positions(planted, end_sites=True) - world_positions(source, end_sites=True)).max()
        assert change <= 1e-9 * model.scene.height
        assert np.array_equal(planted.translations, source.translations)
    motion = idle()
    contacts = np.ones((motion.num_frames, 4), dtype=bool)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BalanceWarning)
        report = balance_window(motion, contacts, key_frames=[50, 100, 150])
    assert report.passes == () and not len(report.key_frames) and report.skipped == ()
    assert report.after == report.before
    assert np.array_equal(report.motion.rotations, motion.rotations)
    assert np.array_equal(report.motion.translations, motion.translations)


def shared_clip(name: str):
    """A shared clip with its balance model and contacts detected from the data."""
    motion = read_bvh(shared(name))
    model = balance_model(motion)
    return motion, model, detect_contacts(motion, model.body_map, model.scene).array


def seat(motion, model) -> list[SupportPoint]:
    """A seat under the pelvis while it is lower than 0.4 body heights (the chair is not in the data)."""
    pelvis = world_positions(motion)[:, model.body_map.pelvis]
    low = model.scene.height_of(pelvis) < 0.4 * model.scene.height
    start, stop = np.flatnonzero(low)[[0, -1]]
    return [SupportPoint(None, motion.skeleton.names[model.body_map.pelvis], ((int(start), int(stop) + 1),))]


@pytest.mark.parametrize("target", ["com", "zmp"])
def test_balancing_a_walk_never_makes_it_worse(target):
    """A walk is dynamically balanced: the COM leaves the stance foot by design (the COM target skips its
    frames as too fast for static balance), and its ZMP leaves the detected polygon where contacts switch
    feet, which no pose nearby changes. Whatever is done, the measured balance of the target is not worse;
    a pass that would not help is not applied, and then the motion is the input's."""
    motion, model, contacts = shared_clip("games105__walk60.bvh")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BalanceWarning)
        report = balance_window(motion, contacts, model=model, target=target)
    before, after = report.before[target], report.after[target]
    assert after["share_outside"] <= before["share_outside"]
    assert after["share_outside"] * after["mean_outside"] <= before["share_outside"] * before["mean_outside"]
    if target == "com":
        assert any("too fast for static balance" in reason for _, reason in report.skipped)
        assert not len(report.key_frames)
    if not report.passes:
        assert np.array_equal(report.motion.rotations, motion.rotations)
        assert np.array_equal(report.motion.translations, motion.translations)
        assert after == before


def test_the_zmp_target_balances_sitting_down_on_a_seat():
    """Stand → sit with the seat given: the ZMP, outside the polygon where the body drops onto the seat,
    comes inside, accelerations of the displacement included (the one-pass method left it worse: 5 % → 12 %
    of the frames, 2.4 → 26 cm over them), and the supporting feet stay where they were."""
    motion, model, contacts = shared_clip("mixamo-mia__standToSit.bvh")
    support = seat(motion, model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BalanceWarning)
        report = balance_window(motion, contacts, model=model, target="zmp", support_points=support)
    before, after = report.before["zmp"], report.after["zmp"]
    assert report.passes and before["share_outside"] > 0.02
    assert after["share_outside"] <= 0.5 * before["share_outside"]
    assert after["share_outside"] * after["mean_outside"] <= 0.2 * before["share_outside"] * before["mean_outside"]
    # Independent measure of the result: the ZMP of the written motion against its support polygons.
    polygons = support_polygons(report.motion, contacts, model.body_map, model.scene, support)
    distance = signed_distance(polygons, zmp(report.motion, model.body, model.scene))[0] / model.scene.height
    assert np.isclose(np.mean(distance > 0), after["share_outside"])
    height = model.scene.height
    points_before, points_after = world_positions(motion, end_sites=True), world_positions(report.motion, end_sites=True)
    for side, leg in enumerate(model.body_map.legs):
        planted = contacts[:, 2 * side : 2 * side + 2].any(axis=1)
        moved = np.linalg.norm(points_after[planted, leg.end] - points_before[planted, leg.end], axis=-1)
        assert moved.max() <= BalanceSettings().max_foot_slide * height


def test_static_balance_acts_on_quasi_static_frames_only():
    """Idle standing is quasi-static on every frame, a walk on none (the COM crosses the ground at about
    0.75 body heights per second)."""
    for source, expected in ((idle(), True), (read_bvh(bundled_path("games105__walk60")), False)):
        model = balance_model(source)
        mask, speed, _ = quasi_static(source, model)
        assert np.all(mask == expected)
        assert (speed.max() < BalanceSettings().static_speed) == expected


def test_a_soft_support_term_is_stiffened_until_the_feet_hold():
    """The support term is a penalty: at the default weight the held foot drifts about 0.0007 body heights
    on the tilted idle. With a stricter ``max_drift`` the pose is solved again with a stiffer support term
    and accepted with the foot held that closely; without the continuation it would be refused."""
    model, tilted, contacts, polygon, frame = tilted_idle()
    strict = 0.0002
    result = balance_pose(model, tilted.rotations[frame], tilted.translations[frame], polygon, contacts[frame], max_drift=strict)
    assert result.accepted, result.reason
    assert result.drift <= strict and result.distance_after <= 0.0
    settings = PoseSettings(max_drift=strict, solver=replace(SolverSettings(), support_stiffening_steps=0))
    soft = balance_pose(model, tilted.rotations[frame], tilted.translations[frame], polygon, contacts[frame], settings=settings)
    assert not soft.accepted and "support feet would move" in soft.reason
    assert soft.drift > strict


# --- settings ----------------------------------------------------------------------------------------------


def test_keyword_options_are_fields_of_the_settings():
    """Today's keyword options of balance_window and balance_pose go to the settings that hold them; a name
    that is no setting is refused, and the term, the target and the gradient are checked once."""
    settings = BalanceSettings().with_options(term="area", margin=0.03, max_iterations=50, passes=1, max_keys=2)
    assert (settings.passes, settings.max_keys) == (1, 2)
    assert (settings.pose.term, settings.pose.margin, settings.pose.solver.max_iterations) == ("area", 0.03, 50)
    assert BalanceSettings().with_options() == BalanceSettings()
    with pytest.raises(TypeError, match="nothing"):
        BalanceSettings().with_options(nothing=1)
    with pytest.raises(ValueError, match="balance term 'volume': expected one of 'distance', 'area'"):
        PoseSettings(term="volume")
    with pytest.raises(ValueError, match="gradient 'exact'"):
        SolverSettings(gradient="exact")
    motion = idle()[:60]
    with pytest.raises(ValueError, match="balance target 'cop': expected one of 'com', 'zmp'"):
        balance_window(motion, left_foot_only(60), target="cop")
    with pytest.raises(ValueError, match="balance term 'volume'"):
        balance_window(motion, left_foot_only(60), term="volume")


def test_options_and_settings_balance_alike():
    """Giving the options as keywords or as settings is one and the same balancing."""
    motion = idle()
    contacts = left_foot_only(motion.num_frames)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BalanceWarning)
        by_options = balance_window(motion, contacts, 60, 140, margin=0.03, passes=1, max_keys=2)
        settings = replace(BalanceSettings(), passes=1, max_keys=2, pose=PoseSettings(margin=0.03))
        by_settings = balance_window(motion, contacts, 60, 140, settings=settings)
    assert len(by_options.passes) == 1 and len(by_options.key_frames) <= 2
    assert np.array_equal(by_options.motion.rotations, by_settings.motion.rotations)
    assert np.array_equal(by_options.motion.translations, by_settings.motion.translations)
    assert by_options.summary() == by_settings.summary()


def test_segue_0_1_names_resolve_with_a_deprecation_warning():
    package = importlib.import_module("segue.balance")
    for name, value, successor in (("JERK_TOLERANCE", BalanceSettings().jerk_tolerance, "BalanceSettings"),
                                   ("FOOT_WIDTH", SoleSettings().width, "SoleSettings"),
                                   ("LBFGS_MEMORY", SolverSettings().lbfgs_memory, "BalanceSettings")):
        with pytest.warns(DeprecationWarning, match=f"segue.balance.{name} is deprecated: use {successor}"):
            assert getattr(package, name) == value
    for name in ("ZMP_WINDOW", "HEEL_BACK"):
        with pytest.raises(AttributeError, match=f"segue.balance.{name} was removed: "):
            getattr(package, name)
    source = idle()
    model = balance_model(source)
    moved = source.with_arrays(translations=source.translations + 0.01 * model.scene.height * model.scene.up)
    contacts = np.ones((source.num_frames, 4), dtype=bool)
    with pytest.warns(DeprecationWarning, match="plant_support_feet is deprecated: use .*restore_support_feet"):
        plant_support_feet = package.plant_support_feet
    old = plant_support_feet(source, moved, contacts, model.body_map, 30, 110)
    new = restore_support_feet(source, moved, contacts, model.character, 30, 110)
    assert np.array_equal(old.rotations, new.rotations) and np.array_equal(old.translations, new.translations)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        package.nothing

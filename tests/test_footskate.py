"""Footskate cleanup and the plant_feet core: blends, goals met, skate removed, the rest of the clip kept."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import segue
from segue import read_bvh, world_positions
from segue.balance.pose import balance_model
from segue.character import Character
from segue.character.bodymap import body_root, find_body_map
from segue.character.scene import infer_scene
from segue.cli import app
from segue.data import bundled_path
from segue.feet.detection import detect_contacts, foot_signals
from segue.feet.planting import (
    FootTargets,
    anchor_fractions,
    flat_weights,
    ground_projection,
    offset_decay,
    on_toe,
    path_point,
    pin_targets,
    plant_feet,
    quintic_decay,
    smootherstep,
    spread_corrections,
    spread_over_swing,
    turns_on_toe,
)
from segue.feet.settings import LimbSettings, PlantSettings
from segue.io.contact_files import write_contacts
from segue.kinematics.forward import WorldPose, fk
from segue.metrics.measure import bone_joints, measure, measure_before_after, prepare
from segue.model.contacts import Contacts
from segue.model.intervals import intervals
from segue.model.rotation import quat_conj, quat_mul, quat_rotate

from .conftest import corpus_params, shared

SRC = Path(__file__).resolve().parents[1] / "src"
CLIPS = [
    "cmu-cgspeed__walk.bvh",
    "bandai__dataset-1_walk_normal_001.bvh",
    "bandai__dataset-1_kick_normal_001.bvh",
    "games105__walk60.bvh",
]
#: how much the cleanup may raise the mean jerk: removing 2–3 cm of slide per step (Bandai at 30 fps) costs
#: up to about 12 %; the other clips stay within a few percent either way.
JERK_TOLERANCE = 0.15


def load(name: str):
    motion = read_bvh(shared(name))
    body = find_body_map(motion.skeleton)
    return motion, body, infer_scene(motion, body)


# --- blending --------------------------------------------------------------------------------------------------


def test_quintic_decay_meets_its_end_conditions():
    value, slope = np.array([[0.7, -1.2]]), np.array([[2.0, 0.5]])
    h = 1e-5

    def at(u):
        return quintic_decay(np.array([u]), value, slope)[0]

    assert np.allclose(at(0.0), value[0])
    assert np.allclose((at(h) - at(0.0)) / h, slope[0], atol=1e-3)
    assert np.allclose((at(2 * h) - 2 * at(h) + at(0.0)) / h**2, 0.0, atol=1e-2)
    assert np.allclose(at(1.0), 0.0)
    assert np.allclose((at(1.0) - at(1.0 - h)) / h, 0.0, atol=1e-6)
    assert np.allclose((at(1.0) - 2 * at(1.0 - h) + at(1.0 - 2 * h)) / h**2, 0.0, atol=1e-2)


def test_offset_decay_is_the_slope_part_of_the_quintic():
    """One quintic serves the cleanup's blends and the inertialization of seams: Bollo's ``u (1 + 3u) (1 − u)³``
    is the part of :func:`quintic_decay` that carries the slope."""
    u = np.linspace(-0.5, 1.5, 201)
    inside = np.clip(u, 0.0, 1.0)
    assert np.allclose(offset_decay(u), inside * (1 + 3 * inside) * (1 - inside) ** 3, atol=1e-15)
    assert np.array_equal(quintic_decay(u, np.zeros((201, 1)), np.ones((201, 1)))[:, 0], offset_decay(u))
    assert np.array_equal(offset_decay(u[:, None, None]), offset_decay(u)[:, None, None])


def test_spread_corrections_keep_planted_values_and_fade_to_zero():
    frames, blend = 400, 60
    planted = np.zeros(frames, dtype=bool)
    planted[100:150] = True
    values = np.zeros((frames, 2))
    values[100:150] = np.stack((np.linspace(1.0, 2.0, 50), np.full(50, -0.5)), axis=1)
    spread, weights = spread_corrections(values, planted, blend)
    assert np.array_equal(spread[planted], values[planted])
    assert np.all(weights[planted] == 1.0)
    outside = np.ones(frames, dtype=bool)
    outside[100 - blend : 150 + blend] = False
    assert np.all(spread[outside] == 0.0) and np.all(weights[outside] == 0.0)
    # The fade leaves the plant with the plant's own slope: no jump in value or velocity (the discrete step
    # differs from the slope by O(value / blend³)).
    assert np.allclose(spread[150] - spread[149], values[149] - values[148], atol=1e-3)
    assert np.allclose(spread[100] - spread[99], values[101] - values[100], atol=1e-3)
    assert np.all((weights >= 0) & (weights <= 1))


def test_short_gap_hands_one_correction_over_to_the_next():
    frames = 30
    planted = np.zeros(frames, dtype=bool)
    planted[:10] = planted[14:] = True
    values = np.where(np.arange(frames)[:, None] < 12, 1.0, 3.0) * np.ones((frames, 1))
    spread, weights = spread_corrections(values, planted, 10)
    gap = spread[9:15, 0]
    assert np.all(np.diff(gap) > 0)  # rises monotonically from one plant's value to the next
    assert np.allclose(weights[10:14], 1.0)


def two_plants(count=60):
    planted = np.zeros(count, dtype=bool)
    planted[5:15] = planted[35:45] = True
    values = np.zeros((count, 1))
    values[5:15], values[35:45] = 1.0, -2.0
    return planted, values


def test_a_release_across_a_swing_is_one_move():
    planted, values = two_plants()
    spread = spread_over_swing(values, planted, np.arange(60.0), blend_frames=4, swing_frames=30)[:, 0]
    assert np.array_equal(spread[planted], values[planted, 0])
    sigma = (np.arange(15, 35) - 14) / (35 - 14)
    assert np.allclose(spread[15:35], 1.0 * (1 - smootherstep(sigma)) - 2.0 * smootherstep(sigma))


def test_a_release_follows_the_swing_clock():
    """A clock that runs only in the second half of the swing puts the whole move there."""
    planted, values = two_plants()
    clock = np.concatenate((np.arange(25.0) * 1e-6, 1.0 + np.arange(35.0)))
    spread = spread_over_swing(values, planted, clock, blend_frames=4, swing_frames=30)[:, 0]
    assert np.allclose(spread[15:25], 1.0, atol=1e-4)
    assert spread[30] < 0.5


def test_a_release_fades_within_the_swing_and_holds_towards_a_near_edge():
    planted = np.zeros(200, dtype=bool)
    planted[100:110] = True
    values = np.where(planted, 1.0, 0.0)[:, None]
    spread = spread_over_swing(values, planted, np.arange(200.0), blend_frames=4, swing_frames=20)[:, 0]
    assert np.all(spread[:80] == 0) and np.all(spread[130:] == 0)
    near = np.zeros(40, dtype=bool)
    near[5:15] = True
    spread = spread_over_swing(np.where(near, 1.0, 0.0)[:, None], near, np.arange(40.0), 4, 20)[:, 0]
    assert np.allclose(spread[:5], 1.0)  # nothing to meet before the clip's start: the correction holds


def test_a_release_keeps_the_ground_velocity_and_drops_the_vertical():
    """Inside the plant the correction grows by 0.1 per frame; on the first frame out it goes on at nearly that
    rate along the projected (ground) component — closer than the blend's own quintic does — and stops along the
    other."""
    planted = np.zeros(60, dtype=bool)
    planted[10:30] = True
    values = np.zeros((60, 2))
    values[10:30] = 0.1 * np.arange(20)[:, None]
    spread = spread_over_swing(values, planted, np.arange(60.0), 6, 20, np.diag([1.0, 0.0]))
    blend, _ = spread_corrections(values, planted, 6)
    step_in, step_out = spread[29] - spread[28], spread[30] - spread[29]
    assert step_out[0] > 0.8 * step_in[0]
    assert abs(step_out[0] - step_in[0]) < abs(blend[30, 0] - blend[29, 0] - step_in[0])
    assert abs(step_out[1]) < 0.05 * step_in[1]


def test_ground_projection_keeps_the_ground_and_the_heading():
    scene = infer_scene(read_bvh(bundled_path("games105__walk60")))
    projection = ground_projection(scene, 6)
    correction = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    assert np.allclose(projection @ correction, [1.0, 0.0, 3.0, 0.0, 0.2, 0.0])  # +Y up
    assert np.allclose(ground_projection(scene, 3), projection[:3, :3])


def test_a_slide_is_made_up_where_the_foot_is_in_the_air():
    planted = np.zeros(100, dtype=bool)
    planted[0:20] = planted[40:60] = planted[80:100] = True
    lifted = np.ones(99)
    assert anchor_fractions(planted, lifted, 30) == [1.0, 0.5, 0.0]
    lifted[59:80] = 0.0  # the swing after the middle plant (steps 59→60 … 79→80) never lifts: its slide goes before
    assert anchor_fractions(planted, lifted, 30)[1] == 1.0


def test_a_heel_above_a_resting_toe_stands_on_the_toe():
    clearance = np.zeros((10, 2))
    clearance[7:, 0] = [0.01, 0.02, 0.03]
    clearance[2:4] = [[0.02, 0.01], [0.0, 0.01]]  # mid-plant: heel 0.01 H above the toe, then below it
    assert np.flatnonzero(on_toe(clearance, PlantSettings().roll_clearance)).tolist() == [2, 7, 8, 9]
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0]])
    assert path_point(points, 0.5) == pytest.approx(1 + 1 / 3)  # half of the length 4: a third into the 2nd step
    assert path_point(np.zeros((5, 2)), 0.5) == pytest.approx(2.0)
    flat = flat_weights(np.array([[0.0, 0.001], [0.0175, 0.0], [0.04, 0.0]]), (0.005, 0.03))
    assert np.allclose(flat, [1.0, 0.5, 0.0])


# --- goals and the core ------------------------------------------------------------------------------------------


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between rotations, accurate near zero (``quat_angle``'s arccos is not)."""
    relative = quat_mul(quat_conj(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(relative[..., 1:], axis=-1), np.abs(relative[..., 0]))


def ankle_pose(motion, leg):
    world_rot, world_pos = fk(motion)
    return world_pos[:, leg.end], world_rot[:, leg.end]


def test_user_targets_are_met_and_frames_far_away_are_kept():
    motion, body, scene = load("games105__walk60.bvh")
    leg = body.left_leg
    positions, rotations = ankle_pose(motion, leg)
    planted = np.zeros(motion.num_frames, dtype=bool)
    planted[40:74] = True
    goal_positions = np.where(planted[:, None], positions[40], 0.0)
    goal_rotations = np.where(planted[:, None], rotations[40], 0.0)
    nothing = FootTargets(np.zeros(motion.num_frames, dtype=bool), np.zeros((motion.num_frames, 3)))
    blend = 6
    result = plant_feet(
        motion, body=body, targets={"left": FootTargets(planted, goal_positions, goal_rotations), "right": nothing},
        blend_frames=blend,
    )
    after_positions, after_rotations = ankle_pose(result.motion, leg)
    assert np.abs(after_positions[planted] - positions[40]).max() < 1e-9 * scene.height
    assert rotation_angle(after_rotations[planted], rotations[40]).max() < 1e-9
    reach = int(np.ceil(2.5 * blend))
    far = np.ones(motion.num_frames, dtype=bool)
    far[40 - reach : 74 + reach] = False
    assert np.array_equal(result.motion.rotations[far], motion.rotations[far])
    assert np.array_equal(result.motion.translations[far], motion.translations[far])
    # Only the legs and the body's position may change.
    legs = {leg.upper, leg.middle, leg.end, body.right_leg.upper, body.right_leg.middle, body.right_leg.end}
    others = [j for j in range(motion.skeleton.num_joints) if j not in legs]
    assert np.array_equal(result.motion.rotations[:, others], motion.rotations[:, others])
    moved = np.flatnonzero(np.any(result.motion.translations != motion.translations, axis=(0, 2)))
    assert set(moved) <= {int(motion.skeleton.roots[0])}


def test_the_body_moves_on_its_body_root():
    """On Bandai the translation goes to Hips (joint_Root stays at the origin), the joint balance and
    transitions move too (segue.character.bodymap.body_root)."""
    motion, body, scene = load("bandai__dataset-1_walk_normal_001.bvh")
    leg = body.left_leg
    positions, _ = ankle_pose(motion, leg)
    planted = np.zeros(motion.num_frames, dtype=bool)
    planted[40:60] = True
    # Out of reach: the left foot held half a body height below its place.
    goal = np.where(planted[:, None], positions - 0.5 * scene.height * scene.up, 0.0)
    nothing = FootTargets(np.zeros(motion.num_frames, dtype=bool), np.zeros((motion.num_frames, 3)))
    result = plant_feet(motion, body=body, targets={"left": FootTargets(planted, goal), "right": nothing})
    assert np.abs(result.root_offset).max() > 0.1 * scene.height
    moved = np.flatnonzero(np.any(result.motion.translations != motion.translations, axis=(0, 2)))
    assert [motion.skeleton.names[j] for j in moved] == ["Hips"] == [motion.skeleton.names[body_root(motion.skeleton, body)]]
    assert balance_model(motion, body, scene).dofs.translation_joint == body_root(motion.skeleton, body)


@pytest.mark.parametrize(
    "name",
    ["games105__walk60.bvh", "bandai__dataset-1_bow_normal_001.bvh", "cmu-cgspeed__01_01.bvh", "games105__idle.bvh"],
)
def test_goals_where_the_feet_already_are_change_nothing(name):
    """Nothing to correct, nothing changed: straight stance legs, knees bending backwards against the hinge
    and all, with or without moving the root."""
    motion, body, scene = load(name)
    contacts = detect_contacts(motion, body, scene)
    world_rot, _ = fk(motion)
    points = world_positions(motion, end_sites=True)
    targets = {
        foot: FootTargets(contacts.point(f"{foot}_heel") | contacts.point(f"{foot}_toe"), points[:, leg.end], world_rot[:, leg.end])
        for foot, leg in zip(("left", "right"), body.legs)
    }
    for move_root in (True, False):
        result = plant_feet(motion, body=body, targets=targets, move_root=move_root)
        assert result.solved.any() and not result.unreachable.any()
        assert not result.root_offset.any()
        assert np.abs(world_positions(result.motion, end_sites=True) - points).max() <= 1e-9 * scene.height
        assert np.array_equal(result.motion.translations, motion.translations)


def test_plants_hold_the_ground_position_and_the_foot_only_where_it_lies_flat():
    """Where the heel touches (before it rolls off) a plant holds the ankle's ground position; its height and
    tilt are held where the foot lies flat and the plant is not released, and are the source's at the plant's
    released ends — so a release lowers nothing."""
    motion, body, scene = load("bandai__dataset-1_walk_normal_001.bvh")
    contacts = detect_contacts(motion, body, scene)
    signals = foot_signals(motion, body, scene)
    goals = pin_targets(motion, contacts, body, signals=signals)
    world_rot, world_pos = fk(motion)
    clearance = signals.clearance
    taper = round(PlantSettings().tilt_taper * motion.fps)
    for foot, leg in zip(("left", "right"), body.legs):
        goal = goals[foot]
        assert goal.clock is not None and np.all(np.diff(goal.clock) > 0)
        for start, stop in contacts.intervals()[f"{foot}_heel"]:
            held = scene.ground(goal.positions[start : start + max(1, (stop - start) // 2)])
            assert np.ptp(held, axis=0).max() < 1e-9 * scene.height
        for start, stop in intervals(goal.planted):
            for end in ([start] if start > 0 else []) + ([stop - 1] if stop < motion.num_frames else []):
                height = scene.height_of(goal.positions[end]) - scene.height_of(world_pos[end, leg.end])
                assert abs(height) < 1e-9 * scene.height
                tilt = quat_mul(goal.orientations[end], quat_conj(world_rot[end, leg.end]))
                assert np.abs(tilt[[1, 3]]).max() < 1e-9  # a turn about +Y at most
            if stop - start > 2 * taper + 4:  # the middle of a long plant: flat, held at one height
                middle = slice(start + taper + 1, stop - taper - 1)
                side = 2 * (foot == "right")
                flat = flat_weights(clearance[middle, side : side + 2], PlantSettings().flat_clearance) == 1.0
                if flat.sum() > 1:
                    assert np.ptp(scene.height_of(goal.positions[middle][flat])) < 1e-9 * scene.height


def test_a_foot_turning_on_its_toe_holds_the_toe_and_turns_as_captured():
    """LaFAN1's test2 turns its left foot about 180° on the ball (frames 3113-3194), the heel hovering 1-4 cm up
    and its contact flickering: the plant holds the toe, not a heel spot the foot swings about, and its goal's
    heading stays within the eased turn of the source's however the flat hold varies (it once swung the heel
    by 5-7 cm per frame). A walk's plants hold their heels as before."""
    motion = read_bvh(shared("lafan1-skeleton__bvhTools_test2.bvh"))
    character = Character.of(motion)
    scene, leg = character.scene, character.body("test").legs[0]
    contacts = detect_contacts(motion, character=character)
    signals = foot_signals(motion, character=character)
    pose = WorldPose.of(motion)
    settings = PlantSettings()
    heel, toe = contacts.foot_points(0).T
    start, stop = next((a, b) for a, b in intervals(heel | toe) if a <= 3150 < b)
    span = slice(start, stop)
    ankle, tip = pose.points[span, leg.end], pose.points[span, leg.tip]
    clearance = signals.clearance[span, :2]
    held_heel = heel[span] & ~on_toe(clearance, settings.roll_clearance)
    assert turns_on_toe(ankle, tip, (held_heel, toe[span]), scene, settings)
    goal = pin_targets(motion, contacts, character=character, signals=signals)["left"]
    goal_tip = goal.positions[span] + quat_rotate(goal.orientations[span],
                                                  quat_rotate(quat_conj(pose.rotations[span, leg.end]), tip - ankle))
    toe_frames = toe[span]
    assert np.ptp(scene.ground(goal_tip[toe_frames]), axis=0).max() < 1e-6 * scene.height  # the toe is held
    source_heading = scene.headings(tip - ankle)
    goal_heading = scene.headings(goal_tip - goal.positions[span])
    turn = np.angle(np.exp(1j * (goal_heading - source_heading)))
    assert np.abs(turn).max() <= settings.max_turn + 1e-9
    cleaned = segue.cleanup(motion, contacts, character=character)
    heel_point = character.contact_points[0]
    steps = [np.linalg.norm(np.diff(scene.ground(p[span, heel_point]), axis=0), axis=-1).max()
             for p in (pose.points, WorldPose.of(cleaned).points)]
    assert steps[1] <= steps[0] + 0.005 * scene.height  # the heel swings as captured, with no jumps of its own
    walk = read_bvh(shared("bandai__dataset-1_walk_normal_001.bvh"))
    walk_character = Character.of(walk)
    walk_contacts = detect_contacts(walk, character=walk_character)
    walk_pose, walk_leg = WorldPose.of(walk), walk_character.body("test").legs[0]
    walk_signals = foot_signals(walk, character=walk_character)
    heel, toe = walk_contacts.foot_points(0).T
    for a, b in intervals(heel | toe):
        held_heel = heel[a:b] & ~on_toe(walk_signals.clearance[a:b, :2], settings.roll_clearance)
        assert not turns_on_toe(walk_pose.points[a:b, walk_leg.end], walk_pose.points[a:b, walk_leg.tip],
                                (held_heel, toe[a:b]), walk_character.scene, settings)


def test_plants_without_foot_signals_hold_the_whole_foot():
    """Without the clearances of a captured foot (the support feet of new frames) a plant holds the ankle's
    position and the foot's orientation constant over all its frames, and its targets carry no swing clock."""
    motion, body, scene = load("bandai__dataset-1_walk_normal_001.bvh")
    contacts = detect_contacts(motion, body, scene)
    goals = pin_targets(motion, Contacts.from_feet(np.stack((contacts.left, contacts.right), axis=1)), body)
    for foot in ("left", "right"):
        goal = goals[foot]
        assert goal.clock is None
        for start, stop in intervals(goal.planted):
            assert np.ptp(goal.positions[start:stop], axis=0).max() == 0.0
            assert rotation_angle(goal.orientations[start:stop], goal.orientations[start]).max() < 1e-12


def test_bad_targets_are_refused():
    motion, body, _ = load("games105__walk60.bvh")
    count = motion.num_frames
    with pytest.raises(ValueError, match="positions must be shaped"):
        FootTargets(np.zeros(count, dtype=bool), np.zeros((count, 2)))
    with pytest.raises(ValueError, match="no contacts or targets for the left and right foot"):
        plant_feet(motion, body=body)
    with pytest.raises(ValueError, match="'middle'"):
        plant_feet(motion, Contacts.none(count), body, targets={"middle": None})
    planted = np.zeros(count, dtype=bool)
    planted[5] = True
    positions = np.zeros((count, 3))
    positions[5] = np.nan
    with pytest.raises(ValueError, match="left foot targets: frame 5 is not finite"):
        plant_feet(motion, Contacts.none(count), body, targets={"left": FootTargets(planted, positions)})
    with pytest.raises(ValueError, match="contacts cover 3 frames"):
        plant_feet(motion, Contacts.none(3), body)


# --- cleanup on real clips -----------------------------------------------------------------------------------------


# Clips on which the cleanup leaves more than a quarter of the input's foot skate during all contact frames, with
# the share it does leave (docs/contacts.md, *Where the quarter is missed*): the rest lies on contact frames whose
# point is lifting off or landing, which the cleanup leaves as captured (Mixamo's heel point is the ankle joint,
# 11 cm above the toe: a heel rolling off about the resting toe moves it forward); on resting points both are
# within the quarter.
ALL_CONTACTS_EXCEPTIONS = {
    "mixamo-beta__jump.bvh": 0.36,
    "mixamo-beta__left_turn_90.bvh": 0.41,
}


def check_cleanup_goals(motion: segue.Motion, all_contacts_share: float = 0.25) -> None:
    """Issue 14's goals of a cleanup, against the input (the truth) on the same contacts and character: skating
    ratio at most the input's + 0.01; foot skate during all contact frames at most ``all_contacts_share`` of the
    input's (a quarter but on :data:`ALL_CONTACTS_EXCEPTIONS`), and of resting contact points at most a quarter;
    mean jerk at most 1.15× the input's; bone lengths and the skeleton exact; and a released foot, near the floor
    off its contacts, never lowered below its captured height by more than 1 % of the body height (the old
    cleanup lowered it by 2–5 %)."""
    character = Character.of(motion)
    contacts = detect_contacts(motion, character=character)
    cleaned = segue.cleanup(motion, contacts, character=character)
    report = measure_before_after(motion, cleaned, contacts, character=character,
                                  sections=["foot_skate", "skating", "jerk", "bones"])
    before, after = report["before"], report["after"]
    assert after["skating"]["ratio"] <= before["skating"]["ratio"] + 0.01
    for reading, share in (("resting", 0.25), ("all", all_contacts_share)):
        assert after["foot_skate"][reading]["mean"] <= share * before["foot_skate"][reading]["mean"]
    assert after["jerk"]["mean_per_s3"] <= (1 + JERK_TOLERANCE) * before["jerk"]["mean_per_s3"]
    assert after["bones"]["max_drift"] <= before["bones"]["max_drift"] + 1e-12  # body heights
    assert cleaned.skeleton is motion.skeleton
    joints = bone_joints(motion.skeleton)
    lengths = [np.linalg.norm(p[:, joints] - p[:, motion.skeleton.parents[joints]], axis=-1)
               for p in (world_positions(motion), world_positions(cleaned))]
    assert np.abs(lengths[1] - lengths[0]).max() <= 1e-12 * character.scene.height  # every bone on every frame
    source = prepare(motion, contacts=contacts, character=character).signals.clearance
    edited = prepare(cleaned, contacts=contacts, character=character, reference=motion).signals.clearance
    released = ~contacts.array & (source < 0.1 / 1.7)
    assert not released.any() or (edited - source)[released].min() > -0.01


@pytest.mark.parametrize("name", ["cmu-cgspeed__walk", "games105__walk60", "games105__run_forward"])
def test_cleanup_meets_its_goals_on_the_bundled_clips(name):
    motion = read_bvh(bundled_path(name))
    assert measure(motion, sections=["foot_skate"])["foot_skate"]["resting"]["mean"] > 1e-4  # skate to remove
    check_cleanup_goals(motion)


@pytest.mark.parametrize("path", corpus_params(include_odd=False, humans_only=True))
def test_cleanup_meets_its_goals_on_every_shared_clip(path):
    check_cleanup_goals(read_bvh(path), ALL_CONTACTS_EXCEPTIONS.get(path.name, 0.25))


def test_a_foot_off_its_plant_follows_the_body_on_the_ground_only():
    """The left foot held half a body height down pulls the body down; the right foot, planted nowhere, keeps
    its captured height and moves with the body in the ground plane only."""
    motion, body, scene = load("bandai__dataset-1_walk_normal_001.bvh")
    positions, _ = ankle_pose(motion, body.left_leg)
    planted = np.zeros(motion.num_frames, dtype=bool)
    planted[40:60] = True
    goal = np.where(planted[:, None], positions - 0.5 * scene.height * scene.up, 0.0)
    nothing = FootTargets(np.zeros(motion.num_frames, dtype=bool), np.zeros((motion.num_frames, 3)))
    result = plant_feet(motion, body=body, targets={"left": FootTargets(planted, goal), "right": nothing})
    moved = np.linalg.norm(result.root_offset, axis=-1) > 1e-6 * scene.height
    assert moved.sum() > 20 and np.abs(scene.height_of(result.root_offset[moved] + scene.floor)).max() > 0.1 * scene.height
    before, _ = ankle_pose(motion, body.right_leg)
    after, _ = ankle_pose(result.motion, body.right_leg)
    reachable = moved & ~result.unreachable[:, 1]
    assert np.abs(scene.height_of(after[reachable]) - scene.height_of(before[reachable])).max() < 1e-9 * scene.height
    follow = scene.horizontal(result.root_offset[reachable])
    assert np.abs(after[reachable] - before[reachable] - follow).max() < 1e-9 * scene.height


def test_frames_far_from_every_plant_are_unchanged():
    """Farther than the swing a release is spread over, and than 2.5 blends (the body's move), from every
    planted frame, the clip is kept bit for bit."""
    motion, body, scene = load("cmu-cgspeed__01_01.bvh")
    contacts = detect_contacts(motion, body, scene)
    settings = replace(PlantSettings(), blend_seconds=0.05, swing_seconds=0.1)
    cleaned = segue.cleanup(motion, contacts, body=body, scene=scene, settings=settings)
    frames = int(round(settings.blend_seconds * motion.fps))
    planted = contacts.left | contacts.right
    index = np.arange(motion.num_frames)
    planted_index = np.flatnonzero(planted)
    distance = np.abs(index[:, None] - planted_index[None, :]).min(axis=1)
    far = distance > max(2.5 * frames, settings.swing_seconds * motion.fps) + 1
    assert far.sum() > 100  # the middle of every flight phase
    assert np.array_equal(cleaned.rotations[far], motion.rotations[far])
    assert np.array_equal(cleaned.translations[far], motion.translations[far])
    near = (distance > 0) & (distance <= frames)
    assert not np.array_equal(cleaned.rotations[near], motion.rotations[near])


def test_cleanup_of_a_standing_clip_moves_feet_only_by_the_slip():
    motion, body, scene = load("games105__idle.bvh")
    contacts = detect_contacts(motion, body, scene)
    assert contacts.double_support.all()
    result = plant_feet(motion, contacts, body)
    before, after = world_positions(motion, end_sites=True), world_positions(result.motion, end_sites=True)
    for leg in body.legs:
        ankle = before[:, leg.end]
        slip = np.linalg.norm(np.ptp(ankle, axis=0))  # the source's own drift: no farther than across it
        assert np.linalg.norm(after[:, leg.end] - ankle, axis=-1).max() <= slip + 1e-9 * scene.height
    # The body sinks a little at most: the slip plus the straight margin of a straight leg (a few millimetres).
    assert np.abs(result.root_offset).max() < 0.004 * scene.height


def test_settings_and_the_character_stand_for_the_keywords():
    """``settings=`` and ``character=`` give what ``blend``, ``reach_margin`` and ``body``/``scene`` give."""
    motion = read_bvh(bundled_path("games105__walk60"))
    body = find_body_map(motion.skeleton)
    scene = infer_scene(motion, body)
    character = Character.of(motion)
    quick = replace(PlantSettings(), blend_seconds=0.05)
    by_settings = segue.cleanup(motion, character=character, settings=quick)
    by_keyword = segue.cleanup(motion, body=body, scene=scene, blend=0.05)
    assert np.array_equal(by_settings.rotations, by_keyword.rotations)
    assert np.array_equal(by_settings.translations, by_keyword.translations)
    default = segue.cleanup(motion, character=character)
    assert not np.array_equal(by_settings.rotations, default.rotations)
    contacts = detect_contacts(motion, character=character)
    firm = replace(PlantSettings(), reach_margin=0.03, limb=replace(LimbSettings(), reach_margin=1e-4))
    planted = plant_feet(motion, contacts, character=character, settings=firm)
    with pytest.raises(ValueError, match="reach_margin must lie in"):
        replace(LimbSettings(), softness=0.6)
    again = plant_feet(motion, contacts, body, reach_margin=0.03, settings=replace(PlantSettings(), limb=firm.limb))
    assert np.array_equal(planted.motion.rotations, again.motion.rotations)
    assert np.array_equal(planted.root_offset, again.root_offset)
    targets = pin_targets(motion, contacts, character=character)
    assert all(np.array_equal(targets[f].positions, pin_targets(motion, contacts, body)[f].positions) for f in targets)


# --- command line --------------------------------------------------------------------------------------------------


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.run([sys.executable, "-m", "segue", *map(str, args)], capture_output=True, text=True, env=env)


def test_cli_cleanup_writes_the_same_layout_and_a_report(tmp_path):
    from segue.data import bundled_path

    clip = bundled_path("games105__walk60")
    out, report = tmp_path / "clean.bvh", tmp_path / "report.json"
    done = run_cli("cleanup", clip, "-o", out, "--report-json", report)
    assert done.returncode == 0, done.stderr
    source, cleaned = read_bvh(clip), read_bvh(out)
    assert cleaned.skeleton.names == source.skeleton.names
    assert cleaned.skeleton.channels == source.skeleton.channels
    assert np.array_equal(cleaned.skeleton.offsets, source.skeleton.offsets)
    data = json.loads(report.read_text())
    skate = [data[when]["foot_skate"]["resting"]["mean"] for when in ("before", "after")]
    assert skate[1] < 0.25 * skate[0]
    assert data["after"]["skating"]["ratio"] <= data["before"]["skating"]["ratio"] + 0.01
    assert "skating ratio" in done.stdout and "resting" in done.stdout
    # The written file, measured against the source's contacts and levels, as the report says.
    body = find_body_map(source.skeleton)
    scene = infer_scene(source, body)
    again = measure(cleaned, contacts=detect_contacts(source, body, scene), body=body, scene=scene, reference=source)
    assert again["foot_skate"]["resting"]["mean"] == pytest.approx(skate[1], rel=0.02)  # BVH text: 6 digits


def test_cli_cleanup_takes_a_contacts_file(tmp_path):
    from segue.data import bundled_path

    clip = bundled_path("games105__walk60")
    motion = read_bvh(clip)
    masks = np.zeros((motion.num_frames, 4), dtype=bool)
    masks[40:74, :2] = True
    contacts_path = tmp_path / "left.json"
    write_contacts(Contacts.from_array(masks), contacts_path)
    out, report = tmp_path / "clean.bvh", tmp_path / "report.json"
    done = run_cli("cleanup", clip, "-o", out, "--contacts", contacts_path, "--report-json", report)
    assert done.returncode == 0, done.stderr
    data = json.loads(report.read_text())
    assert data["before"]["contacts"]["source"] == "given"
    assert data["before"]["contacts"]["right_heel"]["frames"] == 0
    assert data["after"]["foot_skate"]["left_heel"]["mean"] < 0.25 * data["before"]["foot_skate"]["left_heel"]["mean"]
    assert data["after"]["foot_skate"]["right_heel"]["pairs"] == 0


def test_cli_cleanup_bad_input_is_one_line_and_exit_code_2(tmp_path):
    from segue.data import bundled_path

    clip = bundled_path("games105__walk60")
    bad_contacts = tmp_path / "bad.json"
    bad_contacts.write_text('{"left": [[0, 9999]]}')
    cases = [
        (["cleanup", tmp_path / "missing.bvh", "-o", tmp_path / "o.bvh"], "missing.bvh"),
        (["cleanup", clip, "-o", clip], "refusing to overwrite"),
        (["cleanup", clip, "-o", tmp_path / "o.bvh", "--contacts", bad_contacts], "bad.json"),
        (["cleanup", clip, "-o", tmp_path / "o.bvh", "--contacts", tmp_path / "none.json"], "none.json"),
        (["cleanup", clip, "-o", tmp_path / "o.bvh", "--report-json", clip], "refusing to overwrite"),
        (["cleanup", clip, "-o", tmp_path / "o.bvh", "--blend", "-1"], "blend"),
    ]
    runner = CliRunner()
    for args, needle in cases:
        done = runner.invoke(app, [str(a) for a in args])
        assert done.exit_code == 2, (args, done.stderr)
        assert done.stderr.count("\n") == 1 and needle in done.stderr, (args, done.stderr)
    assert not (tmp_path / "o.bvh").exists()

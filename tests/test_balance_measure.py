"""The balance measure: soles, sole contacts, the whole-body zero moment point, support hulls and distances,
against analytic results, finite differences, point clouds, Qhull and captured clips."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from segue import read_bvh
from segue.balance.settings import ZmpSettings
from segue.balance.support import convex_polygons, signed_distance, within_frames
from segue.balance.zmp import GRAVITY, cart_table_zmp, pose_zmp, whole_body_zmp
from segue.character.character import Character
from segue.character.scene import Scene
from segue.character.segments import second_moments
from segue.character.settings import SoleSettings
from segue.character.sole import HEEL_PART, TOE_PART
from segue.data import bundled_path
from segue.feet.detection import detect_contacts, sole_contacts
from segue.kinematics.com import segment_positions
from segue.kinematics.derivatives import low_pass_derivatives
from segue.kinematics.forward import WorldPose
from segue.metrics.measure import balance_section, balance_signals, prepare
from segue.model.contacts import Contacts
from segue.model.intervals import intervals
from segue.model.motion import Motion
from segue.model.rotation import quat_from_axis_angle, quat_mul, quat_rotate

from .conftest import shared

UP = np.array([0.0, 0.0, 1.0])
SCENE = Scene(2, 1.0, 0.0, 1.7, "m", np.array([1.0, 0.0, 0.0]))
#: no filter (a cut-off above the Nyquist frequency: central differences of the raw values), and two filters.
SETTINGS = {"none": ZmpSettings(cutoff=1e9, min_load=-np.inf), "4 Hz": ZmpSettings(min_load=-np.inf),
            "8 Hz": ZmpSettings(cutoff=8.0, min_load=-np.inf)}


def bundled(name: str) -> Motion:
    return read_bvh(bundled_path(name))


def still_rotations(frames: int, segments: int) -> np.ndarray:
    return np.broadcast_to([1.0, 0.0, 0.0, 0.0], (frames, segments, 4)).copy()


def cloud_of(moments: np.ndarray) -> np.ndarray:
    """Offsets ``(6, 3)`` of six equal point masses of total mass 1 whose second moment is ``moments (3, 3)``:
    ``±√3 σ_k e_k`` along its eigenvectors, ``σ_k²`` the eigenvalues."""
    values, vectors = np.linalg.eigh(moments)
    arms = vectors * np.sqrt(3.0 * np.maximum(values, 0.0))
    return np.concatenate((arms.T, -arms.T))


# --- the whole-body ZMP on toys with a known answer ---------------------------------------------------------


@pytest.mark.parametrize("name", SETTINGS)
def test_a_still_body_has_its_zmp_under_its_com(name):
    rng = np.random.default_rng(0)
    positions = np.broadcast_to(rng.normal(size=(5, 3)) + [0, 0, 1.0], (50, 5, 3))
    mass = rng.uniform(1, 3, size=5)
    result = whole_body_zmp(positions, still_rotations(50, 5), mass, None, 30.0, SCENE, SETTINGS[name])
    com = mass @ positions[0] / mass.sum()
    assert np.allclose(result.zmp, com[:2], atol=1e-9)
    assert np.allclose(result.load, 1.0, atol=1e-9)


@pytest.mark.parametrize("name", SETTINGS)
def test_a_mass_accelerating_sideways_has_the_cart_table_zmp(name):
    """A point mass at height h accelerating at a: p = x − (h / g) a, exact for a quadratic path away from the
    ends (the zero-phase Butterworth filter is maximally flat: it keeps a quadratic)."""
    fps, a, h = 60.0, np.array([1.5, -0.8, 0.0]), 0.9
    t = np.arange(240) / fps
    path = np.array([0.2, 0.1, h]) + np.outer(t, [0.5, 0.3, 0.0]) + 0.5 * np.outer(t**2, a)
    expected = path[:, :2] - h / GRAVITY * a[:2]
    inner = slice(60, -60)
    for result in (whole_body_zmp(path[:, None], None, np.ones(1), None, fps, SCENE, SETTINGS[name]),
                   cart_table_zmp(path, fps, SCENE, SETTINGS[name])):
        assert np.allclose(result.zmp[inner], expected[inner], atol=1e-6)


def test_vertical_acceleration_scales_the_load_and_a_falling_body_has_no_zmp():
    fps = 100.0
    t = np.arange(300) / fps
    lifted = np.stack((0.3 + 0 * t, 0 * t, 1.0 + t**2), axis=1)  # z̈ = 2 m/s²
    result = whole_body_zmp(lifted[:, None], None, np.ones(1), None, fps, SCENE, SETTINGS["none"])
    assert np.allclose(result.load, (GRAVITY + 2.0) / GRAVITY) and np.allclose(result.zmp[:, 0], 0.3)
    falling = np.stack((0 * t, 0 * t, 10.0 - 0.5 * GRAVITY * t**2), axis=1)
    result = whole_body_zmp(falling[:, None], None, np.ones(1), None, fps, SCENE, ZmpSettings(cutoff=1e9))
    assert np.allclose(result.load, 0.0, atol=1e-9) and not result.defined.any()


@pytest.mark.parametrize("name", SETTINGS)
def test_a_segment_spun_up_shifts_the_zmp_by_i_alpha_over_mg(name):
    """A rod spun up about the horizontal x axis through its COM (θ = ½ α t²): the ground supplies the torque
    I α about x, so the ZMP lies I α / (M g) along +y of the COM (to 5 %: the filters smooth the rotation matrices'
    entries, chirps that speed up)."""
    fps, alpha, mass, length = 120.0, 1.0, 4.0, 0.8
    t = np.arange(360) / fps
    rotations = quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), 0.5 * alpha * t**2)[:, None]
    positions = np.broadcast_to([0.1, 0.2, 1.0], (len(t), 1, 3))
    moments = second_moments(np.array([mass]), np.array([length]), np.array([[0.3, 0.3, 0.1]]), np.eye(3)[None])
    result = whole_body_zmp(positions, rotations, np.array([mass]), moments, fps, SCENE, SETTINGS[name])
    shift = mass * (0.3 * length) ** 2 * alpha / (mass * GRAVITY)
    inner = slice(60, -60)
    assert np.allclose(result.zmp[inner, 1], 0.2 + shift, atol=0.05 * shift)
    assert np.allclose(result.zmp[inner, 0], 0.1, atol=1e-9)
    without = whole_body_zmp(positions, rotations, np.array([mass]), moments, fps, SCENE,
                             ZmpSettings(inertia=False, min_load=-np.inf))
    assert np.allclose(without.zmp[:, 1], 0.2)


def test_the_gyroscopic_term_of_a_tumbling_body_is_omega_cross_i_omega():
    """Constant angular velocity off the principal axes: L̇ = ω × I ω (no ω̇) against the analytic value; the
    ZMP's shift is u × L̇ / (M g)."""
    fps = 2000.0
    t = np.arange(400) / fps
    omega = np.array([2.0, 1.0, 0.5])
    turns = Rotation.from_rotvec(np.outer(t, omega))
    rotations = turns.as_quat(scalar_first=True)[:, None]
    mass = np.array([2.0])
    moments = second_moments(mass, np.array([1.0]), np.array([[0.4, 0.3, 0.1]]), np.eye(3)[None])
    inertia = np.trace(moments[0]) * np.eye(3) - moments[0]
    positions = np.zeros((len(t), 1, 3)) + [0, 0, 1.0]
    result = whole_body_zmp(positions, rotations, mass, moments, fps, SCENE, SETTINGS["none"])
    for k in (100, 200, 300):
        r = turns[k].as_matrix()
        rate = np.cross(omega, r @ inertia @ r.T @ omega)
        assert np.allclose(result.zmp[k], np.cross(UP, rate)[:2] / (mass[0] * GRAVITY), atol=2e-6)


def tumbling_segments(frames: int, fps: float):
    """Two rigid segments moving and tumbling along smooth paths: positions ``(F, 2, 3)``, rotations ``(F, 2, 4)``,
    masses ``(2,)``, second moments ``(2, 3, 3)`` (de Leva's thigh and forearm: physical bodies)."""
    rng = np.random.default_rng(3)
    t = np.arange(frames) / fps
    mass = np.array([3.0, 1.5])
    axes = Rotation.random(2, random_state=4).as_matrix()
    moments = second_moments(mass, np.array([0.5, 0.3]), np.array([[0.329, 0.329, 0.149], [0.276, 0.265, 0.121]]),
                             axes)
    rotvec = np.sin(2 * np.pi * rng.uniform(0.3, 1.5, size=(2, 3))[None] * t[:, None, None]) * 1.2
    rotations = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_quat(scalar_first=True).reshape(frames, 2, 4)
    positions = np.array([[0, 0, 1.0], [0.2, 0.1, 0.5]]) + 0.2 * np.sin(
        2 * np.pi * rng.uniform(0.2, 1.0, size=(2, 3))[None] * t[:, None, None])
    return positions, rotations, mass, moments


def as_point_clouds(positions, rotations, mass, moments):
    """Each segment as six point masses with its second moment, moved by its rotations: ``(F, 6 S, 3)``,
    ``(6 S,)`` (a body without angular terms at all)."""
    clouds = np.stack([cloud_of(m / total) for m, total in zip(moments, mass)])  # (S, 6, 3)
    cloud = positions[:, :, None] + quat_rotate(rotations[:, :, None], clouds)
    return cloud.reshape(len(positions), -1, 3), np.repeat(mass / 6.0, 6)


def test_rigid_segments_have_the_zmp_of_their_point_clouds():
    """Second computation: the same segments as point clouds (linear momentum only) give the same ZMP, with and
    without the filter (linear in the positions)."""
    positions, rotations, mass, moments = tumbling_segments(180, 60.0)
    cloud, cloud_mass = as_point_clouds(positions, rotations, mass, moments)
    for settings in SETTINGS.values():
        rigid = whole_body_zmp(positions, rotations, mass, moments, 60.0, SCENE, settings)
        points = whole_body_zmp(cloud, still_rotations(*cloud.shape[:2]), cloud_mass, None, 60.0, SCENE, settings)
        assert np.allclose(rigid.zmp, points.zmp, atol=1e-9)
        assert np.allclose(rigid.load, points.load, atol=1e-12)


def test_no_horizontal_moment_about_the_zmp_by_finite_differences():
    """Independent reference: the ground reaction's moment about the computed ZMP has no horizontal part, with
    the accelerations and the angular momenta of the point clouds by finite differences, frame by frame."""
    fps = 100.0
    positions, rotations, mass, moments = tumbling_segments(120, fps)
    cloud, cloud_mass = as_point_clouds(positions, rotations, mass, moments)
    result = whole_body_zmp(positions, rotations, mass, moments, fps, SCENE, SETTINGS["none"])
    for k in range(1, len(cloud) - 1):
        acceleration = (cloud[k + 1] - 2 * cloud[k] + cloud[k - 1]) * fps**2
        force = cloud_mass[:, None] * (acceleration + GRAVITY * UP)
        zmp = np.append(result.zmp[k], 0.0)
        assert np.allclose(np.cross(cloud[k] - zmp, force).sum(axis=0)[:2], 0.0, atol=1e-9)


# --- the filter ---------------------------------------------------------------------------------------------


def test_the_filter_keeps_a_slow_sine_and_its_derivatives():
    fps = 30.0
    t = np.arange(300) / fps
    x = np.sin(2 * np.pi * t)
    _, velocity, acceleration = low_pass_derivatives(x, fps, 6.0)
    inner = slice(30, -30)
    scale = (2 * np.pi) ** 2
    assert np.max(np.abs(acceleration[inner] + scale * x[inner])) < 0.03 * scale
    assert np.max(np.abs(velocity[inner] - 2 * np.pi * np.cos(2 * np.pi * t[inner]))) < 0.03 * 2 * np.pi


def test_the_filter_removes_what_lies_above_its_cutoff():
    """25 Hz through the zero-phase 6 Hz filter (4th order overall): attenuated to about (6/25)⁴."""
    fps = 120.0
    t = np.arange(1200) / fps
    smooth, _, _ = low_pass_derivatives(np.sin(2 * np.pi * 25.0 * t), fps, 6.0)
    assert np.max(np.abs(smooth[100:-100])) < 1.5 * (6.0 / 25.0) ** 4


# --- the support: hulls and distances -----------------------------------------------------------------------


def test_hulls_match_qhull_and_distances_match_brute_force():
    rng = np.random.default_rng(11)
    frames, count = 400, 16
    points = rng.normal(size=(frames, count, 2))
    active = rng.random((frames, count)) < 0.6
    active[:3] = False
    active[1, 4] = True  # one point
    active[2, [1, 2]] = True  # a segment
    points[3] = np.outer(np.arange(count), [1.0, 2.0])  # collinear points
    active[3] = True
    points[4, :] = 0.5  # coincident points
    active[4] = True
    polygons = convex_polygons(points, active)
    assert polygons.counts[:5].tolist() == [0, 1, 2, 2, 1]
    queries = rng.normal(size=(frames, 2)) * 1.2
    distance = signed_distance(polygons, queries)[0]
    for frame in range(5, frames):
        hull = points[frame, active[frame]][ConvexHull(points[frame, active[frame]]).vertices]
        mine = polygons.polygon(frame)
        assert len(mine) == len(hull)
        assert np.allclose(np.roll(mine, -int(np.argmin(np.linalg.norm(mine - hull[0], axis=1))), axis=0), hull)
        edges = [a + np.clip(np.dot(queries[frame] - a, b - a) / np.dot(b - a, b - a), 0, 1) * (b - a)
                 for a, b in zip(hull, np.roll(hull, -1, axis=0))]
        nearest = min(np.linalg.norm(queries[frame] - e) for e in edges)
        edge, offset = np.roll(hull, -1, axis=0) - hull, queries[frame] - hull
        inside = np.all(edge[:, 0] * offset[:, 1] - edge[:, 1] * offset[:, 0] >= 0)
        assert distance[frame] == pytest.approx(-nearest if inside else nearest, abs=1e-9)
    assert np.isnan(distance[0]) and np.isnan(signed_distance(polygons, np.full((frames, 2), np.nan))[0]).all()


def test_the_support_within_frames_holds_the_neighbours_points():
    points = np.arange(5 * 2 * 2, dtype=float).reshape(5, 2, 2)
    active = np.ones((5, 2), dtype=bool)
    spread, on = within_frames(points, active, 1)
    assert spread.shape == (5, 6, 2) and on.shape == (5, 6)
    assert np.array_equal(spread[2], points[1:4].reshape(6, 2)) and on[2].all()
    assert not on[0, :2].any() and on[0, 2:].all() and not on[-1, -2:].any()


# --- the soles and their contacts ---------------------------------------------------------------------------


def flat_frames(contacts: Contacts, side: int) -> np.ndarray:
    return contacts.foot_points(side).all(axis=1)


@pytest.mark.parametrize("name, from_end_site", [("bundled:games105__walk60", True),
                                                  ("bandai__dataset-1_walk_normal_001.bvh", False)])
def test_the_sole_takes_the_end_site_where_it_is_a_toe_tip_else_the_proportions(name, from_end_site):
    """GAMES-105's toe End Site is a plausible toe tip; Bandai's is of zero length and the tip comes from the
    proportions. On the frames a foot is flat, its heel lies 0.22 of the foot length behind the ankle and its sole
    points on the floor."""
    motion = bundled(name.split(":")[1]) if name.startswith("bundled:") else read_bvh(shared(name))
    character = Character.of(motion)
    sole, scene = character.sole, character.scene
    assert sole.tip_from_end_site.tolist() == [from_end_site] * 2
    pose = WorldPose.of(motion)
    points = sole.points(pose)
    contacts = sole_contacts(motion, character=character, pose=pose)
    settings = SoleSettings()
    for side, leg in enumerate(character.body_map.legs):
        flat = flat_frames(contacts, side)
        heel = points[flat, side, :2].mean(axis=1)
        behind = np.linalg.norm(scene.ground(heel - pose.points[flat, leg.end]), axis=-1) / scene.height
        assert np.median(behind) == pytest.approx(settings.heel_back * settings.foot_length, abs=0.002)
        width = np.linalg.norm(points[flat, side, 4] - points[flat, side, 5], axis=-1) / scene.height
        assert np.median(width) == pytest.approx(settings.width, rel=0.02)
        # The sole's plane is the foot's lowest point (ankle, toe, tip) of the frames it was fitted on.
        lowest = scene.height_of(points[flat, side]).min(axis=1)
        foot = [leg.end, leg.tip] + [p for p in range(pose.points.shape[1]) if p >= motion.skeleton.num_joints
                                     and motion.skeleton.end_site_parents[p - motion.skeleton.num_joints] == leg.tip]
        joints = scene.height_of(pose.points[flat][:, foot]).min(axis=1)
        assert np.percentile(np.abs(lowest - joints), 90) < 0.01 * scene.height


def test_sole_parts_bear_weight_by_their_contacts():
    motion = bundled("games105__idle")[:3]
    sole = Character.of(bundled("games105__idle")).sole
    contacts = Contacts.from_array([[True, False, False, True], [False, False, False, False], [True] * 4])
    active = sole.active(contacts)
    assert active[0, 0].tolist() == HEEL_PART.tolist() and active[0, 1].tolist() == TOE_PART.tolist()
    assert not active[1].any() and active[2].all()
    assert sole.points(WorldPose.of(motion)).shape == (3, 2, 8, 3)


def test_sole_contacts_find_double_support_and_a_foot_held_up():
    """A captured walk stands on both feet for about a third of its frames, which the ankle and toe contacts
    miss; a leg held up through a whole clip does not take its height for its rest."""
    from benchmarks.balance_measure import raise_leg

    walk = bundled("games105__walk60")
    soles, joints = sole_contacts(walk), detect_contacts(walk)
    assert soles.feet.any(axis=1).all()
    assert 0.25 < soles.double_support.mean() < 0.5 and joints.double_support.mean() < 0.1
    idle = bundled("games105__idle")
    raised = raise_leg(idle, Character.of(idle), side=0)
    found = sole_contacts(raised)
    assert not found.left.any() and found.right.all()


# --- captured clips -----------------------------------------------------------------------------------------


def segment_arrays(motion: Motion):
    character = Character.of(motion)
    body = character.segments()
    pose = WorldPose.of(motion)
    return character, body, segment_positions(body, pose.rotations, pose.positions), pose.rotations[:, body.joint]


@pytest.mark.parametrize("name", ["bundled:games105__walk60", "bandai__dataset-1_kick_normal_001.bvh"])
def test_on_captured_clips_the_segments_have_the_zmp_of_their_point_clouds(name):
    """The whole-body ZMP with de Leva's inertias equals that of every segment replaced by six point masses moved
    by the skeleton's world rotations (a computation without angular momentum), and the angular term is not
    negligible there."""
    motion = bundled(name.split(":")[1]) if name.startswith("bundled:") else read_bvh(shared(name))
    character, body, positions, rotations = segment_arrays(motion)
    scene, settings = character.scene, ZmpSettings(min_load=-np.inf)
    rigid = whole_body_zmp(positions, rotations, body.mass, body.moments, motion.fps, scene, settings)
    cloud, cloud_mass = as_point_clouds(positions, rotations, body.mass, body.moments)
    points = whole_body_zmp(cloud, still_rotations(*cloud.shape[:2]), cloud_mass, None, motion.fps, scene, settings)
    assert np.allclose(rigid.zmp, points.zmp, atol=1e-9 * scene.height)
    spinless = whole_body_zmp(positions, rotations, body.mass, None, motion.fps, scene, settings)
    assert np.max(np.linalg.norm(rigid.zmp - spinless.zmp, axis=1)) > 1e-3 * scene.height


@pytest.mark.parametrize("name", ["bundled:games105__walk60", "bundled:cmu-cgspeed__01_01",
                                  "bandai__dataset-1_kick_normal_001.bvh"])
@pytest.mark.parametrize("filtered", [False, True])
def test_on_captured_clips_no_horizontal_moment_about_the_zmp_by_finite_differences(name, filtered):
    """Independent reference on captured motion: every segment as six point masses moved by the skeleton's world
    rotations, those points (low-passed by scipy's ``filtfilt`` directly, for the filtered ZMP: the filter is
    linear, so it commutes with ``x + R d``) differentiated twice by central differences frame by frame; the
    ground reaction's moment about the computed whole-body ZMP has no horizontal part."""
    from scipy.signal import butter, filtfilt

    motion = bundled(name.split(":")[1]) if name.startswith("bundled:") else read_bvh(shared(name))
    motion = motion[:400]
    character, body, positions, rotations = segment_arrays(motion)
    scene, fps = character.scene, motion.fps
    settings = ZmpSettings(cutoff=4.0 if filtered else 1e9, min_load=-np.inf)
    result = whole_body_zmp(positions, rotations, body.mass, body.moments, fps, scene, settings)
    cloud, cloud_mass = as_point_clouds(positions, rotations, body.mass, body.moments)
    if filtered:
        b, a = butter(2, 4.0 / (0.5 * fps))
        cloud = filtfilt(b, a, cloud, axis=0)
    gravity, up = GRAVITY / scene.metres_per_unit, scene.up
    acceleration = (cloud[2:] - 2 * cloud[1:-1] + cloud[:-2]) * fps**2
    force = cloud_mass[:, None] * (acceleration + gravity * up)
    inner = result.zmp[1:-1]
    # The ZMP on the floor, in world coordinates: its ground coordinates on the ground axes, at the floor's height.
    world = np.zeros((len(inner), 3))
    world[:, list(scene.ground_axes)] = inner
    world += np.outer(scene.floor - world @ up, up)
    moment = np.cross(cloud[1:-1] - world[:, None], force).sum(axis=1)
    horizontal = moment - np.outer(moment @ up, up)
    weight = cloud_mass.sum() * gravity * scene.height
    assert np.allclose(scene.ground(world), inner, atol=1e-9 * scene.height)
    assert np.max(np.linalg.norm(horizontal, axis=1)) < 1e-9 * weight


def test_a_jump_falls_at_g_and_its_flights_are_counted_apart():
    """CMU 01_01's jumps: where no sole part is in contact the COM falls at g (within 10 %), those frames are
    the balance section's flight frames, and the ZMP is undefined on them (no load)."""
    motion = bundled("cmu-cgspeed__01_01")
    clip = prepare(motion)
    signals = balance_signals(clip)
    section = balance_section(clip)
    scene = clip.scene
    flights = [(a, b) for a, b in intervals(~signals.supported) if b - a >= 0.2 * motion.fps]
    assert len(flights) >= 6
    acceleration = low_pass_derivatives(signals.com, motion.fps, 4.0)[2] @ scene.up
    gravity = GRAVITY / scene.metres_per_unit
    for a, b in flights:
        inner = slice(a + int(0.03 * motion.fps), b - int(0.03 * motion.fps))
        assert np.mean(acceleration[inner]) / gravity == pytest.approx(-1.0, abs=0.1)
        middle = slice(a + int(0.06 * motion.fps), b - int(0.06 * motion.fps))
        assert np.isnan(signals.zmp[middle]).all() and (signals.load[middle] < 0.5).all()
    assert section["flight_frames"] == int((~signals.supported).sum()) > 0
    assert section["zmp"]["frames"] + section["zmp"]["undefined"] == int(signals.supported.sum())
    assert section["zmp"]["beyond"]["0.03"] <= 0.06  # the clean capture reads balanced


def test_the_measure_does_not_change_when_a_clip_turns_and_moves_on_the_ground():
    """The LaFAN1 windows are clips turned about up and shifted on the ground: the measure stays."""
    motion = bundled("games105__walk60")
    character = Character.of(motion)
    scene = character.scene
    root = motion.skeleton.roots[0]
    turn = quat_from_axis_angle(scene.up, np.radians(37.0))
    rotations, translations = motion.rotations.copy(), motion.translations.copy()
    rotations[:, root] = quat_mul(turn, rotations[:, root])
    translations[:, root] = quat_rotate(turn, translations[:, root]) + scene.horizontal(np.array([0.7, 0.3, -1.1]))
    moved = motion.with_arrays(rotations=rotations, translations=translations)
    before, after = (balance_signals(prepare(m, character=character)) for m in (motion, moved))
    for name in ("com", "zmp"):
        assert np.allclose(after.distance[name], before.distance[name], atol=1e-9, equal_nan=True)
    assert np.allclose(after.near, before.near, atol=1e-9, equal_nan=True)


def test_the_section_reports_the_shares_beyond_each_tolerance():
    clip = prepare(bundled("games105__walk60"))
    signals = balance_signals(clip)
    section = balance_section(clip)
    for name in ("com", "zmp"):
        distance = signals.distance[name][~np.isnan(signals.distance[name])]
        for tolerance in (0.01, 0.02, 0.03):
            assert section[name]["beyond"][f"{tolerance:g}"] == pytest.approx(np.mean(distance > tolerance))
    near = signals.near[~np.isnan(signals.near)]
    assert section["zmp"]["beyond_near"]["0.03"] == pytest.approx(np.mean(near > 0.03))
    assert section["zmp"]["beyond_near"]["0.03"] <= section["zmp"]["beyond"]["0.03"]  # a larger support


def test_pose_zmp_forms_agree_on_a_still_pose():
    motion = bundled("games105__idle")
    still = motion.with_arrays(rotations=np.repeat(motion.rotations[100:101], 60, axis=0),
                               translations=np.repeat(motion.translations[100:101], 60, axis=0))
    character = Character.of(motion)
    body, pose = character.segments(), WorldPose.of(still)
    multibody = pose_zmp(pose, still.fps, body, character.scene)
    cart = pose_zmp(pose, still.fps, body, character.scene, "cart-table")
    assert np.allclose(multibody.zmp, cart.zmp, atol=1e-9 * character.height)
    with pytest.raises(ValueError, match="'table'"):
        pose_zmp(pose, still.fps, body, character.scene, "table")


def test_the_support_of_the_frames_around_a_frame_is_their_points_hull():
    """The polygons holding the support of the frames within a reach are the convex hulls of those frames'
    support points, as scipy's Qhull finds them (distances of points around the feet agree to 1e-5 of the
    points' spread), on a transition whose held feet repeat their sole points to within the limb IK's rounding
    (gift wrapping that told such near-duplicates apart missed its start and went round the hull again, up to
    209 vertices and 21 cm off) and on a captured walk."""
    from scipy.spatial import ConvexHull

    from segue import read_bvh, transition
    from segue.balance.support import SupportPolygons, all_support_points, pose_support_polygons
    from segue.data import bundled_path
    from segue.metrics.measure import prepare

    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = transition(walk, idle, length=60)
    for motion, contacts in ((result.motion, result.contacts), (walk, None)):
        clip = prepare(motion, contacts=contacts)
        reach = int(round(clip.settings.support_reach * motion.fps))
        around = pose_support_polygons(clip.character, clip.pose, clip.support_contacts, reach=reach)
        points, active = all_support_points(clip.character, clip.pose, clip.support_contacts)
        ground, active = within_frames(clip.character.scene.ground(points), active, reach)
        rng = np.random.default_rng(3)
        spread = np.ptp(ground[active], axis=0).max()
        checked = 0
        for frame in range(motion.num_frames):
            frame_points = ground[frame, active[frame]]
            if len(frame_points) < 3 or np.ptp(frame_points, axis=0).min() < 1e-3 * spread:
                continue
            hull = frame_points[ConvexHull(frame_points).vertices]
            reference = SupportPolygons(hull[None], np.array([len(hull)]))
            assert around.counts[frame] <= 2 * len(hull)
            queries = frame_points.mean(axis=0) + rng.normal(scale=0.2 * spread, size=(8, 2))
            ours = signed_distance(around[[frame] * 8], queries)[0]
            theirs = signed_distance(SupportPolygons(np.repeat(reference.vertices, 8, axis=0),
                                                     np.repeat(reference.counts, 8)), queries)[0]
            assert np.allclose(ours, theirs, atol=1e-4 * spread), frame
            checked += 1
        assert checked > motion.num_frames // 2

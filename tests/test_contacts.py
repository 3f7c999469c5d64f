"""Foot contacts: the run helpers, detection on synthetic and real clips, and the user file formats."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from segue import read_bvh, resample, world_positions
from segue.character import Character
from segue.character.bodymap import find_body_map, foot_points
from segue.character.scene import infer_scene
from segue.cli import app
from segue.data import bundled_path
from segue.feet.detection import detect_contacts, foot_signals
from segue.feet.settings import ContactSettings
from segue.io.contact_files import contacts_from_dict, read_contacts, write_contacts
from segue.model.contacts import CONTACT_POINTS, Contacts
from segue.model.intervals import close_gaps, drop_short, hysteresis, intervals, mask_from_intervals

from .conftest import shared
from .synthetic import HEIGHT, stick_motion, stick_scene

SRC = Path(__file__).resolve().parents[1] / "src"
GRAVITY = 9.81

WALKS = [
    "cmu-cgspeed__walk.bvh",
    "games105__walk60.bvh",
    "games105__walk_and_turn_left.bvh",
    "bandai__dataset-1_walk_normal_001.bvh",
    "bandai__dataset-2_walk_normal_001.bvh",
    "bandai__dataset-2_walk-turn-left_normal_001.bvh",
    "iclone-cmu__002_01.bvh",
]
STANDING = ["games105__idle.bvh", "mixamo-beta__idle.bvh", "bandai__dataset-1_bow_normal_001.bvh"]


def load(name: str):
    motion = read_bvh(shared(name))
    body = find_body_map(motion.skeleton)
    return motion, body, infer_scene(motion, body)


# --- run helpers ---------------------------------------------------------------------------------------------


@given(st.lists(st.booleans(), max_size=60))
def test_intervals_and_masks_round_trip(values):
    mask = np.array(values, dtype=bool)
    spans = intervals(mask)
    assert np.array_equal(mask_from_intervals(spans, len(mask)), mask)
    assert all(a < b for a, b in spans)
    assert all(b1 < a2 for (_, b1), (a2, _) in zip(spans, spans[1:]))  # runs are separated by a gap


def test_hysteresis_keeps_loose_runs_that_touch_a_strict_frame():
    loose = np.array([0, 1, 1, 1, 0, 1, 1, 0, 1, 1, 1, 1], dtype=bool)
    strict = np.array([0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 1], dtype=bool)
    assert intervals(hysteresis(strict, loose)) == [(1, 4), (8, 12)]


def test_close_gaps_and_drop_short():
    mask = mask_from_intervals([(0, 5), (7, 12), (20, 22), (30, 40)], 40)
    assert intervals(close_gaps(mask, 2)) == [(0, 12), (20, 22), (30, 40)]
    assert intervals(close_gaps(mask, 1)) == intervals(mask)
    assert intervals(drop_short(mask, 3)) == [(0, 5), (7, 12), (30, 40)]


def test_contacts_views():
    contacts = Contacts.from_array(np.array([[1, 0, 0, 0], [0, 1, 1, 0], [0, 0, 0, 0], [0, 0, 0, 1]], dtype=bool))
    assert contacts.left.tolist() == [True, True, False, False]
    assert contacts.right.tolist() == [False, True, False, True]
    assert contacts.double_support.tolist() == [False, True, False, False]
    assert contacts.flight.tolist() == [False, False, True, False]
    assert np.array_equal(contacts[1:3].array, contacts.array[1:3])
    with pytest.raises(KeyError, match="no contact point"):
        contacts.point("left_knee")


# --- detection on synthetic motion ---------------------------------------------------------------------------


def test_standing_figure_is_in_contact_and_lifted_or_sliding_figure_is_not():
    fps, frames = 60.0, 240
    path = np.tile([0.0, 0.95, 0.0], (frames, 1))
    path[60:120, 1] += 0.2 * HEIGHT  # lifted well above the floor
    t = np.arange(frames) / fps
    path[150:210, 2] += 0.6 * HEIGHT * (t[150:210] - t[150])  # sliding at 0.6 body heights per second
    path[210:, 2] = path[209, 2]
    contacts = detect_contacts(stick_motion(path, fps), scene=stick_scene())
    expected = np.ones(frames, dtype=bool)
    expected[60:120] = False
    expected[150:210] = False
    for name in CONTACT_POINTS:
        mask = contacts.point(name)
        # Everything away from the switches is decided; at the switches the speed filter smooths a few frames.
        decided = np.ones(frames, dtype=bool)
        for edge in (60, 120, 150, 210):
            decided[edge - 4 : edge + 4] = False
        assert np.array_equal(mask[decided], expected[decided]), name


def test_slow_drift_on_the_floor_stays_in_contact():
    fps, frames = 30.0, 90
    path = np.tile([0.0, 0.95, 0.0], (frames, 1))
    path[:, 0] += 0.05 * HEIGHT * np.arange(frames) / fps  # 0.05 body heights per second: below the threshold
    contacts = detect_contacts(stick_motion(path, fps), scene=stick_scene())
    assert contacts.array.all()


def test_detection_is_fps_aware():
    motion, body, scene = load("cmu-cgspeed__walk.bvh")
    slow = resample(motion, 30.0)
    fast = detect_contacts(motion, body, scene).array
    coarse = detect_contacts(slow, body, scene).array
    times = np.arange(slow.num_frames) / 30.0
    same_time = np.rint(times * motion.fps).astype(int)
    assert (coarse == fast[same_time]).mean() > 0.93


def test_thresholds_are_checked():
    motion = stick_motion(np.tile([0.0, 0.95, 0.0], (10, 1)))
    with pytest.raises(ValueError, match="height_exit"):
        detect_contacts(motion, scene=stick_scene(), height=0.05, height_exit=0.01)
    with pytest.raises(ValueError, match="speed_exit"):
        replace(ContactSettings(), speed=0.5)


def test_settings_and_the_character_stand_for_the_keywords():
    """``settings=`` and ``character=`` give what the keyword arguments and ``body``/``scene`` give; a longer
    shortest contact drops the short runs that the default keeps."""
    motion = read_bvh(bundled_path("games105__walk60"))
    body = find_body_map(motion.skeleton)
    scene = infer_scene(motion, body)
    character = Character.of(motion)
    default = detect_contacts(motion, body, scene)
    assert np.array_equal(detect_contacts(motion, character=character).array, default.array)
    strict = replace(ContactSettings(), height=0.015, min_duration=0.3)
    by_settings = detect_contacts(motion, character=character, settings=strict)
    assert np.array_equal(by_settings.array, detect_contacts(motion, body, scene, height=0.015, min_duration=0.3).array)
    shortest = int(np.ceil(0.3 * motion.fps - 1e-9))
    for spans in by_settings.intervals().values():
        inner = [stop - start for start, stop in spans if start > 0 and stop < motion.num_frames]
        assert all(length >= shortest for length in inner)
    assert not np.array_equal(by_settings.array, default.array)
    signals = foot_signals(motion, character=character, settings=replace(ContactSettings(), speed=0.1))
    assert np.array_equal(signals.clearance, foot_signals(motion, body, scene, slow=0.1).clearance)


# --- detection on real clips ---------------------------------------------------------------------------------


def plain_speed_and_height(motion, body, scene):
    """Unsmoothed horizontal speed (body heights/s, central differences) and height above the floor (body
    heights) of the four contact points: computed here independently of the detector's signals."""
    points = foot_points(body)
    index = [points[n] for n in CONTACT_POINTS]
    positions = world_positions(motion, end_sites=True)[:, index]
    ground = scene.ground(positions)
    speed = np.linalg.norm(np.gradient(ground, axis=0), axis=-1) * motion.fps / scene.height
    height = scene.height_of(positions) / scene.height
    return speed, height


@pytest.mark.parametrize("name", WALKS + STANDING + ["cmu-cgspeed__01_01.bvh", "bandai__dataset-1_kick_normal_001.bvh"])
def test_contact_points_are_slow_and_low(name):
    motion, body, scene = load(name)
    contacts = detect_contacts(motion, body, scene)
    speed, height = plain_speed_and_height(motion, body, scene)
    masks = contacts.array
    assert masks.any(axis=0).all(), "every point touches the ground at some time"
    for k, point in enumerate(CONTACT_POINTS):
        planted, moving = speed[masks[:, k], k], speed[~masks[:, k], k]
        assert np.median(planted) < 0.08, point
        assert np.percentile(planted, 95) < 0.4, point
        if moving.size > 0.2 * len(speed):
            assert np.median(moving) > 4 * np.median(planted), point
        # Near the lowest level the point reaches while slow (the ankle rests above the floor, the toe on it).
        rest = np.percentile(height[speed[:, k] < 0.15, k], 5)
        assert np.percentile(height[masks[:, k], k] - rest, 95) < 0.06, point


@pytest.mark.parametrize("name", WALKS)
def test_walks_alternate_single_support_and_never_fly(name):
    motion, body, scene = load(name)
    contacts = detect_contacts(motion, body, scene)
    assert contacts.flight.mean() < 0.03
    left_only = contacts.left & ~contacts.right
    right_only = contacts.right & ~contacts.left
    phases = sorted([(a, "L") for a, _ in intervals(left_only)] + [(a, "R") for a, _ in intervals(right_only)])
    sides = [side for _, side in phases]
    assert len(sides) >= 3, "a walk has steps"
    assert all(a != b for a, b in zip(sides, sides[1:])), f"single support does not alternate: {sides}"
    assert contacts.double_support.any()


@pytest.mark.parametrize("name", STANDING)
def test_standing_clips_keep_both_feet_down(name):
    motion, body, scene = load(name)
    contacts = detect_contacts(motion, body, scene)
    assert contacts.double_support.mean() > 0.95


def test_jump_flight_phases_are_ballistic_and_contact_free():
    motion, body, scene = load("cmu-cgspeed__01_01.bvh")
    contacts = detect_contacts(motion, body, scene)
    # Independently: frames where every foot point is well above the floor must have no contact.
    _, height = plain_speed_and_height(motion, body, scene)
    airborne = height.min(axis=1) > 0.1
    assert airborne.sum() > 0.05 * motion.num_frames
    assert not contacts.array[airborne].any()
    # Each detected flight phase longer than 0.25 s is a free fall: the pelvis height is a parabola with the
    # acceleration of gravity (metres by the scene's unit, CMU units here).
    pelvis = scene.to_metres(scene.height_of(world_positions(motion)[:, body.pelvis]))
    t = np.arange(motion.num_frames) / motion.fps
    flights = [(a, b) for a, b in intervals(contacts.flight) if b - a > 0.25 * motion.fps]
    assert len(flights) >= 4
    for a, b in flights:
        acceleration = 2 * np.polyfit(t[a:b], pelvis[a:b], 2)[0]
        assert acceleration == pytest.approx(-GRAVITY, rel=0.1), (a, b)


def test_running_has_flight_phases():
    motion, body, scene = load("games105__run_forward.bvh")
    contacts = detect_contacts(motion, body, scene)
    assert contacts.flight.any()
    assert not contacts.double_support.any()


# --- files -----------------------------------------------------------------------------------------------------


def some_contacts(frames=50) -> Contacts:
    rng = np.random.default_rng(3)
    return Contacts.from_array(rng.random((frames, 4)) < 0.5)


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_contacts_files_round_trip(tmp_path, suffix):
    contacts = some_contacts()
    path = tmp_path / f"c{suffix}"
    write_contacts(contacts, path)
    again = read_contacts(path, contacts.num_frames)
    assert np.array_equal(again.array, contacts.array)


def test_feet_keys_set_heel_and_toe(tmp_path):
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"left": [[2, 5]], "right_toe": [[0, 1], [8, 10]]}))
    contacts = read_contacts(path, 10)
    assert intervals(contacts.left_heel) == intervals(contacts.left_toe) == [(2, 5)]
    assert intervals(contacts.right_toe) == [(0, 1), (8, 10)]
    assert not contacts.right_heel.any()
    csv_path = tmp_path / "c.csv"
    csv_path.write_text("frame,right\n0,1\n1,0\n2,true\n")
    assert read_contacts(csv_path, 3).right_heel.tolist() == [True, False, True]


@pytest.mark.parametrize(
    "content, message",
    [
        ({"left_knee": [[0, 2]]}, "unknown contact point 'left_knee'"),
        ({"left": [[3, 2]]}, r"0 <= start < stop <= 10"),
        ({"left": [[0, 11]]}, r"0 <= start < stop <= 10"),
        ({"left": [[0.5, 2]]}, "whole frames"),
        ({"left": [0, 2]}, "not \\[start, stop\\]"),
        ({"frames": 12, "left": [[0, 2]]}, "written for 12 frames, the clip has 10"),
        ([1, 2], "expected an object"),
    ],
)
def test_bad_json_contacts_name_the_problem(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(content))
    with pytest.raises(ValueError, match=message) as caught:
        read_contacts(path, 10)
    assert str(path) in str(caught.value)


@pytest.mark.parametrize(
    "content, message",
    [
        ("left,right\n1,0\n", "'frame' column"),
        ("frame,left\n0,1\n1,2\n", "expected 0 or 1"),
        ("frame,left\n0,1\n0,1\n", "frame 0 is repeated"),
        ("frame,left\n0,1\n", "1 frame rows, the clip has 2"),
        ("frame,ankle\n0,1\n1,1\n", "unknown column 'ankle'"),
    ],
)
def test_bad_csv_contacts_name_the_problem(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(ValueError, match=message):
        read_contacts(path, 2)


def test_malformed_json_and_missing_file(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text("{left: [")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_contacts(path, 10)
    with pytest.raises(FileNotFoundError, match="no such contacts file"):
        read_contacts(tmp_path / "absent.json", 10)


def test_from_dict_matches_detection_format():
    contacts = some_contacts()
    assert np.array_equal(contacts_from_dict(contacts.as_dict(), contacts.num_frames).array, contacts.array)


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.run([sys.executable, "-m", "segue", *map(str, args)], capture_output=True, text=True, env=env)


def test_cli_contacts_writes_a_file_metrics_reads(tmp_path):
    from segue.data import bundled_path

    clip = bundled_path("games105__walk60")
    out = tmp_path / "walk.json"
    done = run_cli("contacts", clip, "-o", out)
    assert done.returncode == 0, done.stderr
    written = read_contacts(out, read_bvh(clip).num_frames)
    assert np.array_equal(written.array, detect_contacts(read_bvh(clip)).array)
    runner = CliRunner()
    done = runner.invoke(app, ["metrics", str(clip), "--contacts", str(out), "--json"])
    assert done.exit_code == 0, done.stderr
    assert json.loads(done.stdout)["contacts"]["source"] == "given"
    bad = tmp_path / "bad.json"
    bad.write_text('{"left": [[0, 100000]]}')
    done = runner.invoke(app, ["metrics", str(clip), "--contacts", str(bad)])
    assert done.exit_code == 2
    assert done.stderr.count("\n") == 1 and "bad.json" in done.stderr

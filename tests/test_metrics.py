"""Metrics against answers known in closed form on synthetic motion, and on real clips."""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from segue import read_bvh, world_positions
from segue.character import Character
from segue.character.scene import CM_PER_BODY_HEIGHT
from segue.cli import app
from segue.metrics import MeasureSettings, key_metric_rows, key_metrics, measure_before_after
from segue.metrics.measure import SECTIONS, measure, prepare, skate_steps
from segue.model.contacts import Contacts
from segue.model.motion import concatenate

from .conftest import shared
from .synthetic import HEIGHT, stick_motion, stick_scene

SRC = Path(__file__).resolve().parents[1] / "src"
SEAM_VELOCITY_FLOOR = MeasureSettings().seam_velocity_floor
SEAM_ACCELERATION_FLOOR = MeasureSettings().seam_acceleration_floor
STAND = np.array([0.0, 0.95, 0.0])


def all_down(frames: int) -> Contacts:
    return Contacts.from_array(np.ones((frames, 4), dtype=bool))


def report(motion, contacts=None, **kwargs):
    return measure(motion, contacts=contacts or all_down(motion.num_frames), scene=stick_scene(), **kwargs)


@pytest.mark.parametrize("speed", [0.2, 0.45])  # body heights per second, either side of 0.5/1.7
def test_constant_slide_has_known_skate(speed):
    fps, frames = 30.0, 40
    path = STAND + np.outer(np.arange(frames) / fps, [speed * HEIGHT, 0.0, 0.0])
    skate = report(stick_motion(path, fps))["foot_skate"]
    for point in ("left_heel", "right_toe", "all"):
        assert skate[point]["pairs"] == (frames - 1) * (4 if point == "all" else 1)
        assert skate[point]["mean"] == pytest.approx(speed / fps, rel=1e-9)
        assert skate[point]["max"] == pytest.approx(speed / fps, rel=1e-9)
        assert skate[point]["mean_per_s"] == pytest.approx(speed, rel=1e-9)
        assert skate[point]["mean_cm"] == pytest.approx(speed / fps * CM_PER_BODY_HEIGHT, rel=1e-9)
    assert skate["skate_ratio"] == (1.0 if speed > 0.5 / 1.7 else 0.0)


def test_skate_counts_only_pairs_in_contact():
    fps, frames = 30.0, 40
    path = STAND + np.outer(np.arange(frames) / fps, [0.3 * HEIGHT, 0.0, 0.0])
    masks = np.zeros((frames, 4), dtype=bool)
    masks[:10, 0] = True  # left heel: frames 0..9, nine pairs
    skate = report(stick_motion(path, fps), Contacts.from_array(masks))["foot_skate"]
    assert skate["left_heel"]["pairs"] == 9
    assert skate["right_heel"]["pairs"] == 0 and skate["right_heel"]["mean"] == 0.0
    assert skate["all"]["pairs"] == 9


def test_vertical_motion_is_not_skate():
    fps, frames = 30.0, 30
    path = STAND + np.outer(np.sin(np.arange(frames) / 3.0), [0.0, 0.01, 0.0])
    assert report(stick_motion(path, fps))["foot_skate"]["all"]["max"] == pytest.approx(0.0, abs=1e-15)


def test_floor_slide_is_a_flat_foot_moving_too_fast_for_a_contact():
    fps, frames = 30.0, 40
    time = np.arange(frames) / fps
    fast = STAND + np.outer(time, [1.0 * HEIGHT, 0.0, 0.0])  # 1 body height/s: above a contact's exit speed
    skate = measure(stick_motion(fast, fps), scene=stick_scene())["foot_skate"]
    assert skate["all"]["pairs"] == 0  # never in contact, so no skate ...
    slide = skate["floor_slide"]  # ... but both feet slide flat on the floor all along
    for foot in ("left", "right"):
        assert slide[foot]["pairs"] == frames - 1
        assert slide[foot]["total"] == pytest.approx((frames - 1) / fps, rel=1e-9)
        assert slide[foot]["max"] == pytest.approx(1.0 / fps, rel=1e-9)
    assert slide["all"]["total_cm"] == pytest.approx(2 * (frames - 1) / fps * CM_PER_BODY_HEIGHT, rel=1e-9)
    assert slide["all"]["per_s"] == pytest.approx(2.0, rel=1e-9)
    # Lifted off the floor from frame 20 on: only the 19 steps between frames on the floor count.
    lifted = fast.copy()
    lifted[20:, 1] += 0.1 * HEIGHT
    assert measure(stick_motion(lifted, fps), scene=stick_scene())["foot_skate"]["floor_slide"]["left"]["pairs"] == 19
    # Slow enough for a contact: foot skate, no floor slide.
    slow = STAND + np.outer(time, [0.1 * HEIGHT, 0.0, 0.0])
    skate = measure(stick_motion(slow, fps), scene=stick_scene())["foot_skate"]
    assert skate["all"]["pairs"] > 0 and skate["floor_slide"]["all"]["pairs"] == 0


def test_straight_line_at_constant_velocity_has_zero_jerk():
    fps, frames = 60.0, 50
    path = STAND + np.outer(np.arange(frames) / fps, [0.7, 0.0, 0.3])
    jerk = report(stick_motion(path, fps))["jerk"]
    assert jerk["frames"] == frames - 3
    assert jerk["max_per_s3"] == pytest.approx(0.0, abs=1e-6)


def test_cubic_path_has_its_analytic_jerk():
    fps, frames, c = 50.0, 40, 0.8  # x(t) = c t^3: jerk 6c in file units per s^3, the same for every joint
    t = np.arange(frames) / fps
    path = STAND + np.outer(c * t**3, [1.0, 0.0, 0.0])
    jerk = report(stick_motion(path, fps))["jerk"]
    assert jerk["mean_per_s3"] == pytest.approx(6 * c / HEIGHT, rel=1e-6)
    assert jerk["max_per_s3"] == pytest.approx(6 * c / HEIGHT, rel=1e-6)


def test_duplicated_frame_at_a_seam_is_a_velocity_jump():
    fps, frames, v = 30.0, 60, 0.5
    path = STAND + np.outer(np.arange(frames) / fps, [v, 0.0, 0.0])
    motion = stick_motion(path, fps)
    seam = 30
    doubled = concatenate([motion[:seam], motion[seam - 1 : seam], motion[seam:]])
    entry = report(doubled, seams=[seam])["seams"][str(seam)]
    # The velocity drops from v to 0 and returns to v: a change of v either way.
    assert entry["velocity_jump"]["per_s"] == pytest.approx(v / HEIGHT, rel=1e-9)
    assert entry["velocity_jump"]["typical_per_s"] == pytest.approx(0.0, abs=1e-9)
    # Against a still neighbourhood the ratio is the jump over the perceptual floor.
    assert entry["velocity_jump"]["floor_per_s"] == SEAM_VELOCITY_FLOOR
    assert entry["velocity_jump"]["ratio"] == pytest.approx(v / HEIGHT / SEAM_VELOCITY_FLOOR, rel=1e-9)
    smooth = report(motion, seams=[seam])["seams"][str(seam)]
    assert smooth["velocity_jump"]["per_s"] == pytest.approx(0.0, abs=1e-9)


def test_seam_in_a_real_clip_stands_out_only_when_frames_are_dropped():
    motion = read_bvh(shared("bandai__dataset-1_walk_normal_001.bvh"))
    seam = 100
    cut = concatenate([motion[:seam], motion[seam + 6 :]])  # six frames dropped: a visible pop
    jumped = measure(cut, seams=[seam])["seams"][str(seam)]
    plain = measure(motion, seams=[seam])["seams"][str(seam)]
    assert jumped["velocity_jump"]["ratio"] > 3
    assert jumped["acceleration_jump"]["ratio"] > 3
    assert plain["velocity_jump"]["ratio"] < 2
    assert plain["acceleration_jump"]["ratio"] < 2


def test_key_metrics_pick_the_report_numbers():
    motion = read_bvh(shared("bandai__dataset-1_walk_normal_001.bvh"))
    full = measure(motion, seams=[60, 100])
    keys = key_metrics(full)
    assert keys["foot skate during contacts, cm/s"] == full["foot_skate"]["all"]["mean_per_s_cm"]
    assert keys["feet sliding flat on the floor outside contacts, cm"] == (
        full["foot_skate"]["floor_slide"]["all"]["total_cm"])
    assert keys["velocity jump at the seam into frame 100 / typical"] == full["seams"]["100"]["velocity_jump"]["ratio"]
    assert keys["share of supported frames with the ZMP outside the support polygon"] == (
        full["balance"]["zmp"]["share_outside"])
    assert sum(label.startswith("velocity jump at the seam") for label in keys) == 4
    assert keys["skating ratio: share of steps with a toe below 5 cm faster than 0.5 m/s"] == full["skating"]["ratio"]
    # The seams 60 and 100 bound the new frames 60..99.
    assert keys["share of the new frames with a foot in contact"] == full["skating"]["new_frames"]["contact_share"]
    assert full["skating"]["new_frames"]["frames"] == 40
    without = key_metrics({name: section for name, section in full.items() if name not in ("seams", "balance")})
    assert not any("seam" in label or "support polygon" in label for label in without)
    assert key_metrics({"skate": 1.25}) == {}


def test_key_metric_rows_carry_units_and_their_place_in_the_report():
    motion = stick_motion(np.tile(STAND, (40, 1)))
    full = report(motion, seams=[20])
    rows = key_metric_rows(full)
    assert [row.title for row in rows] == list(key_metrics(full))
    by_path = {row.path: row for row in rows}
    skate = by_path["foot_skate", "all", "mean_per_s_cm"]
    assert (skate.label, skate.unit, skate.value) == ("foot skate during contacts", "cm/s",
                                                      full["foot_skate"]["all"]["mean_per_s_cm"])
    assert by_path["seams", "20", "velocity_jump", "ratio"].unit == "ratio"
    assert by_path["ground", "penetration", "share"].unit == "share"
    assert by_path["jerk", "mean_per_s3_cm"].title == "mean jerk, cm/s³"


def test_settings_are_passed_in():
    """The tunable values come in a settings object: a seam's ratio follows the floor it is given, the
    penetration share the tolerance."""
    fps, frames, v = 30.0, 60, 0.5
    path = STAND + np.outer(np.arange(frames) / fps, [v, 0.0, 0.0])
    motion = stick_motion(path, fps)
    doubled = concatenate([motion[:30], motion[29:30], motion[30:]])
    settings = dataclasses.replace(MeasureSettings(), seam_velocity_floor=0.3)
    entry = report(doubled, seams=[30], settings=settings)["seams"]["30"]["velocity_jump"]
    assert entry["floor_per_s"] == 0.3
    assert entry["ratio"] == pytest.approx(v / HEIGHT / 0.3, rel=1e-9)
    sunk = np.tile(STAND, (frames, 1))
    sunk[:10, 1] -= 0.03  # 0.03 / HEIGHT body heights below the floor
    deep = dataclasses.replace(MeasureSettings(), penetration_tolerance=0.03 / HEIGHT * 1.01)
    assert report(stick_motion(sunk, fps))["ground"]["penetration"]["share"] == pytest.approx(10 / frames)
    assert report(stick_motion(sunk, fps), settings=deep)["ground"]["penetration"]["share"] == 0.0


def test_a_character_built_once_measures_as_the_motion_alone():
    from segue.data import bundled_path

    walk = read_bvh(bundled_path("games105__walk60"))
    character = Character.of(walk)
    assert measure(walk, character=character) == measure(walk)


@pytest.mark.parametrize("name", ["bandai__dataset-2_walk_normal_001.bvh", "bandai__dataset-1_walk_normal_001.bvh",
                                  "bandai__dataset-2_walk-turn-left_normal_001.bvh", "lafan1-skeleton__bvhTools_test2.bvh",
                                  "mixamo-beta__jump.bvh"])
def test_a_captured_heel_rolling_off_is_no_skate(name):
    """Where the captured heel rises off the floor while its contact lasts (the detector lets it last to
    0.035 H) and the toe rests, the heel moves 2.5 to 6 times as far as the toe: the foot rolls about the ball,
    it does not slide. Skate over all contact frames counts that roll (a sixth to a quarter of the truth's
    skate on these clips); the skate of resting points counts the toe's slide, not the heel's arc."""
    motion = read_bvh(shared(name))
    clip = prepare(motion)
    steps, in_contact = skate_steps(clip)
    clearance, resting = clip.signals.clearance, clip.settings.resting_clearance
    rests = (clearance[1:] < resting) & (clearance[:-1] < resting)
    heels, toes = [0, 2], [1, 3]
    rolling = in_contact[:, heels] & in_contact[:, toes] & ~rests[:, heels] & rests[:, toes]
    assert rolling.sum() >= 4
    heel_steps, toe_steps = steps[:, heels][rolling], steps[:, toes][rolling]
    assert 2.5 < heel_steps.mean() / toe_steps.mean() < 8
    assert heel_steps.sum() > 0.15 * steps[in_contact].sum()
    skate = measure(clip, sections=["foot_skate"])["foot_skate"]
    assert skate["resting"]["pairs"] == int((in_contact & rests).sum())
    assert skate["resting"]["mean"] == pytest.approx(steps[in_contact & rests].mean() / clip.scene.height)


def test_before_and_after_are_measured_alike():
    from segue import cleanup, detect_contacts
    from segue.data import bundled_path

    walk = read_bvh(bundled_path("games105__walk60"))
    contacts = detect_contacts(walk)
    cleaned = cleanup(walk, contacts)
    character = Character.of(walk)
    both = measure_before_after(walk, cleaned, contacts)
    assert both == {"before": measure(walk, contacts=contacts, character=character),
                    "after": measure(cleaned, contacts=contacts, character=character, reference=walk)}
    assert measure_before_after(walk, cleaned) == both  # contacts detected on the source
    assert measure_before_after(walk, cleaned, contacts, sections=["jerk"])["after"].keys() == {"jerk"}
    footskate = importlib.import_module("segue.footskate")  # segue 0.1's home of cleanup_report
    with pytest.warns(DeprecationWarning, match="segue.footskate.cleanup_report is deprecated: use "
                                                "segue.metrics.measure.measure_before_after"):
        assert footskate.cleanup_report is measure_before_after


def test_a_seam_between_still_poses_is_no_pop_and_an_inserted_step_is():
    """Against a body standing nearly still the typical change is tiny: the floor keeps a seam that changes
    nothing at a ratio below 1, while a step of 1 % of the body height at the seam is a large ratio."""
    from segue.data import bundled_path

    idle = read_bvh(bundled_path("games105__idle"))
    seam = 100
    same = concatenate([idle[:seam], idle[seam:]])  # the idle cut and joined again: identical frames
    plain = measure(same, seams=[seam])["seams"][str(seam)]
    for name, unit, floor in (("velocity_jump", "per_s", SEAM_VELOCITY_FLOOR),
                              ("acceleration_jump", "per_s2", SEAM_ACCELERATION_FLOOR)):
        assert plain[name][f"typical_{unit}"] < 0.2 * floor  # without the floor the ratio would be about 1
        assert plain[name]["ratio"] < 1.0
    # The body moved by 1 % of its height from the seam on: a pop (0.6 body heights/s at 60 fps).
    scene_height = measure(idle, sections=["clip"])["clip"]["height"]
    translations = idle.translations.copy()
    translations[seam:, 0] += np.array([0.01 * scene_height, 0.0, 0.0])
    popped = measure(idle.with_arrays(translations=translations), seams=[seam])["seams"][str(seam)]
    assert popped["velocity_jump"]["per_s"] == pytest.approx(0.01 * idle.fps, rel=1e-3)
    assert popped["velocity_jump"]["ratio"] > 10
    assert popped["acceleration_jump"]["ratio"] > 10


def test_penetration_and_floating_have_their_depths():
    fps, frames, depth, hover = 30.0, 40, 0.03, 0.02
    path = np.tile(STAND, (frames, 1))
    path[10:20, 1] -= depth  # the whole figure sunk below the floor for ten frames
    path[25:30, 1] += hover  # raised while still counted as in contact
    ground = report(stick_motion(path, fps))["ground"]
    assert ground["penetration"]["max"] == pytest.approx(depth / HEIGHT, rel=1e-9)
    assert ground["penetration"]["mean"] == pytest.approx(10 * depth / frames / HEIGHT, rel=1e-9)
    assert ground["penetration"]["share"] == pytest.approx(10 / frames)
    # Floating is measured from each point's resting level (the 5th percentile of its planted heights, here
    # the sunk frames): the raised frames hover depth + hover above it.
    assert ground["floating"]["max"] == pytest.approx((depth + hover) / HEIGHT, rel=1e-9)


def test_bone_length_drift_is_measured_from_world_positions():
    frames = 20
    motion = stick_motion(np.tile(STAND, (frames, 1)))
    translations = motion.translations.copy()
    knee = motion.skeleton.index("LeftLeg")
    translations[5, knee, 1] -= 0.045  # the thigh stretched by 10 % at one frame
    bones = report(motion.with_arrays(translations=translations))["bones"]
    assert bones["bone"] == "LeftLeg"
    assert bones["max_drift"] == pytest.approx(0.045 / HEIGHT, rel=1e-9)
    assert bones["max_relative_drift"] == pytest.approx(0.045 / 0.45, rel=1e-9)
    assert report(motion)["bones"]["max_drift"] == 0.0


def test_sections_are_named_and_extensible(monkeypatch):
    motion = stick_motion(np.tile(STAND, (10, 1)))
    assert list(report(motion)) == list(SECTIONS)
    assert list(report(motion, sections=["jerk"])) == ["jerk"]
    monkeypatch.setitem(SECTIONS, "frames_twice", lambda clip: {"value": 2 * clip.motion.num_frames})
    assert report(motion)["frames_twice"] == {"value": 20}
    with pytest.raises(ValueError, match="unknown metrics section"):
        report(motion, sections=["balance_of_nature"])


def test_bad_seams_and_contacts_are_refused():
    motion = stick_motion(np.tile(STAND, (10, 1)))
    with pytest.raises(ValueError, match="seam frame 10"):
        report(motion, seams=[10])
    with pytest.raises(ValueError, match="contacts cover 5 frames"):
        report(motion, contacts=all_down(5))


@pytest.mark.parametrize(
    "name", ["games105__walk60.bvh", "cmu-cgspeed__01_01.bvh", "bandai__dataset-1_kick_normal_001.bvh"]
)
def test_real_clip_report_agrees_with_direct_computations(name):
    motion = read_bvh(shared(name))
    result = measure(motion)
    assert json.loads(json.dumps(result)) == result  # plain JSON
    height = result["clip"]["height"]
    positions = world_positions(motion)
    jerk = np.linalg.norm(np.diff(positions, n=3, axis=0), axis=-1).mean(axis=1) * motion.fps**3 / height
    assert result["jerk"]["mean_per_s3"] == pytest.approx(jerk.mean(), rel=1e-9)
    # Real captures: BVH bones keep their lengths; planted feet move far less than walking speed.
    assert result["bones"]["max_relative_drift"] < 1e-9
    assert result["foot_skate"]["all"]["mean_per_s"] < 0.15
    assert 0.0 <= result["foot_skate"]["skate_ratio"] < 0.2


def test_cli_metrics_json_and_bad_input(tmp_path):
    from segue.data import bundled_path

    env = dict(os.environ, PYTHONPATH=str(SRC))
    clip = bundled_path("games105__walk60")
    command = [sys.executable, "-m", "segue", "metrics", str(clip), "--json", "--seam", "90"]
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert set(data) == set(SECTIONS) and "90" in data["seams"]
    for args in (["metrics", str(tmp_path / "missing.bvh")], ["metrics", str(clip), "--seam", "5000"]):
        done = CliRunner().invoke(app, args)
        assert done.exit_code == 2
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("segue: error:")


def test_cli_metrics_shows_the_key_metrics_by_default_and_every_value_on_request():
    """``segue metrics CLIP``: one short table of the key metrics with units; ``--all`` every value, one table
    per section; ``--json`` the report as :func:`measure` gives it."""
    from segue.data import bundled_path

    clip = bundled_path("games105__walk60")
    full = measure(read_bvh(clip), seams=[90])
    run = CliRunner()
    short = run.invoke(app, ["metrics", str(clip), "--seam", "90"], env={"COLUMNS": "160"})
    assert short.exit_code == 0, short.stderr
    rows = [line for line in short.stdout.splitlines() if line.startswith("│")]
    key = key_metric_rows(full)
    assert len(rows) == len(key) == 18  # one seam bounds no gap: no new-frame rows
    cells = [[cell.strip() for cell in row.strip("│").split("│")] for row in rows]
    assert [label for label, _, _ in cells] == [row.label for row in key]
    by_label = {label: (value, unit) for label, value, unit in cells}
    skate = full["foot_skate"]["all"]["mean_per_s_cm"]
    assert by_label["foot skate during contacts"] == (f"{skate:.3g}", "cm/s")
    share = full["balance"]["zmp"]["share_outside"]
    assert by_label["share of supported frames with the ZMP outside the support polygon"] == (f"{100 * share:.3g}", "%")
    beyond = full["balance"]["zmp"]["beyond"]["0.03"]  # the validated tolerance, 3 % H
    assert beyond < share
    assert by_label["share of supported frames with the ZMP more than 3 % H outside the support polygon (the "
                    "validated tolerance)"] == (f"{100 * beyond:.3g}", "%")
    ratio = full["seams"]["90"]["velocity_jump"]["ratio"]
    assert by_label["velocity jump at the seam into frame 90 / typical"] == (f"{ratio:.3g}", "")
    assert by_label["mean jerk"] == (f"{full['jerk']['mean_per_s3_cm']:,.0f}", "cm/s³")
    skating = full["skating"]["ratio"]
    assert by_label["skating ratio: share of steps with a toe below 5 cm faster than 0.5 m/s"] == (
        f"{100 * skating:.3g}", "%")
    assert "left_heel" not in short.stdout and "lengths for a 1.7 m person" in short.stdout
    every = run.invoke(app, ["metrics", str(clip), "--seam", "90", "--all"], env={"COLUMNS": "160"})
    assert every.exit_code == 0, every.stderr
    assert all(section in every.stdout for section in SECTIONS)
    assert "left_heel.mean_per_s_cm" in every.stdout and "90.velocity_jump.ratio" in every.stdout
    assert len(every.stdout.splitlines()) > 5 * len(rows)
    as_json = run.invoke(app, ["metrics", str(clip), "--seam", "90", "--json"])
    assert json.loads(as_json.stdout) == json.loads(json.dumps(full))

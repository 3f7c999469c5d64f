"""Footsteps of new frames where the body travels (issue 14): the gait templates re-measured on captured walks, the
issue's walk gap against the clip's own frames, the gaps the planner leaves to the support feet of the sources
(bit for bit), and the planner's parts on synthetic feet."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from segue import measure, read_bvh, write_bvh
from segue.character.character import Character
from segue.cli import app
from segue.data import bundled_path
from segue.feet.detection import detect_contacts
from segue.feet.gait import WALKING, measure_gait_cycle
from segue.kinematics.forward import WorldPose
from segue.model.intervals import intervals
from segue.synthesis.inbetween import inbetween, inbetween_result, match_inbetween
from segue.synthesis.settings import Settings, StepSettings
from segue.synthesis.steps import SeamGait, StepPlan, feasible, seam_phase
from segue.synthesis.transition import transition

from .conftest import shared

runner = CliRunner()

STEPS = StepSettings()
#: the six captured walks :data:`segue.feet.gait.WALKING` is the mean of.
WALKS = ("bandai__dataset-1_walk_normal_001.bvh", "bandai__dataset-2_walk_normal_001.bvh",
         "bandai__dataset-2_walk_elderly_001.bvh", "cmu-cgspeed__walk.bvh", "games105__walk60.bvh",
         "iclone-cmu__002_01.bvh")
#: the issue's example: 1.5 s of walk60 where ``match`` falls back to a blend.
WALK_GAP = (40, 131)


def clip(name: str):
    return read_bvh(bundled_path(name))


def quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


def same_motion(a, b) -> bool:
    return np.array_equal(a.rotations, b.rotations) and np.array_equal(a.translations, b.translations)


# --- the gait cycle ------------------------------------------------------------------------------------------------


def cycle_differences(measured) -> tuple[float, float, float]:
    """Largest differences of a measured cycle from :data:`WALKING`: progress (clipped to [0, 1] as the template
    is), lift (shares of its range), pitch (degrees)."""
    return (float(np.abs(np.clip(measured.progress, 0.0, 1.0) - WALKING.progress).max()),
            float(np.abs(measured.lift - WALKING.lift).max()), float(np.abs(measured.pitch - WALKING.pitch).max()))


def test_the_walking_cycle_is_the_mean_of_the_six_captured_walks():
    walks = [read_bvh(shared(name)) for name in WALKS]
    measured = quiet(measure_gait_cycle, walks)
    progress, lift, pitch = cycle_differences(measured)
    # The templates are the measurement rounded (progress to 0.001, lift to 0.01, pitch to a degree).
    assert progress < 0.015 and lift < 0.025 and pitch < 0.6
    assert abs(measured.duty - WALKING.duty) < 0.02 and abs(measured.stride - WALKING.stride) < 0.01


def test_the_shipped_walks_follow_the_walking_cycle():
    measured = quiet(measure_gait_cycle, [clip("cmu-cgspeed__walk"), clip("games105__walk60")])
    progress, lift, pitch = cycle_differences(measured)
    assert progress < 0.03 and lift < 0.15 and pitch < 20.0
    # The swing's top and the toe-off's lowest pitch fall where the template's do, within a sample (0.1 step).
    assert abs(int(np.argmax(measured.lift)) - int(np.argmax(WALKING.lift))) <= 1
    assert abs(int(np.argmin(measured.pitch)) - int(np.argmin(WALKING.pitch))) <= 1
    assert abs(measured.duty - WALKING.duty) < 0.05 and abs(measured.stride - WALKING.stride) < 0.1


# --- the walk gap ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def walk_gap():
    """The clip, and its gap filled with footsteps (the default) and without."""
    walk = clip("games105__walk60")
    stepped = quiet(inbetween_result, walk, [WALK_GAP])
    flat = quiet(inbetween_result, walk, [WALK_GAP], steps=False)
    return walk, stepped, flat


def feet_of(motion, character):
    """Whole-foot contacts ``(F, 2)``, ankle heights above the floor ``(F, 2)`` and ankle ground speeds
    ``(F - 1, 2)`` (body heights, per second), of ``motion`` as detection sees it."""
    scene = character.scene
    ankles = WorldPose.of(motion).points[:, [leg.end for leg in character.body_map.legs]]
    speeds = np.linalg.norm(np.diff(scene.ground(ankles), axis=0), axis=-1) * motion.fps / scene.height
    return detect_contacts(motion, character=character), scene.height_of(ankles) / scene.height, speeds


def test_the_walk_gap_takes_the_truth_s_steps(walk_gap):
    walk, stepped, flat = walk_gap
    character = Character.of(walk)
    new = slice(WALK_GAP[0] + 1, WALK_GAP[1])
    truth, result, before = (feet_of(m, character)[0].feet for m in (walk, stepped.motion, flat.motion))
    # Each foot is in contact on as many of the new frames as the truth's, within 20 % (the glide: 8 %).
    assert np.all(np.abs(result[new].mean(axis=0) - truth[new].mean(axis=0)) <= 0.2 * truth[new].mean(axis=0))
    assert np.all(before[new].mean(axis=0) < 0.5 * truth[new].mean(axis=0))

    def touchdowns(feet):
        return int((feet[new] & ~feet[WALK_GAP[0] : WALK_GAP[1] - 1]).sum())

    assert touchdowns(result) == touchdowns(truth)


def test_the_walk_gap_s_feet_rest_flat_and_swing_as_high_as_the_truth_s(walk_gap):
    walk, stepped, _ = walk_gap
    character = Character.of(walk)
    new = slice(WALK_GAP[0] + 1, WALK_GAP[1])
    (true_contacts, true_heights, _), (contacts, heights, speeds) = (feet_of(m, character) for m in (walk, stepped.motion))
    for side in range(2):
        # Where the heel and the toe both rest, the ankle stands still (the truth's rolls: 0.06 H/s).
        heel, toe = contacts.foot_points(side)[new].T
        flat = heel & toe
        assert flat.sum() > 10
        assert np.median(speeds[WALK_GAP[0] + 1 : WALK_GAP[1] - 1][flat[:-1] & flat[1:], side]) < 0.01
        # The swing lifts the ankle as high above its rest as the captured swing, within half either way.
        rest, true_rest = (np.median(h[c.feet[:, side], side]) for h, c in ((heights, contacts),
                                                                            (true_heights, true_contacts)))
        apex, true_apex = heights[new, side].max() - rest, true_heights[new, side].max() - true_rest
        assert 0.5 * true_apex < apex < 1.5 * true_apex


def test_the_walk_gap_s_seams_join_as_smoothly_as_the_glide_s(walk_gap):
    _, stepped, flat = walk_gap
    seams = [WALK_GAP[0] + 1, WALK_GAP[1]]
    jumps = [[seam["velocity_jump"]["ratio"] for seam in measure(m, seams=seams, sections=["seams"])["seams"].values()]
             for m in (stepped.motion, flat.motion)]
    assert max(jumps[0]) < 1.0 and all(a <= b for a, b in zip(*jumps))


# --- where the planner declines: the support feet of the sources, bit for bit -----------------------------------------


@pytest.mark.parametrize("name, gap, method", [
    ("games105__idle", (60, 120), "inertialize"),  # standing: both feet stay where they are
    ("games105__walk60", (40, 46), None),  # 5 new frames: too short for a step
    ("games105__run_forward", (10, 34), "inertialize"),  # a run: flights next to both seams
])
def test_a_gap_the_planner_declines_is_today_s(name, gap, method):
    motion = clip(name)
    assert same_motion(quiet(inbetween, motion, [gap], method), quiet(inbetween, motion, [gap], method, steps=False))


def test_sitting_down_takes_no_steps():
    # Both feet rest on the same spots at both seams while the pelvis travels 0.25 body heights back and down.
    sitting = read_bvh(shared("mixamo-mia__standToSit.bvh"))
    assert same_motion(quiet(inbetween, sitting, [(15, 55)]), quiet(inbetween, sitting, [(15, 55)], steps=False))


def test_a_jump_next_to_a_seam_is_declined():
    jumps = clip("cmu-cgspeed__01_01")
    character = Character.of(jumps)
    flights = [a for a, b in intervals(detect_contacts(jumps, character=character).flight) if b - a > 10]
    start = flights[1] - 6  # seam B: 0.05 s before the second jump leaves the ground
    assert (flights[1] - start) / jumps.fps < STEPS.flight_window
    gap = (start - 40, start)
    assert same_motion(quiet(inbetween, jumps, [gap], "inertialize"),
                       quiet(inbetween, jumps, [gap], "inertialize", steps=False))
    walk = clip("games105__walk60")  # the same gap length on a walk is stepped
    assert not same_motion(quiet(inbetween, walk, [(40, 80)], "inertialize"),
                           quiet(inbetween, walk, [(40, 80)], "inertialize", steps=False))


def test_a_matched_segment_keeps_its_own_steps():
    turn = clip("games105__walk_and_turn_left")
    matched = quiet(match_inbetween, turn, [(100, 150)])
    assert matched.fills[0].method == "match"
    assert same_motion(matched.motion, quiet(match_inbetween, turn, [(100, 150)], steps=False).motion)


def test_the_step_settings_reach_the_planner():
    walk = clip("games105__walk60")
    never = replace(Settings(), steps=replace(STEPS, shortest=10.0))  # no gap is long enough to step
    assert same_motion(quiet(inbetween, walk, [WALK_GAP], settings=never),
                       quiet(inbetween, walk, [WALK_GAP], steps=False))


def test_a_transition_between_walks_steps_by_default():
    # walk60 -> walk_and_turn_left over 1 s (the searched cut): without footsteps the left foot never touches down
    # in the new frames (the blend drags it); by default both feet take turns on the ground.
    walk, turn = clip("games105__walk60"), clip("games105__walk_and_turn_left")
    stepped, held = (transition(walk, turn, length=60, **options) for options in ({}, {"steps": False}))
    low, high = stepped.seams
    character = Character.of(walk)
    feet, before = (detect_contacts(r.motion, character=character).feet[low + 1 : high] for r in (stepped, held))
    assert before[:, 0].mean() < 0.05
    assert np.all(feet.mean(axis=0) > 0.3) and feet.any(axis=1).all()
    assert (feet[1:] & ~feet[:-1]).sum() >= 2  # touchdowns in the new frames


def test_a_plan_that_would_sink_the_body_is_declined():
    # walk60 -> idle over 1 s: the walk's stance leg is straight at seam A, the blend's hips rise towards the idle's;
    # planted where the steps go, the legs would pull the body 0.1 body heights down within 0.3 s.
    walk, idle = clip("games105__walk60"), clip("games105__idle")
    held = transition(walk, idle, length=60, steps=False)
    assert same_motion(transition(walk, idle, length=60).motion, held.motion)
    sinking = transition(walk, idle, length=60, settings=replace(Settings(), steps=replace(STEPS, body_shift=1.0)))
    low, high = held.seams
    pelvis = Character.of(walk).body_map.pelvis
    drop = [WorldPose.of(r.motion[low : high + 1]).positions[:, pelvis] for r in (sinking, held)]
    assert np.linalg.norm(drop[0] - drop[1], axis=-1).max() > STEPS.body_shift * Character.of(walk).height
    # Without support feet there are no footsteps either.
    free = transition(walk, idle, length=60, support=False)
    assert same_motion(transition(walk, idle, length=60, support=False, steps=True).motion, free.motion)


def test_no_steps_on_the_command_line_is_steps_false(tmp_path):
    path = bundled_path("games105__walk60")
    for flag, steps in (("--steps", True), ("--no-steps", False)):
        out = tmp_path / f"{flag}.bvh"
        result = runner.invoke(app, ["inbetween", str(path), "--gap", "40", "131", flag, "-o", str(out), "-q"])
        assert result.exit_code == 0, result.output
        write_bvh(quiet(inbetween, read_bvh(path), [WALK_GAP], steps=steps), tmp_path / "api.bvh")
        assert out.read_text() == (tmp_path / "api.bvh").read_text()


# --- the planner's parts on synthetic feet -------------------------------------------------------------------------


def gait(feet, planted, pelvis=(0.0, 0.0), since=np.nan, until=np.nan) -> SeamGait:
    """A seam walking along +x (ground coordinates in body heights), its step length the feet's distance in double
    support."""
    feet = np.array(feet, dtype=float)
    shown = abs(feet[0, 0] - feet[1, 0]) if all(planted) else np.nan
    return SeamGait(np.array(planted), feet, np.array(pelvis, dtype=float), np.array([1.0, 0.0]), 1.0, shown, since,
                    until)


def test_seam_phase_reads_the_gait_from_where_the_feet_are():
    ell, lead = 0.5, STEPS.touchdown_lead
    # Double support: the front foot `lead` step lengths ahead of the pelvis has just touched down.
    front = gait([[lead * ell, 0.0], [(lead - 1.0) * ell, 0.0]], [True, True])
    assert seam_phase(front, ell, 1.8, STEPS, after=False) == (0.0, 0)
    # Single support: the pelvis passes the stance foot one step length per step, from `lead` behind it.
    for passed in (-0.1, 0.1, 0.25):
        stance = gait([[0.9, 0.0], [-passed * ell, 0.0]], [False, True])
        frac, foot = seam_phase(stance, ell, 1.8, STEPS, after=True)
        assert foot == 1 and frac == pytest.approx(lead + passed)
    # A touchdown the frames show sets the phase: 0.2 s at 1.5 steps/s after it.
    seen = gait([[0.9, 0.0], [0.0, 0.0]], [False, True], since=0.2)
    assert seam_phase(seen, ell, 1.5, STEPS, after=False)[0] == pytest.approx(0.3)
    # Feet side by side are a stance: the walk leaves it when double support ends, and arrives in it that early.
    stance = gait([[0.02, 0.0], [-0.02, 0.0]], [True, True])
    assert seam_phase(stance, ell, 1.8, STEPS, after=False)[0] == 0.0
    assert seam_phase(stance, ell, 1.8, STEPS, after=True)[0] == pytest.approx(STEPS.duty - 1.0)
    # Single support lies between the end of double support and the next touchdown.
    early = gait([[0.9, 0.0], [lead * ell, 0.0]], [False, True])
    assert seam_phase(early, ell, 1.8, STEPS, after=True)[0] == pytest.approx(STEPS.duty - 1.0)


def one_step_plan(frames: int) -> StepPlan:
    """A plan of ``frames`` frames at 30 fps from φ = 0.2 to 1: the left foot rests at the origin throughout
    (plant 0), the right swings from behind to (0.5, 0) and touches down there at the last frame (plant 1)."""
    return StepPlan(np.linspace(0.2, 1.0, frames), np.array([-1, 0, 1, 2]), np.array([1, 0, 1, 0]),
                    np.array([[np.nan, np.nan], [0.0, 0.0], [0.5, 0.0], [np.nan, np.nan]]), np.array([0, -1, 1, 0]),
                    np.zeros(4), STEPS.duty, 1.0)


def test_feasible_rejects_a_swing_faster_than_a_walk_and_a_resting_foot_that_slides():
    start = gait([[0.0, 0.0], [-0.3, 0.0]], [True, False])
    end = gait([[0.0, 0.0], [0.5, 0.0]], [True, True])
    for frames, ok in ((25, True), (4, False)):  # 0.8 body heights in 0.8 s (a walk), in 0.1 s (no walk)
        pelvis = np.linspace([0.1, 0.0], [0.3, 0.0], frames)
        assert feasible(one_step_plan(frames), start, end, pelvis, 30.0, STEPS) == ok
    # The left foot rests on its plant throughout: standing 0.2 body heights away at seam B, it would slide.
    moved = gait([[0.2, 0.0], [0.5, 0.0]], [True, True])
    assert not feasible(one_step_plan(25), start, moved, np.linspace([0.1, 0.0], [0.3, 0.0], 25), 30.0, STEPS)
    # A plant farther from the pelvis than `reach` while the foot rests on it cannot bear the body.
    far = np.linspace([0.1, 0.0], [0.3, 0.0], 25) - [0.4, 0.0]
    assert not feasible(one_step_plan(25), start, end, far, 30.0, STEPS)

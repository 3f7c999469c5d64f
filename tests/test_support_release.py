"""Releases in the air in the support feet of new frames (issue 14): where a held plant of a transition or an
in-betweening ends, its correction is made up across the swing as the foot lifts — the cleanup's rule — so the
catch-up is no low fast slide. Measured with GMD's skating ratio over the new frames against the same without
the rule (:attr:`SupportSettings.release_in_air` off; the truth's named on the protocol windows), and the toe's speed while it is
below the skating height, computed here from the toes' world positions."""

from __future__ import annotations

import warnings

import numpy as np

from segue import read_bvh
from segue.character.character import Character
from segue.character.scene import REFERENCE_HEIGHT_M
from segue.cli.demo import LENGTH_SECONDS
from segue.data import bundled_path
from segue.kinematics.forward import WorldPose
from segue.metrics import lafan
from segue.metrics.measure import prepare, skating_section
from segue.metrics.skating import SKATING_HEIGHT_M
from segue.model.contacts import CONTACT_POINTS
from segue.synthesis.inbetween import inbetween
from segue.synthesis.placement import find_facing
from segue.synthesis.settings import Settings, SupportSettings
from segue.synthesis.transition import transition

from .conftest import shared

#: the rule alone, and without it: both without the lift of low fast feet that follows (tests/test_lifting.py),
#: which would hide what the rule does.
RULE = Settings(support=SupportSettings(lift_low_feet=False))
WITHOUT = Settings(support=SupportSettings(release_in_air=False, lift_low_feet=False))
TOES = [CONTACT_POINTS.index("left_toe"), CONTACT_POINTS.index("right_toe")]
#: LaFAN1-protocol windows of captured walks the subset below reads (four per clip, two gap lengths).
WALKS = ("bandai__dataset-2_walk_normal_001.bvh", "cmu-cgspeed__walk.bvh", "iclone-cmu__002_01.bvh")


def clip(name: str):
    return read_bvh(bundled_path(name))


def new_frames(motion, seams: tuple[int, int], character: Character) -> tuple[float, float]:
    """Over the new frames ``seams[0] .. seams[1] - 1``: GMD's skating ratio, and the largest ground speed of a
    toe (m/s at 1.7 m) from a frame to the next while it is below the skating height at both."""
    measured = prepare(motion, seams=seams, character=character)
    ratio = skating_section(measured)["new_frames"]["ratio"]
    scene = measured.scene
    toes = measured.pose.points[:, [character.contact_points[k] for k in TOES]]
    step = np.linalg.norm(np.diff(scene.horizontal(toes), axis=0), axis=-1) / scene.height * motion.fps
    low = measured.signals.clearance[:, TOES] < SKATING_HEIGHT_M / REFERENCE_HEIGHT_M
    inside = np.zeros(motion.num_frames - 1, dtype=bool)
    inside[seams[0] - 1 : seams[1]] = True  # the steps into, through and out of the new frames
    speeds = step[(low[1:] & low[:-1]) & inside[:, None]]
    return ratio, float(speeds.max(initial=0.0)) * REFERENCE_HEIGHT_M


def quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


def test_walk_gaps_release_their_plants_in_the_air():
    """Two gaps of a turning walk the footstep planner leaves to the sources' support (walk60's gaps are
    stepped, and planned steps swing on lifted paths of their own: the rule leaves them as they were)."""
    walk = clip("games105__walk_and_turn_left")
    character = Character.of(walk)
    gaps = [(100, 150), (200, 230)]
    with_rule = quiet(inbetween, walk, gaps, settings=RULE)
    without = quiet(inbetween, walk, gaps, settings=WITHOUT)
    assert not np.array_equal(with_rule.rotations, without.rotations)  # the rule acts on these gaps
    stepped = clip("games105__walk60")
    assert np.array_equal(quiet(inbetween, stepped, [(40, 70)], settings=RULE).rotations,
                          quiet(inbetween, stepped, [(40, 70)], settings=WITHOUT).rotations)
    for gap in gaps:
        seams = (gap[0] + 1, gap[1])
        ratio, speed = new_frames(with_rule, seams, character)
        ratio_without, speed_without = new_frames(without, seams, character)
        assert ratio <= ratio_without + 0.05  # within one 0.05 s step in 20 of the gap's
        assert speed <= 1.02 * speed_without  # the fastest low toe as fast (3.03 against 3.02 m/s on 200-230)
    both = [(gap[0] + 1, gap[1]) for gap in gaps]
    assert (new_frames_of(with_rule, both, character) <= new_frames_of(without, both, character))


def new_frames_of(motion, seams: list[tuple[int, int]], character: Character) -> float:
    """GMD's skating ratio over the new frames of several gaps."""
    return skating_section(prepare(motion, seams=[s for pair in seams for s in pair], character=character))["new_frames"]["ratio"]


def test_a_walk_to_idle_transition_releases_its_plants_in_the_air():
    walk, idle = clip("games105__walk60"), clip("games105__idle")
    with_rule = quiet(transition, walk, idle, settings=RULE)
    without = quiet(transition, walk, idle, settings=WITHOUT)
    assert with_rule.seams == without.seams
    seams = (with_rule.seams[0] + 1, with_rule.seams[1])
    character = Character.of(with_rule.motion)
    ratio, speed = new_frames(with_rule.motion, seams, character)
    ratio_without, speed_without = new_frames(without.motion, seams, character)
    assert ratio <= ratio_without
    assert speed <= speed_without + 1e-9


def test_the_demo_transition_leaves_its_seams_without_a_jolt():
    """Near the seams the clock runs in plain time: at both seams of the demo's walk -> idle no point of the body
    accelerates more than without the rule (a clock racing at seam A, where a foot swings, tripled it)."""
    walk, idle = clip("games105__walk60"), clip("games105__idle")
    length = round(LENGTH_SECONDS * walk.fps)
    jolts = []
    for settings in (RULE, WITHOUT):
        result = quiet(transition, walk, idle, length=length, settings=settings)
        points = WorldPose.of(result.motion).points
        acceleration = np.linalg.norm(points[2:] - 2.0 * points[1:-1] + points[:-2], axis=-1)  # frame k + 1
        jolts.append([acceleration[seam - 2 : seam + 1].max() for seam in (result.seams[0] + 1, result.seams[1])])
    assert np.all(np.array(jolts[0]) <= np.array(jolts[1]) + 1e-9 * Character.of(walk).scene.height)


def test_lafan_windows_of_captured_walks_skate_no_more_with_the_rule():
    """The default in-betweening with support feet on the protocol's windows (15 and 30 frames): the mean skating
    ratio of the new frames is not above the same without the rule."""
    ratios = []
    for name in WALKS:
        motion = lafan.at_protocol_rate(read_bvh(shared(name)))
        character = Character.of(motion)
        windows = lafan.make_windows(motion, find_facing(motion, character), name)
        for index in range(min(4, len(windows))):
            for length in (15, 30):
                visible = windows.motion(index, slice(0, lafan.CONTEXT + length + 1))
                gap = [(lafan.CONTEXT - 1, lafan.CONTEXT + length)]
                seams = (lafan.CONTEXT, lafan.CONTEXT + length)
                row = [new_frames(visible, seams, Character.of(visible, scene=character.scene))[0]]
                for settings in (WITHOUT, RULE):
                    filled = quiet(inbetween, visible, gap, scene=character.scene, settings=settings)
                    row.append(new_frames(filled, seams, Character.of(filled, scene=character.scene))[0])
                ratios.append(row)
    truth, without, with_rule = np.mean(ratios, axis=0)
    assert with_rule <= without, f"new frames' skating ratio {with_rule:.3f} with the rule, {without:.3f} without, truth {truth:.3f}"

"""Balance joined to transitions, in-betweening and metrics: what changes, what stays, what is measured."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from matplotlib.path import Path as PolygonPath

from segue import Motion, inbetween, measure, read_bvh, transition, world_positions
from segue.balance.pose import balance_model
from segue.balance.report import BalanceWarning
from segue.balance.settings import BalanceSettings
from segue.balance.support import SupportPoint
from segue.balance.window import balance_window
from segue.character.bodymap import find_body_map
from segue.character.scene import CM_PER_BODY_HEIGHT
from segue.data import bundled_path
from segue.feet.detection import detect_contacts
from segue.metrics.measure import balance_signals, prepare
from segue.model.rotation import quat_identity
from segue.model.skeleton import Skeleton
from segue.synthesis.inbetween import inbetween_result
from segue.synthesis.checks import DEFAULT_BALANCE

from .conftest import jerk_reference, shared

SETTINGS = BalanceSettings()


@pytest.fixture(scope="module")
def walk() -> Motion:
    return read_bvh(bundled_path("games105__walk60"))


@pytest.fixture(scope="module")
def idle_to_walk():
    """A one-second transition from the GAMES-105 idle into the walk, without and with balance (same cut).
    The new frames start walking, too fast for static balance (the COM target skips them): the ZMP target."""
    idle, walk = read_bvh(bundled_path("games105__idle")), read_bvh(bundled_path("games105__walk60"))
    plain = transition(idle, walk, length=60, balance=False)
    cut = plain.cut
    balanced = transition(idle, walk, cut.from_frame, cut.to_frame, cut.length, balance=True, balance_target="zmp")
    return plain, balanced


def _outside_distance(point: np.ndarray, polygon: np.ndarray) -> float:
    """Distance of a ground point ``(2,)`` outside a polygon ``(n, 2)`` (0 inside), by brute force."""
    if len(polygon) >= 3 and PolygonPath(polygon).contains_point(point):
        return 0.0
    if len(polygon) == 1:
        return float(np.linalg.norm(point - polygon[0]))
    best = np.inf
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        edge = b - a
        t = np.clip(np.dot(point - a, edge) / max(np.dot(edge, edge), 1e-300), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(point - (a + t * edge))))
    return best


def test_metrics_balance_section_against_brute_force_geometry(walk):
    clip = prepare(walk)
    section = measure(clip, sections=["balance"])["balance"]
    signals = balance_signals(clip)
    com = clip.scene.ground(signals.com) / clip.scene.height
    for name, points in (("com", com), ("zmp", signals.zmp / clip.scene.height)):
        distances = np.array([
            _outside_distance(points[f], signals.polygons.polygon(f) / clip.scene.height)
            for f in range(walk.num_frames) if signals.polygons.counts[f] > 0
        ])
        outside = distances[distances > 1e-9]
        entry = section[name]
        assert entry["frames"] == int(signals.polygons.supported.sum()) == len(distances)
        assert entry["share_outside"] == pytest.approx(len(outside) / len(distances))
        assert entry["mean_outside"] == pytest.approx(outside.mean(), rel=1e-6)
        assert entry["max_outside"] == pytest.approx(outside.max(), rel=1e-6)
        assert entry["mean_outside_cm"] == pytest.approx(outside.mean() * CM_PER_BODY_HEIGHT, rel=1e-6)
    # A walk's COM leaves the polygon of its supporting foot: the section sees it.
    assert 0.15 < section["com"]["share_outside"] < 0.9


def test_support_points_enlarge_the_support(walk):
    """A support point only adds support: every frame gets support, no distance grows."""
    far = SupportPoint(tuple(world_positions(walk)[0, 0] + np.array([0.0, 0.0, 5.0])), None, ())
    without = balance_signals(prepare(walk))
    with_point = balance_signals(prepare(walk, support_points=[far]))
    assert with_point.polygons.supported.all()
    both = without.polygons.supported
    for name in ("com", "zmp"):
        assert np.all(with_point.distance[name][both] <= without.distance[name][both] + 1e-9)
    report = measure(walk, support_points=[far], sections=["balance"])["balance"]
    assert report["com"]["frames"] == walk.num_frames


def test_balance_is_dynamic_by_default_and_checks_its_target(walk):
    assert DEFAULT_BALANCE is True
    default, off = transition(walk, walk, 60, 120, 20), transition(walk, walk, 60, 120, 20, balance=False)
    assert default.balance is not None and default.balance.target == "zmp"
    assert off.balance is None
    start, stop = default.seams
    kept = np.r_[0 : start + 1, stop : off.motion.num_frames]
    np.testing.assert_array_equal(default.motion.rotations[kept], off.motion.rotations[kept])
    assert not np.array_equal(default.motion.translations, off.motion.translations)
    with pytest.raises(ValueError, match="balance target 'cop'"):
        transition(walk, walk, 60, 120, 20, balance=True, balance_target="cop")
    with pytest.raises(ValueError, match="balance target"):
        inbetween(walk, [(40, 80)], balance=True, balance_target="cop")


def test_transition_balance_changes_only_the_new_frames(idle_to_walk):
    plain, balanced = idle_to_walk
    start, end = balanced.seams
    report = balanced.balance
    assert report is not None and (report.start, report.stop) == (start, end)
    assert report.target == "zmp" and report.loose_feet == ()  # dynamic balance: the support feet exact
    for name in ("rotations", "translations"):
        before, after = getattr(plain.motion, name), getattr(balanced.motion, name)
        assert np.array_equal(before[: start + 1], after[: start + 1])
        assert np.array_equal(before[end:], after[end:])
        assert not np.allclose(before[start + 1 : end], after[start + 1 : end])
    # The ZMP of the new frames lies less far outside the support polygon on average.
    before, after = report.before["zmp"], report.after["zmp"]
    assert after["share_outside"] * after["mean_outside"] < before["share_outside"] * before["mean_outside"]


def test_transition_balance_keeps_support_feet_and_seams(idle_to_walk):
    plain, balanced = idle_to_walk
    start, end = balanced.seams
    body = find_body_map(plain.motion.skeleton)
    scene = prepare(plain.motion).scene
    before, after = world_positions(plain.motion, end_sites=True), world_positions(balanced.motion, end_sites=True)
    contacts = balanced.contacts
    for side, leg in enumerate(body.legs):
        planted = contacts.array[:, 2 * side : 2 * side + 2].any(axis=1)
        moved = np.linalg.norm(after[planted, leg.end] - before[planted, leg.end], axis=-1)
        assert moved.max() <= 0.01 * scene.height * (1 + 1e-6)  # BalanceSettings.max_foot_slide
    seams = [start + 1, end]
    jumps = [measure(m.motion, contacts=contacts, seams=seams, sections=["seams"])["seams"] for m in idle_to_walk]
    for seam in map(str, seams):
        for kind, unit in (("velocity_jump", "per_s"), ("acceleration_jump", "per_s2")):
            assert jumps[1][seam][kind][unit] <= 1.05 * jumps[0][seam][kind][unit] + 1e-9


def test_transition_contacts_are_those_the_support_used(idle_to_walk):
    plain, _ = idle_to_walk
    detected = detect_contacts(plain.motion).array
    assert plain.contacts.num_frames == plain.motion.num_frames
    # Detected everywhere, plus the frames the IK planted: never fewer contacts than detection finds.
    assert np.all(plain.contacts.array >= detected)


def test_inbetween_balance_keeps_every_frame_outside_the_gaps(stand_to_sit):
    # Sitting down (quasi-static, so the COM target acts on it; a walk's frames are too fast for it), the seat
    # given; the second gap ends on the clip's last frame, which stays held.
    plain, (start, end), seat, body, scene = stand_to_sit
    motion = read_bvh(shared("mixamo-mia__standToSit.bvh"))
    gaps = [(start, end), (220, motion.num_frames - 1)]
    result = inbetween_result(motion, gaps, "inertialize", balance=True, balance_target="com", support_points=seat)
    assert len(result.balance) == 2 and result.gaps == tuple(gaps)
    outside = np.ones(motion.num_frames, dtype=bool)
    for a, b in gaps:
        outside[a + 1 : b] = False
    unbalanced = inbetween(motion, gaps, "inertialize", balance=False)
    assert np.array_equal(result.motion.rotations[outside], motion.rotations[outside])
    assert np.array_equal(result.motion.translations[outside], motion.translations[outside])
    again = inbetween(motion, gaps, "inertialize", balance=True, balance_target="com", support_points=seat)
    assert np.array_equal(again.rotations, result.motion.rotations)
    assert result.balance[0].passes  # the sitting down was balanced
    assert not np.array_equal(unbalanced.rotations, result.motion.rotations)


@pytest.mark.filterwarnings("ignore::segue.balance.report.BalanceWarning")
def test_balance_window_can_hold_the_clip_end(walk):
    model = balance_model(walk)
    contacts = detect_contacts(walk, model.body_map, model.scene)
    last = walk.num_frames - 1
    held = balance_window(walk, contacts, 100, last, model=model, held=(True, True))
    assert np.array_equal(held.motion.rotations[last], walk.rotations[last])
    assert np.array_equal(held.motion.translations[last], walk.translations[last])
    assert held.key_frames.max(initial=0) <= last - round(SETTINGS.edge_seconds * walk.fps)


def test_balance_needs_legs():
    skeleton = Skeleton(("root", "a", "b"), np.array([-1, 0, 1]), np.array([[0.0, 0, 0], [0, 1, 0], [0, 1, 0]]),
                        (("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
                         ("Zrotation", "Xrotation", "Yrotation"), ("Zrotation", "Xrotation", "Yrotation")),
                        np.array([2]), np.array([[0.0, 1, 0]]))
    frames = 40
    translations = np.broadcast_to(skeleton.offsets, (frames, 3, 3)).copy()
    translations[:, 0, 0] = np.linspace(0, 1, frames)
    chain = Motion(skeleton, quat_identity((frames, 3)), translations, 30.0)
    assert inbetween_result(chain, [(5, 30)]).contacts is None
    with pytest.raises(ValueError, match="balance needs a body map"):
        inbetween(chain, [(5, 30)], balance=True)


@pytest.fixture(scope="module")
def stand_to_sit():
    """The paper's Fig. 9 case on real data: Mia's sitting down (frames 15-55) regenerated by in-betweening,
    the seat given as support points at the seated hips and knees once the pelvis is near its seated height."""
    motion = read_bvh(shared("mixamo-mia__standToSit.bvh"))
    body = find_body_map(motion.skeleton)
    gap = (15, 55)
    plain = inbetween_result(motion, [gap], "inertialize", balance=False)  # no segment of the clip matches it
    scene = prepare(plain.motion, contacts=plain.contacts).scene
    points = world_positions(plain.motion)
    pelvis = scene.height_of(points[:, body.pelvis])
    seated = pelvis <= pelvis[gap[1]] + 0.03 * scene.height
    spans = ((int(np.argmax(seated)), motion.num_frames),)
    seat = [SupportPoint(tuple(points[gap[1], j]), None, spans) for leg in body.legs for j in (leg.upper, leg.middle)]
    return plain, gap, seat, body, scene


def test_stand_to_sit_with_a_seat_is_balanced_better_and_no_less_smooth(stand_to_sit):
    plain, gap, seat, body, scene = stand_to_sit
    window = slice(gap[0], gap[1] + 1)
    report = balance_window(plain.motion, plain.contacts, gap[0], gap[1], support_points=seat)
    assert report.passes
    outside = []
    for motion in (plain.motion, report.motion):
        signals = balance_signals(prepare(motion, contacts=plain.contacts, support_points=seat))
        outside.append({name: np.nan_to_num(signals.distance[name][window]).clip(0).mean() for name in ("com", "zmp")})
    # Better for the COM target; the ZMP no more than cross_tolerance (or cross_floor) farther outside.
    assert outside[1]["com"] < (1 - SETTINGS.min_gain) * outside[0]["com"]
    assert outside[1]["zmp"] <= max((1 + SETTINGS.cross_tolerance) * outside[0]["zmp"],
                                    outside[0]["zmp"] + SETTINGS.cross_floor) + 1e-9
    # No rougher than jerk_tolerance allows (the fine displacement levels once raised the jerk six-fold), and
    # the report's jerk is that measure.
    jerks = [jerk_reference(motion, window, scene.height) for motion in (plain.motion, report.motion)]
    assert jerks[1] <= (1 + SETTINGS.jerk_tolerance) * jerks[0]
    assert (report.jerk_before, report.jerk_after) == pytest.approx(jerks, rel=1e-9)
    _assert_support_feet_exact(plain.motion, report, plain.contacts.array, body, scene.height)


def _assert_support_feet_exact(source, report, contacts, body, height):
    """On every supported frame of the report's window, each supporting ankle is within foot_exact body heights
    of its place in ``source``, except on the frames the report lists as loose (out of the leg's reach)."""
    before, after = world_positions(source, end_sites=True), world_positions(report.motion, end_sites=True)
    loose = {(frame, side) for frame, side, _ in report.loose_feet}
    for k, (side, leg) in enumerate(zip(("left", "right"), body.legs)):
        frames = np.arange(report.start, report.stop + 1)
        frames = frames[contacts[frames, 2 * k : 2 * k + 2].any(axis=1)]
        moved = np.linalg.norm(after[frames, leg.end] - before[frames, leg.end], axis=-1) / height
        listed = np.array([(int(f), side) in loose for f in frames], dtype=bool)
        assert np.all(moved[~listed] <= SETTINGS.foot_exact)
        assert np.all(moved[listed] > SETTINGS.foot_exact)


def test_a_pass_that_would_raise_the_jerk_is_refused(stand_to_sit):
    """With no jerk allowance every displacement of the sitting down roughens it: nothing is applied, the
    motion comes back as it was and a warning says why."""
    plain, gap, seat, body, scene = stand_to_sit
    strict = replace(SETTINGS, jerk_tolerance=0.0, jerk_floor=0.0)
    with pytest.warns(BalanceWarning, match="mean jerk would rise"):
        report = balance_window(plain.motion, plain.contacts, gap[0], gap[1], support_points=seat, settings=strict)
    assert not report.passes and report.motion is plain.motion
    assert report.after == report.before and report.jerk_after == report.jerk_before
    assert any("mean jerk would rise" in reason for _, reason in report.skipped)


def test_stand_to_sit_judged_against_the_captured_motion(stand_to_sit):
    """The paper's Fig. 9 case with the acceptance's jerk bound taken from the captured sitting down (the truth
    is the reference, ``max_jerk``): the COM comes inside on far more of the supported frames than the relative
    tolerance allows, the jerk stays at most the capture's and the ZMP outside on no more frames than the
    capture's; the issue's 90 % only with static balance on every frame, at the ZMP's expense (all measured
    independently of the acceptance, as in docs/balance.md)."""
    plain, gap, seat, body, scene = stand_to_sit
    window = slice(gap[0], gap[1] + 1)
    captured = read_bvh(shared("mixamo-mia__standToSit.bvh"))
    truth_jerk = jerk_reference(captured, window, scene.height)
    judged = replace(SETTINGS, max_jerk=truth_jerk)
    relative = balance_window(plain.motion, plain.contacts, gap[0], gap[1], support_points=seat)
    report = balance_window(plain.motion, plain.contacts, gap[0], gap[1], support_points=seat, settings=judged)

    def share_outside(motion, name):
        distance = balance_signals(prepare(motion, contacts=plain.contacts, support_points=seat)).distance[name]
        distance = distance[window][~np.isnan(distance[window])]
        return float((distance > 0).mean())

    com = [share_outside(m, "com") for m in (plain.motion, relative.motion, report.motion)]
    assert com[2] <= 0.25 < com[1] <= com[0]  # measured: 54 % -> 51 % (relative) -> 22 %
    assert jerk_reference(report.motion, window, scene.height) <= truth_jerk
    assert share_outside(report.motion, "zmp") <= share_outside(captured, "zmp")  # measured: 34 % and 39 %
    _assert_support_feet_exact(plain.motion, report, plain.contacts.array, body, scene.height)
    # Static balance asked of every frame (the moving ones before the seat too), the ZMP allowed three times
    # farther outside on average: the COM inside on at least 90 % of the supported frames, the jerk still at
    # most the capture's, and the ZMP outside on fewer frames than unbalanced but more than the truth's.
    everywhere = replace(judged, static_speed=np.inf, static_zmp_offset=np.inf, cross_tolerance=2.0)
    static = balance_window(plain.motion, plain.contacts, gap[0], gap[1], support_points=seat, settings=everywhere)
    assert share_outside(static.motion, "com") <= 0.1  # measured: 7 %
    assert jerk_reference(static.motion, window, scene.height) <= truth_jerk  # measured: 56 against 85 m/s³
    # measured: the ZMP outside on 39 % (captured) < 61 % < 66 % (unbalanced)
    assert share_outside(captured, "zmp") < share_outside(static.motion, "zmp") < share_outside(plain.motion, "zmp")
    _assert_support_feet_exact(plain.motion, static, plain.contacts.array, body, scene.height)

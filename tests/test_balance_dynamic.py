"""Dynamic balance of generated frames: the ZMP reference, the COM path of the cart-table model, and the body
following it with the support feet exact (segue.balance.preview, segue.balance.dynamic)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from segue import read_bvh, transition
from segue.balance.dynamic import balance_span, follow_zmp
from segue.balance.preview import com_path, difference_operator, hip_drop, seam_taper, zmp_reference
from segue.balance.settings import BalanceSettings, PreviewSettings, ZmpSettings
from segue.balance.zmp import GRAVITY, pose_zmp
from segue.character.character import Character
from segue.data import bundled_path
from segue.kinematics.forward import WorldPose
from segue.metrics.measure import balance_signals, prepare
from segue.metrics.settings import MeasureSettings
from segue.model.contacts import Contacts
from segue.model.motion import Motion
from segue.synthesis.settings import Settings

SETTINGS = PreviewSettings()


def test_zmp_reference_rolls_heel_to_ball_and_moves_between_the_feet():
    frames = 12
    heels = np.zeros((frames, 2, 2))
    heels[:, 1] = [0.0, 0.3]  # the right foot beside the left
    balls = heels + [0.2, 0.0]
    heel_on = np.zeros((frames, 2), dtype=bool)
    toe_on = np.zeros((frames, 2), dtype=bool)
    heel_on[0:5, 0] = toe_on[0:5, 0] = True  # left single support 0..4
    heel_on[5:8] = toe_on[5:8] = True  # double support 5..7
    heel_on[8:11, 1] = toe_on[8:11, 1] = True  # right single support 8..10; frame 11 flight
    reference = zmp_reference(heels, balls, heel_on, toe_on)
    np.testing.assert_allclose(reference[0:5, 0], np.linspace(0.0, 0.2, 5))  # heel to ball
    np.testing.assert_allclose(reference[0:5, 1], 0.0)
    np.testing.assert_allclose(reference[8:11, 0], np.linspace(0.0, 0.2, 3))
    np.testing.assert_allclose(reference[8:11, 1], 0.3)
    # double support: a straight line from the left ball (frame 4) to the right heel (frame 8)
    share = np.arange(1, 4) / 4
    expected = np.array([0.2, 0.0]) + share[:, None] * (np.array([0.0, 0.3]) - [0.2, 0.0])
    np.testing.assert_allclose(reference[5:8], expected)
    assert np.isnan(reference[11]).all()


def test_zmp_reference_heel_only_and_toe_only():
    heels = np.zeros((4, 2, 2))
    balls = heels + [0.2, 0.0]
    heel_on = np.array([[True, False], [True, False], [False, False], [False, False]])
    toe_on = np.array([[False, False], [False, False], [True, False], [True, False]])
    reference = zmp_reference(heels, balls, heel_on, toe_on)
    np.testing.assert_allclose(reference[:, 0], [0.0, 0.0, 0.2, 0.2])


def _objective(d, zmp, reference, lever, outside, fps, settings, airborne=None):
    """The least-squares objective of com_path written out frame by frame, with the zero padding explicit."""
    padded = np.concatenate((np.zeros((3, 2)), d, np.zeros((3, 2))))
    total = 0.0
    flight = np.isnan(reference).any(axis=1)
    airborne = flight if airborne is None else airborne
    for t in range(len(d)):
        k = t + 3
        acceleration = (padded[k - 1] - 2 * padded[k] + padded[k + 1]) * fps**2
        if airborne[t]:
            total += settings.flight_weight * acceleration @ acceleration
        if not flight[t]:
            weight = settings.outside_weight if outside[t] else settings.track_weight
            error = zmp[t] + d[t] - lever[t] * acceleration - reference[t]
            total += weight * error @ error
        total += settings.closeness * d[t] @ d[t]
    for k in range(len(padded) - 3):
        jerk = (padded[k + 3] - 3 * padded[k + 2] + 3 * padded[k + 1] - padded[k]) * fps**3
        total += settings.jerk_weight * jerk @ jerk
    return total


@pytest.mark.parametrize("airborne", [None, slice(12, 14)], ids=["no reference", "airborne"])
def test_com_path_minimises_its_objective(airborne):
    """With and without the airborne frames given apart from those without a reference (frame 14: no
    reference, carried: no acceleration kept)."""
    rng = np.random.default_rng(3)
    count, fps = 20, 30.0
    zmp = rng.normal(0.0, 0.05, (count, 2))
    reference = np.zeros((count, 2))
    reference[12:15] = np.nan  # no support
    if airborne is not None:
        airborne = np.isin(np.arange(count), np.arange(count)[airborne])
    lever = np.full(count, 0.055)
    outside = rng.random(count) < 0.5
    settings = replace(SETTINGS, track_weight=0.1)
    d = com_path(zmp, reference, lever, outside, fps, settings, airborne=airborne)

    def objective(value):
        return _objective(value, zmp, reference, lever, outside, fps, settings, airborne)

    best = objective(d)
    assert best < objective(np.zeros_like(d))
    # a minimum: central finite differences of the objective vanish (relative to its scale)
    step = 1e-6
    gradient = np.zeros_like(d)
    for index in np.ndindex(d.shape):
        e = np.zeros_like(d)
        e[index] = step
        gradient[index] = (objective(d + e) - objective(d - e)) / (2 * step)
    assert np.abs(gradient).max() < 1e-6 * max(1.0, best / step)


def test_difference_operator_matches_numpy():
    values = np.sin(np.linspace(0, 3, 9))
    padded = np.concatenate((np.zeros(3), values, np.zeros(3)))
    np.testing.assert_allclose(difference_operator(9, 2, 1.0) @ values, np.diff(padded, 2)[2:-2])
    np.testing.assert_allclose(difference_operator(9, 3, 1.0) @ values, np.diff(padded, 3))
    with pytest.raises(ValueError, match="difference order 4"):
        difference_operator(9, 4, 1.0)


def test_seam_taper_holds_each_end_on_its_own():
    free, held = seam_taper(40, 10, (0, 0)), seam_taper(40, 10, (4, 0))
    np.testing.assert_allclose(free, free[::-1])
    u = np.arange(1, 11) / 10
    np.testing.assert_allclose(free[:10], u**3 * (10 - 15 * u + 6 * u**2))  # the quintic smoothstep from the seam
    np.testing.assert_array_equal(held[:4], 0.0)  # held four frames at the first end ...
    np.testing.assert_allclose(held[4:14], free[:10])  # ... then the same ramp, four frames later
    np.testing.assert_allclose(held[20:], free[20:])  # the last end not held


@pytest.fixture(scope="module")
def walk_to_idle():
    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    return transition(walk, idle, length=60, balance=False)


def test_follow_zmp_keeps_the_support_feet_exact_and_the_rest_unchanged(walk_to_idle):
    plain = walk_to_idle
    start, stop = plain.seams
    character = Character.of(plain.motion)
    report = follow_zmp(plain.motion, plain.contacts, start, stop, character)
    motion, height = report.motion, character.scene.height
    outside = np.r_[0 : start + 1, stop : motion.num_frames]
    np.testing.assert_array_equal(motion.rotations[outside], plain.motion.rotations[outside])
    np.testing.assert_array_equal(motion.translations[outside], plain.motion.translations[outside])
    moved = np.abs(motion.translations[start + 1 : stop, 0] - plain.motion.translations[start + 1 : stop, 0])
    assert moved.max() > 1e-3 * height  # it acts
    before, after = WorldPose.of(plain.motion).points, WorldPose.of(motion).points
    supporting = plain.contacts.feet
    for side, leg in enumerate(character.body_map.legs):
        frames = np.arange(start + 1, stop)[supporting[start + 1 : stop, side]]
        assert len(frames)
        gap = np.linalg.norm(after[frames, leg.end] - before[frames, leg.end], axis=-1)
        assert gap.max() <= 1e-6 * height
    assert report.loose_feet == ()
    assert report.after["zmp"]["share_outside"] < report.before["zmp"]["share_outside"]
    assert (report.after["zmp"]["share_outside"] * report.after["zmp"]["mean_outside"]
            < report.before["zmp"]["share_outside"] * report.before["zmp"]["mean_outside"])


def _jump(plain, frames: int = 20):
    """The transition's motion with a jump over ``frames`` frames in the middle of its new frames: the root rises
    on a ballistic arc (its height's second derivative ``−g``) and no foot is on the ground; the frames of the
    jump and the contacts."""
    start, stop = plain.seams
    middle = (start + stop) // 2
    flight = np.arange(middle - frames // 2, middle + frames // 2)
    scene = Character.of(plain.motion).scene
    t = np.arange(1, frames + 1) / plain.motion.fps
    duration = (frames + 1) / plain.motion.fps
    translations = plain.motion.translations.copy()
    translations[flight, 0, scene.up_axis] += scene.up_sign * 0.5 * GRAVITY / scene.metres_per_unit * t * (duration - t)
    array = plain.contacts.array.copy()
    array[flight] = False
    return plain.motion.with_arrays(translations=translations), Contacts.from_array(array), flight


def test_follow_zmp_leaves_a_flight_phase_to_its_dynamics(walk_to_idle):
    """A jump: no foot on the ground, the body in free fall. Nothing can move its ZMP (there is none: the vertical
    load is under ZmpSettings.min_load), so the COM keeps its acceleration there: the root's displacement is a
    straight line in time (second differences ~0)."""
    plain = walk_to_idle
    start, stop = plain.seams
    motion, contacts, flight = _jump(plain)
    character = Character.of(motion)
    load = pose_zmp(WorldPose.of(motion), motion.fps, character.segments(), character.scene).load
    airborne = flight[load[flight] < ZmpSettings().min_load]
    assert len(airborne) >= 8
    report = follow_zmp(motion, contacts, start, stop, character)
    assert any("flight" in reason and "dynamics" in reason for _, reason in report.skipped)
    shift = report.motion.translations[:, 0] - motion.translations[:, 0]
    bend = np.abs(np.diff(shift[airborne[0] - 1 : airborne[-1] + 2], 2, axis=0)).max()
    elsewhere = np.abs(np.diff(shift[start : stop + 1], 2, axis=0)).max()
    assert elsewhere > 0
    assert bend < 0.2 * elsewhere


def test_frames_without_a_foot_down_but_carried_are_free(walk_to_idle):
    """Frames the support plan leaves without a foot on the ground while the measured load carries the body (the
    demo's walk → idle: load 0.9–1.0 body weights) are no flight: the COM path may accelerate through them, so
    that the single support before them is balanced; the demo's supported new frames then read their ZMP beyond the
    validated tolerance no more often than the captured walk's (issue 13's goal; 20 % against 16 % when the
    path kept the acceleration of every frame without a foot down)."""
    plain = walk_to_idle
    start, stop = plain.seams
    character = Character.of(plain.motion)
    unsupported = np.flatnonzero(~plain.contacts.feet[start + 1 : stop].any(axis=1)) + start + 1
    load = pose_zmp(WorldPose.of(plain.motion), plain.motion.fps, character.segments(), character.scene).load
    assert len(unsupported) >= 10 and load[unsupported].min() > ZmpSettings().min_load
    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    result = transition(walk, idle, length=60)  # the demo: balanced by default
    assert result.seams == plain.seams and np.array_equal(result.contacts.feet, plain.contacts.feet)
    tolerance = MeasureSettings().balance_tolerance
    captured = balance_signals(prepare(walk)).distance["zmp"]
    new = balance_signals(prepare(result.motion, contacts=result.contacts)).distance["zmp"][start + 1 : stop]
    share = {name: np.mean(d[~np.isnan(d)] > tolerance) for name, d in (("walk", captured), ("new", new))}
    assert share["new"] <= share["walk"]


def test_follow_zmp_checks_its_window(walk_to_idle):
    character = Character.of(walk_to_idle.motion)
    with pytest.raises(ValueError, match="window"):
        follow_zmp(walk_to_idle.motion, walk_to_idle.contacts, 10, 11, character)


def test_preview_settings_are_nested_in_balance_settings():
    settings = replace(BalanceSettings(), preview=replace(PreviewSettings(), jerk_weight=1.0))
    assert settings.preview.jerk_weight == 1.0
    with pytest.raises(AttributeError):
        settings.preview.jerk_weight = 2.0


def test_the_nearest_point_target_balances_with_a_smaller_move_than_the_reference(walk_to_idle):
    """A ZMP outside is brought to the nearest point just inside the support (the default) rather than to the
    heel-to-ball reference: on the demo's window the measured whole-body ZMP (after the limb IK, measured again)
    ends outside on fewer frames than before, with a smaller move of the body than the reference target makes."""
    plain = walk_to_idle
    start, stop = plain.seams
    character = Character.of(plain.motion)
    moves = {}
    for toward in (False, True):
        settings = replace(BalanceSettings(), preview=replace(PreviewSettings(), toward_reference=toward))
        report = follow_zmp(plain.motion, plain.contacts, start, stop, character, settings=settings)
        before, after = report.before["zmp"], report.after["zmp"]
        assert after["share_outside"] * after["mean_outside"] < before["share_outside"] * before["mean_outside"]
        shift = report.motion.translations[start + 1 : stop, 0] - plain.motion.translations[start + 1 : stop, 0]
        moves[toward] = np.linalg.norm(shift, axis=-1).mean()
    assert 0 < moves[False] < moves[True]


def test_hip_drop_lets_a_bent_leg_straighten_up_to_its_reach():
    """A hip 0.9 of a 1.0 leg above its ankle, shifted 0.3 sideways: within the source's distance the hip must
    come down to sqrt(0.81 - 0.09); within a reach of 1.0 it need not come down at all; a shift beyond the reach
    comes down to what the reach allows."""
    hips = np.array([[[0.0, 0.0, 0.9], [0.0, 0.3, 0.9]]])
    ankles = np.array([[[0.0, 0.0, 0.0], [0.0, 0.3, 0.0]]])
    supporting = np.array([[True, False]])
    shift = np.array([[0.3, 0.0]])
    np.testing.assert_allclose(hip_drop(hips, ankles, shift, supporting), [0.9 - np.sqrt(0.81 - 0.09)])
    reach = np.ones((1, 2))
    np.testing.assert_allclose(hip_drop(hips, ankles, shift, supporting, reach), [0.0], atol=1e-12)
    far = np.array([[0.6, 0.0]])
    np.testing.assert_allclose(hip_drop(hips, ankles, far, supporting, reach), [0.9 - np.sqrt(1.0 - 0.36)])


def _tiled(motion: Motion, frames: int, first: int = 0) -> Motion:
    """``frames`` frames of ``motion`` repeated end to end, from its frame ``first``."""
    index = (first + np.arange(frames)) % motion.num_frames
    return Motion(motion.skeleton, motion.rotations[index], motion.translations[index], motion.fps)


def test_the_balance_of_a_transition_reads_only_its_window_of_a_long_clip():
    """The default transition's balance, done on its window and written into the result's arrays, equals the
    whole-motion computation bit for bit on a 20,000-frame tiling of CMU 01_01, and the same frames cut out
    short give the same frames (the lift of low fast feet, which runs after the balance, left out)."""
    clip = read_bvh(bundled_path("cmu-cgspeed__01_01"))
    a, b = _tiled(clip, 20000), _tiled(clip, 20000, 700)
    character = Character.of(a)
    cut = 10000, 10040, 30
    settings = Settings()
    settings = replace(settings, support=replace(settings.support, lift_low_feet=False))
    result = transition(a, b, *cut, character=character, settings=settings)
    held = transition(a, b, *cut, character=character, balance=False, settings=settings)
    start, end = result.seams
    whole = follow_zmp(held.motion, held.contacts, start, end, character)  # a copy of the whole motion
    for name in ("rotations", "translations"):
        balanced = getattr(result.motion, name)
        assert np.array_equal(balanced, getattr(whole.motion, name))
        assert np.array_equal(getattr(result.blend, name), getattr(held.blend, name))  # the blend is kept
        assert np.array_equal(balanced[: start + 1], getattr(held.motion, name)[: start + 1])
        assert np.array_equal(balanced[end:], getattr(held.motion, name)[end:])
    assert not np.array_equal(result.motion.rotations, held.motion.rotations)  # the balance moved the new frames
    assert np.array_equal(result.contacts.array, held.contacts.array)  # found before the balance, once
    # the frames the balance reads, and a margin, cut out of the long motion: the same balanced frames
    first, last = balance_span(held.motion.num_frames, start, end, held.motion.fps)
    assert 0 < first < start and end < last < held.motion.num_frames
    low, high = first - 40, last + 40
    short = follow_zmp(held.motion[low:high], held.contacts[low:high], start - low, end - low, character)
    assert np.array_equal(short.motion.rotations, result.motion.rotations[low:high])
    assert np.array_equal(short.motion.translations, result.motion.translations[low:high])
    assert short.after == result.balance.after and short.before == result.balance.before
    assert [frame + low for frame, _ in short.skipped] == [frame for frame, _ in result.balance.skipped]


def test_follow_zmp_in_place_writes_the_same_frames_into_the_motion(walk_to_idle):
    plain = walk_to_idle
    start, stop = plain.seams
    character = Character.of(plain.motion)
    before = plain.motion.rotations.copy(), plain.motion.translations.copy()
    copied = follow_zmp(plain.motion, plain.contacts, start, stop, character)
    assert np.array_equal(plain.motion.rotations, before[0]) and np.array_equal(plain.motion.translations, before[1])
    owned = plain.motion.with_arrays(before[0].copy(), before[1].copy())
    written = follow_zmp(owned, plain.contacts, start, stop, character, in_place=True)
    assert written.motion is owned
    assert np.array_equal(owned.rotations, copied.motion.rotations)
    assert np.array_equal(owned.translations, copied.motion.translations)


def test_a_transition_balanced_without_support_feet_keeps_its_blend(walk_to_idle):
    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    cut = walk_to_idle.cut
    frames = cut.from_frame, cut.to_frame, cut.length
    blend = transition(walk, idle, *frames, support=False, balance=False).motion
    balanced = transition(walk, idle, *frames, support=False)
    assert np.array_equal(balanced.blend.rotations, blend.rotations)
    assert np.array_equal(balanced.blend.translations, blend.translations)
    for name in ("rotations", "translations"):  # balanced in arrays of its own
        assert not np.shares_memory(getattr(balanced.motion, name), getattr(balanced.blend, name))


def test_a_seam_hold_is_tried_where_the_feet_would_not_stay_exact_without():
    """GAMES-105 idle → walk: a support foot lifts nine frames after the first seam. Without a hold there the limb
    IK cannot keep it exact (its correction would blend out past the seam), and the path is dropped; the default
    then plans again with the next hold of PreviewSettings.seam_holds, which balances the window at full size."""
    idle, walk = read_bvh(bundled_path("games105__idle")), read_bvh(bundled_path("games105__walk60"))
    plain = transition(idle, walk, length=60, balance=False)
    start, stop = plain.seams
    character = Character.of(plain.motion)
    holds = PreviewSettings().seam_holds
    assert holds[0] == 0.0 and len(holds) > 1
    reports = {}
    for tried in ((0.0,), holds[1:2], holds):
        settings = replace(BalanceSettings(), preview=replace(PreviewSettings(), seam_holds=tried))
        reports[tried] = follow_zmp(plain.motion, plain.contacts, start, stop, character, settings=settings)
    assert any("scaled by 0 " in reason for _, reason in reports[(0.0,)].skipped)
    report = reports[holds]
    assert not any("scaled" in reason for _, reason in report.skipped) and report.loose_feet == ()
    np.testing.assert_array_equal(report.motion.translations, reports[holds[1:2]].motion.translations)
    before, after = report.before["zmp"], report.after["zmp"]
    assert after["share_outside"] * after["mean_outside"] < before["share_outside"] * before["mean_outside"]

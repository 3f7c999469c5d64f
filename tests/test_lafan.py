"""LaFAN1's benchmark protocol: windows, centring and facing, and the metrics against loop references."""

from __future__ import annotations

import numpy as np
import pytest

from segue import read_bvh
from segue.data import bundled_path
from segue.metrics.lafan import (
    at_protocol_rate,
    global_transforms,
    join_windows,
    l2p,
    l2q,
    make_windows,
    npss,
    position_stats,
)
from segue.model.rotation import quat_rotate
from segue.synthesis.placement import find_facing


def test_windows_are_centred_and_face_plus_x():
    motion = at_protocol_rate(read_bvh(bundled_path("games105__walk_and_turn_left.bvh")))  # 100 → 30 fps
    assert motion.fps == 30.0 and motion.num_frames == 126
    facing = find_facing(motion)
    windows = make_windows(motion, facing, "turn")
    assert [start for _, start in windows.origins] == [0, 40]  # a window starts at i while i + 65 < 126
    assert windows.rotations.shape == (2, 65, motion.skeleton.num_joints, 4)
    scene = facing.scene
    for w in range(len(windows)):
        rot, trans = windows.rotations[w], windows.translations[w]
        centre = scene.ground(facing.world(motion.skeleton, rot, trans)[1]).mean(axis=0)
        assert np.abs(centre).max() < 1e-9
        forward = facing.world(motion.skeleton, rot[9:10], trans[9:10])[0]
        direction = scene.horizontal(quat_rotate(forward, facing.axis))[0]
        direction /= np.linalg.norm(direction)
        assert np.allclose(direction, [1.0, 0.0, 0.0], atol=1e-9)
    # The window's own motion is unchanged by centring and turning: same local poses below the root.
    assert np.allclose(windows.rotations[1, :, 1:], motion.rotations[40:105, 1:])
    both = join_windows([windows, windows])
    assert len(both) == 4


def test_metrics_match_loop_references():
    rng = np.random.default_rng(3)
    windows, frames, joints = 3, 7, 4
    truth_q = rng.normal(size=(windows, frames, joints, 4))
    predicted_q = truth_q + 0.1 * rng.normal(size=truth_q.shape)
    truth_p = rng.normal(size=(windows, frames, joints, 3))
    predicted_p = truth_p + 0.1 * rng.normal(size=truth_p.shape)
    mean, std = position_stats(truth_p)

    expected_l2q = np.mean([[np.sqrt(np.sum((predicted_q[w, f] - truth_q[w, f]) ** 2)) for f in range(frames)]
                            for w in range(windows)])
    assert np.isclose(l2q(predicted_q, truth_q), expected_l2q)
    flat_mean = truth_p.reshape(-1, joints * 3).mean(axis=0)
    flat_std = truth_p.reshape(-1, joints * 3).std(axis=0)
    assert np.allclose(mean, flat_mean) and np.allclose(std, flat_std)
    expected_l2p = np.mean([[np.linalg.norm((predicted_p[w, f].ravel() - truth_p[w, f].ravel()) / flat_std)
                             for f in range(frames)] for w in range(windows)])
    assert np.isclose(l2p(predicted_p, truth_p, mean, std), expected_l2p)

    # NPSS: per window and dimension, the L1 distance of the normalised cumulative power spectra (real parts
    # of the FFT squared), averaged with the truth's total power as weights.
    distances, weights = [], []
    for w in range(windows):
        for d in range(joints * 4):
            a = truth_q[w].reshape(frames, -1)[:, d]
            b = predicted_q[w].reshape(frames, -1)[:, d]
            power_a = np.array([sum(a[t] * np.cos(2 * np.pi * k * t / frames) for t in range(frames)) ** 2
                                for k in range(frames)])
            power_b = np.array([sum(b[t] * np.cos(2 * np.pi * k * t / frames) for t in range(frames)) ** 2
                                for k in range(frames)])
            distances.append(np.abs(np.cumsum(power_a / power_a.sum()) - np.cumsum(power_b / power_b.sum())).sum())
            weights.append(power_a.sum())
    assert np.isclose(npss(truth_q, predicted_q), np.average(distances, weights=weights))
    assert npss(truth_q, truth_q) == 0.0 and l2q(truth_q, truth_q) == 0.0


def test_global_transforms_ignore_quaternion_signs():
    motion = read_bvh(bundled_path("games105__walk60.bvh"))[:20]
    flipped = motion.rotations.copy()
    flipped[1::3] *= -1.0  # not the first frame: the sequence takes its sign from it
    a = global_transforms(motion.skeleton, motion.rotations[None], motion.translations[None])
    b = global_transforms(motion.skeleton, flipped[None], motion.translations[None])
    assert np.allclose(a[0], b[0]) and np.allclose(a[1], b[1])


def test_joined_windows_of_clips_listing_joints_in_another_order_keep_their_poses():
    # GAMES-105's walk60 lists the arms before the right leg; joined after turn_left, its windows are
    # reordered to turn_left's joints, and their world positions are walk60's own.
    first = at_protocol_rate(read_bvh(bundled_path("games105__walk_and_turn_left.bvh")))
    other = at_protocol_rate(read_bvh(bundled_path("games105__walk60.bvh")))
    assert first.skeleton.names != other.skeleton.names
    mine = make_windows(first, find_facing(first), "turn")
    theirs = make_windows(other, find_facing(other), "walk60")
    both = join_windows([mine, theirs])
    _, joined = global_transforms(both.skeleton, both.rotations[len(mine):], both.translations[len(mine):])
    _, own = global_transforms(other.skeleton, theirs.rotations, theirs.translations)
    order = [other.skeleton.names.index(n) for n in first.skeleton.names]
    assert np.allclose(joined, own[:, :, order], atol=1e-9)


def test_joining_windows_of_another_skeleton_names_the_clip():
    first = at_protocol_rate(read_bvh(bundled_path("games105__walk_and_turn_left.bvh")))
    cmu = at_protocol_rate(read_bvh(bundled_path("cmu-cgspeed__walk.bvh")))
    windows = [make_windows(first, find_facing(first), "turn"), make_windows(cmu, find_facing(cmu), "cmu walk")]
    with pytest.raises(ValueError, match="cmu walk: the clips have different skeletons"):
        join_windows(windows)


def test_padded_windows_keep_the_clip_around_the_protocol_window():
    """With ``pad`` each window carries the clip's frames around it, turned with it: its middle frames are the
    protocol's window, its root's steps over the ground are the clip's own (a turn keeps distances), and where
    the clip has no frames its first one is repeated."""
    motion = at_protocol_rate(read_bvh(bundled_path("games105__walk_and_turn_left.bvh")))
    facing = find_facing(motion)
    plain, padded = make_windows(motion, facing, "turn"), make_windows(motion, facing, "turn", pad=18)
    assert padded.rotations.shape[1] == 65 + 36 and padded.origins == plain.origins
    np.testing.assert_allclose(padded.rotations[:, 18:83], plain.rotations, atol=1e-12)
    np.testing.assert_allclose(padded.translations[:, 18:83], plain.translations, atol=1e-12)
    scene, root = facing.scene, motion.skeleton.roots[0]
    start = plain.origins[1][1]
    clip_steps = np.linalg.norm(np.diff(scene.ground(motion.translations[start - 18 : start + 83, root]), axis=0), axis=-1)
    window_steps = np.linalg.norm(np.diff(scene.ground(padded.translations[1, :, root]), axis=0), axis=-1)
    np.testing.assert_allclose(window_steps, clip_steps, atol=1e-9)
    np.testing.assert_array_equal(padded.translations[0, :18], np.repeat(padded.translations[0, 18:19], 18, axis=0))


def test_captured_windows_read_balanced_in_their_clip_at_the_validated_tolerance():
    """The truth of a clean capture (CMU 01_01's jumps, on its own rig) measured on the 45-frame gaps of LaFAN1
    windows with the clip around them (the ZMP filter's reach; windows 1-7, which have the clip's frames on both
    sides): beyond the validated tolerance the ZMP lies on about the clip's own share (5 %, docs/balance.md),
    while at zero tolerance the same frames read several times as many outside."""
    from segue.balance.zmp import filter_reach
    from segue.metrics.measure import balance_signals, prepare
    from segue.metrics.settings import MeasureSettings

    motion = at_protocol_rate(read_bvh(bundled_path("cmu-cgspeed__01_01.bvh")))
    pad = filter_reach(motion.fps)
    facing = find_facing(motion)
    windows = make_windows(motion, facing, "jumps", pad=pad)
    distances = []
    for index in range(1, 8):
        distance = balance_signals(prepare(windows.motion(index), scene=facing.scene)).distance["zmp"]
        distances.append(distance[pad + 9 : pad + 56])
    distance = np.concatenate(distances)
    distance = distance[~np.isnan(distance)]
    assert distance.size >= 200
    beyond = np.mean(distance > MeasureSettings().balance_tolerance)
    assert beyond <= 0.08
    assert np.mean(distance > 0) >= 2 * beyond

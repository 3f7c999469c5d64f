"""Motion arrays: slicing, joining, resampling."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from segue import Motion, concatenate, read_bvh, resample, world_positions
from segue.data import bundled_path
from segue.model.skeleton import Skeleton


@pytest.fixture(scope="module")
def cmu():
    return read_bvh(bundled_path("cmu-cgspeed__01_01"))  # 120 fps


def test_resample_120_to_30_keeps_every_fourth_frame_exactly(cmu):
    slow = resample(cmu, 30.0)
    assert slow.fps == 30.0
    assert slow.num_frames == (cmu.num_frames - 1) // 4 + 1
    assert np.array_equal(slow.rotations, cmu.rotations[::4])
    assert np.array_equal(slow.translations, cmu.translations[::4])
    assert np.array_equal(world_positions(slow, True), world_positions(cmu, True)[::4])


def test_resample_between_frames_is_slerp_and_lerp(cmu):
    clip = cmu[100:160]
    out = resample(clip, 50.0)  # 120 → 50 fps: new frame k at source position 2.4 k
    position = np.arange(out.num_frames) * 2.4
    assert position[-1] <= clip.num_frames - 1
    for j in (0, 5, 17):
        reference = Slerp(np.arange(clip.num_frames), Rotation.from_quat(clip.rotations[:, j], scalar_first=True))
        ours = Rotation.from_quat(out.rotations[:, j], scalar_first=True)
        assert (ours.inv() * reference(position)).magnitude().max() < 1e-9
    for axis in range(3):
        expected = np.interp(position, np.arange(clip.num_frames), clip.translations[:, 0, axis])
        assert np.allclose(out.translations[:, 0, axis], expected)
    assert out.duration <= clip.duration + 1e-12


def test_resample_up_and_back(cmu):
    clip = cmu[:41]
    up = resample(clip, 240.0)
    assert up.num_frames == 81
    assert np.array_equal(up.rotations[::2], clip.rotations)
    assert np.array_equal(resample(up, 120.0).translations, clip.translations)


def test_resample_to_the_same_rate_is_the_identity(cmu):
    clip = cmu[:50]
    same = resample(clip, clip.fps)
    assert np.array_equal(same.rotations, clip.rotations)
    assert np.array_equal(same.translations, clip.translations)


@pytest.mark.parametrize("fps", [0.0, -30.0, float("nan"), float("inf")])
def test_resample_refuses_bad_rates(cmu, fps):
    with pytest.raises(ValueError, match="fps: expected a finite number > 0"):
        resample(cmu[:10], fps)


def test_slicing(cmu):
    part = cmu[10:20]
    assert part.num_frames == len(part) == 10
    assert np.array_equal(part.rotations, cmu.rotations[10:20])
    assert part.skeleton is cmu.skeleton and part.fps == cmu.fps and part.source == cmu.source
    assert cmu[5].num_frames == 1 and np.array_equal(cmu[5].translations[0], cmu.translations[5])
    picked = cmu[np.array([3, 1, 2])]
    assert np.array_equal(picked.translations, cmu.translations[[3, 1, 2]])
    assert cmu[::10].num_frames == len(range(0, cmu.num_frames, 10))
    assert part.duration == pytest.approx(9 / 120)


def test_concatenate_joins_end_to_end(cmu):
    joined = concatenate([cmu[:10], cmu[50:60], cmu[:5]])
    assert joined.num_frames == 25
    assert np.array_equal(joined.rotations[10:20], cmu.rotations[50:60])
    assert np.array_equal(joined.translations[20:], cmu.translations[:5])


def test_concatenate_refuses_other_skeletons_and_rates(cmu):
    games = read_bvh(bundled_path("games105__walk60"))
    with pytest.raises(ValueError, match="different skeletons"):
        concatenate([cmu[:5], games[:5]])
    with pytest.raises(ValueError, match="at 120 and 30 fps: resample first"):
        concatenate([cmu[:40], resample(cmu[:40], 30.0)])
    with pytest.raises(ValueError, match="nothing to concatenate"):
        concatenate([])


def test_motion_checks_its_arrays():
    skeleton = Skeleton(("a", "b"), [-1, 0], np.zeros((2, 3)), (("Xrotation",), ()))
    with pytest.raises(ValueError, match=r"rotations must be shaped \(F, 2, 4\)"):
        Motion(skeleton, np.zeros((3, 3, 4)), np.zeros((3, 3, 3)), 30.0)
    with pytest.raises(ValueError, match="translations must be shaped"):
        Motion(skeleton, np.zeros((3, 2, 4)), np.zeros((4, 2, 3)), 30.0)
    with pytest.raises(ValueError, match="fps: expected a finite number > 0"):
        Motion(skeleton, np.zeros((3, 2, 4)), np.zeros((3, 2, 3)), 0.0)


def test_with_arrays_and_root_positions(cmu):
    clip = cmu[:3]
    moved = clip.with_arrays(translations=clip.translations + 1.0)
    assert np.array_equal(moved.rotations, clip.rotations)
    assert np.array_equal(moved.root_positions(), clip.translations[:, 0] + 1.0)


def test_skeleton_checks_and_helpers():
    with pytest.raises(ValueError, match="parents must come before their children"):
        Skeleton(("a", "b"), [1, -1], np.zeros((2, 3)), ((), ()))
    with pytest.raises(ValueError, match="'a' appears twice"):
        Skeleton(("a", "a"), [-1, 0], np.zeros((2, 3)), ((), ()))
    with pytest.raises(ValueError, match="bad channel list"):
        Skeleton(("a",), [-1], np.zeros((1, 3)), (("Wrotation",),))
    skeleton = Skeleton(("a", "b", "c", "d"), [-1, 0, 1, 0], np.zeros((4, 3)), ((), ("Zrotation",), (), ()))
    assert skeleton.children == ((1, 3), (2,), (), ())
    assert skeleton.chain(0, 2) == [0, 1, 2]
    assert list(skeleton.descendants(1)) == [False, True, True, False]
    with pytest.raises(KeyError, match="no joint named 'e'"):
        skeleton.index("e")
    with pytest.raises(ValueError, match="is not below"):
        skeleton.chain(1, 3)

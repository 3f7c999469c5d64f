"""The numpy stand-ins for scipy.ndimage on the command line's path (widening and numbering runs of frames, the
correlation, Gaussian, running mean and running minimum and maximum along frames of segue.kinematics.smoothing), against
scipy.ndimage bit for bit, on the contacts, joint tracks and foot heights of real clips and on random masks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import (binary_dilation, convolve1d, correlate1d, gaussian_filter1d, label, maximum_filter1d,
                           minimum_filter1d, uniform_filter1d)

from segue import read_bvh
from segue.data import bundled_path
from segue.feet.detection import detect_contacts
from segue.kinematics.forward import world_positions
from segue.kinematics.smoothing import correlate_frames, gaussian_frames, running_extreme, running_mean
from segue.model.intervals import label_runs, widen

CLIPS = ("cmu-cgspeed__01_01", "games105__walk60", "games105__idle", "games105__run_forward")


def masks():
    """The feet's and the contact points' contacts of bundled clips, and random masks of several densities."""
    found = [detect_contacts(read_bvh(bundled_path(clip))) for clip in CLIPS]
    rng = np.random.default_rng(15)
    return ([contacts.feet for contacts in found] + [contacts.array for contacts in found]
            + [rng.random((length, 2)) < share for length in (1, 2, 9, 120) for share in (0.1, 0.5, 0.9, 1.0)])


@pytest.mark.parametrize("reach", [1, 2, 6, 15, 200])
def test_widen_is_binary_dilation(reach):
    for mask in masks():
        assert np.array_equal(widen(mask, reach), binary_dilation(mask, np.ones((2 * reach + 1, 1), dtype=bool)))
        assert np.array_equal(widen(mask[:, 0], reach), binary_dilation(mask[:, 0], iterations=reach))


def test_label_runs_is_label():
    for mask in masks():
        for column in mask.T:
            labels, runs = label(column)
            mine = label_runs(column)
            assert np.array_equal(mine[0], labels) and mine[0].dtype == labels.dtype and mine[1] == runs


@pytest.mark.parametrize("clip", CLIPS)
def test_running_extremes_of_foot_heights_are_scipys(clip):
    heights = world_positions(read_bvh(bundled_path(clip)))[:, :, 1]
    lowest = heights.min(axis=1)
    lowest[::7] = np.inf  # frames without a slow foot point, as the detection marks them
    for reach in (0, 1, 5, 30, 5000):
        assert np.array_equal(running_extreme(lowest, reach), minimum_filter1d(lowest, 2 * reach + 1, mode="nearest"))
        assert np.array_equal(running_extreme(heights, reach, largest=True),
                              maximum_filter1d(heights, 2 * reach + 1, axis=0, mode="nearest"))


@pytest.mark.parametrize("clip", CLIPS)
def test_gaussian_and_correlation_of_joint_tracks_are_scipys(clip):
    """Joint tracks of a real clip (whole and its first frames), Gaussians as the support feet smooth with
    (truncated at 2 and 3 standard deviations, nearest ends), savgol-like antisymmetric, symmetric and
    lopsided kernels with zero or nearest ends."""
    tracks = world_positions(read_bvh(bundled_path(clip)))
    rng = np.random.default_rng(15)
    antisymmetric = np.arange(-6.0, 7.0) / 182.0
    kernels = (antisymmetric, np.abs(antisymmetric), rng.normal(size=5), np.array([1.0]))
    for values in (tracks, tracks[:3], tracks[:1]):
        for sigma in (0.5, 1.5, 4.0, 12.5):
            for truncate in (2.0, 3.0, 4.0):
                assert np.array_equal(gaussian_frames(values, sigma, truncate),
                                      gaussian_filter1d(values, sigma, axis=0, mode="nearest", truncate=truncate))
        for kernel in kernels:
            for ends in ("constant", "nearest"):
                assert np.array_equal(correlate_frames(values, kernel, ends), correlate1d(values, kernel, axis=0,
                                                                                          mode=ends))
            assert np.array_equal(correlate_frames(values, kernel[::-1]), convolve1d(values, kernel, axis=0,
                                                                                     mode="constant"))
    with pytest.raises(ValueError, match="ends 'wrap'"):
        correlate_frames(tracks, antisymmetric, "wrap")


@pytest.mark.parametrize("ends", ["constant", "nearest"])
def test_running_mean_is_uniform_filter(ends):
    """Odd and even sizes, shorter and longer than the clip, on joint tracks of real clips and random values."""
    rng = np.random.default_rng(16)
    tracks = [world_positions(read_bvh(bundled_path(clip)))[:, :6].reshape(-1, 18) for clip in CLIPS]
    tracks += [rng.normal(size=(length, 3)) * scale for length in (1, 2, 7, 300) for scale in (1e-3, 1.0, 1e3)]
    for values in tracks:
        for size in (1, 2, 5, 6, 31, 400):
            expected = uniform_filter1d(values, size, axis=0, mode=ends)
            assert np.array_equal(running_mean(values, size, ends), expected), (values.shape, size)

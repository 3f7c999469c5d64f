"""The Savitzky–Golay derivative and the zero-phase Butterworth filter of segue.kinematics.derivatives against
scipy.signal's savgol_filter, butter and filtfilt, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, filtfilt, savgol_filter

from segue import read_bvh
from segue.data import bundled_path
from segue.kinematics.derivatives import (butterworth_low_pass, low_pass_derivatives, savgol_derivative,
                                          zero_phase_filter)
from segue.kinematics.forward import world_positions


@pytest.mark.parametrize(("frames", "length", "polyorder", "deriv", "shape"), [
    (65, 15, 2, 1, (2, 2)), (300, 31, 2, 1, (5, 2)), (40, 5, 3, 1, (3,)), (40, 5, 3, 2, (3, 3)),
    (7, 7, 2, 1, (2, 2)), (50, 9, 3, 0, (4,)), (20, 3, 2, 1, (1, 2)), (20, 5, 1, 2, (2,)),
    (400, 25, 2, 1, (22, 2)), (1000, 61, 4, 2, (3,)), (90, 11, 5, 3, (31, 2)),
])
def test_savgol_derivative_is_scipys_bit_for_bit(frames, length, polyorder, deriv, shape):
    values = np.random.default_rng(frames + length).normal(size=(frames, *shape)) * 100.0
    expected = savgol_filter(values, length, polyorder, deriv=deriv, delta=1 / 120, axis=0, mode="interp")
    assert np.array_equal(savgol_derivative(values, length, polyorder, deriv, 1 / 120), expected)


def test_savgol_derivative_of_real_joint_tracks_is_scipys_bit_for_bit():
    motion = read_bvh(bundled_path("cmu-cgspeed__walk"))
    ground = world_positions(motion)[:, :, [0, 2]]
    expected = savgol_filter(ground, 13, 2, deriv=1, delta=1 / motion.fps, axis=0)
    assert np.array_equal(savgol_derivative(ground, 13, 2, 1, 1 / motion.fps), expected)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_butterworth_coefficients_are_scipys_bit_for_bit(order):
    for cutoff in np.linspace(0.01, 0.99, 99):
        b, a = butter(order, cutoff)
        mine = butterworth_low_pass(order, cutoff)
        assert np.array_equal(mine[0], b) and np.array_equal(mine[1], a), cutoff
        assert mine[0].dtype == b.dtype and mine[1].dtype == a.dtype


@pytest.mark.parametrize(("clip", "frames"), [("cmu-cgspeed__01_01", None), ("games105__walk60", None),
                                              ("games105__walk60", 40), ("games105__idle", 4)])
def test_zero_phase_filter_of_real_joint_tracks_is_filtfilt_bit_for_bit(clip, frames):
    """World positions and joint rotations of bundled clips (whole, a window, the shortest), at the cut-offs
    of the zero moment point (4 Hz by default) and above."""
    motion = read_bvh(bundled_path(clip))[:frames]
    for values in (world_positions(motion), motion.rotations):
        for cutoff in (4.0, 6.0, 12.0):
            b, a = butter(2, cutoff / (0.5 * motion.fps))
            padding = min(len(values) - 1, 3 * max(len(a), len(b)))
            expected = filtfilt(b, a, values, axis=0, padlen=padding)
            assert np.array_equal(zero_phase_filter(b, a, values, padding), expected), (values.shape, cutoff)
    smooth, velocity, _ = low_pass_derivatives(world_positions(motion), motion.fps, 4.0)
    b, a = butter(2, 4.0 / (0.5 * motion.fps))
    padding = min(motion.num_frames - 1, 3 * max(len(a), len(b)))
    assert np.array_equal(smooth, filtfilt(b, a, world_positions(motion), axis=0, padlen=padding))
    assert np.array_equal(velocity, np.gradient(smooth, 1 / motion.fps, axis=0, edge_order=2))

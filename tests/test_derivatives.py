"""The Savitzky–Golay derivative of segue.kinematics.derivatives against scipy.signal.savgol_filter."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import savgol_filter

from segue import read_bvh
from segue.data import bundled_path
from segue.kinematics.derivatives import savgol_derivative
from segue.kinematics.forward import world_positions


@pytest.mark.parametrize(("frames", "length", "polyorder", "deriv", "shape"), [
    (65, 15, 2, 1, (2, 2)), (300, 31, 2, 1, (5, 2)), (40, 5, 3, 1, (3,)), (40, 5, 3, 2, (3, 3)),
    (7, 7, 2, 1, (2, 2)), (50, 9, 3, 0, (4,)), (20, 3, 2, 1, (1, 2)), (20, 5, 1, 2, (2,)),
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

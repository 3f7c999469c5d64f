"""Finite differences over frames: velocity, acceleration and jerk of joint positions, and the derivatives of
low-pass filtered signals (the zero moment point's)."""

from __future__ import annotations

import numpy as np


def joint_differences(positions: np.ndarray, order: int) -> np.ndarray:
    """Norms of the ``order``-th finite difference of joint positions along frames.

    Parameters
    ----------
    positions : numpy.ndarray, shape (F, J, 3)
        World positions.
    order : int
        1 velocity, 2 acceleration, 3 jerk (per frame).

    Returns
    -------
    numpy.ndarray, shape (F - order, J)
        Units of ``positions`` per frame^order (empty when ``F <= order``).
    """
    if positions.shape[0] <= order:
        return np.zeros((0, positions.shape[1]))
    return np.linalg.norm(np.diff(positions, n=order, axis=0), axis=-1)


def joint_jerk(positions: np.ndarray, fps: float) -> np.ndarray:
    """Joint-averaged jerk of joint positions: the norm of each joint's third difference times ``fps³``, averaged
    over joints.

    Parameters
    ----------
    positions : numpy.ndarray, shape (F, J, 3)
        World positions, file units.
    fps : float
        Frames per second.

    Returns
    -------
    numpy.ndarray, shape (F - 3,)
        File units per s³; stencil ``i`` spans frames ``i .. i + 3``.
    """
    return joint_differences(positions, 3).mean(axis=1) * fps**3


def low_pass_derivatives(values: np.ndarray, fps: float, cutoff: float, order: int = 2
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Values smoothed by a zero-phase Butterworth low-pass filter, and their first and second time derivatives.

    The filter (``order`` per pass, run forwards and backwards: no lag, twice the order, −6 dB at ``cutoff``)
    extends the ends by scipy's odd reflection over at most three filter lengths; the derivatives are central
    differences of the smoothed values (second-order one-sided stencils at the ends). At a cut-off at or above
    the Nyquist frequency the values are not filtered.

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Values per frame.
    fps : float
        Frames per second.
    cutoff : float
        Cut-off frequency, Hz.
    order : int
        Butterworth order of each pass.

    Returns
    -------
    smooth, velocity, acceleration : numpy.ndarray, shape (F, ...)
        Units of ``values``, per second and per second squared; zero derivatives for fewer than 3 frames.
    """
    from scipy.signal import butter, filtfilt

    values = np.asarray(values, dtype=float)
    frames = len(values)
    if frames < 3:
        return values.copy(), np.zeros_like(values), np.zeros_like(values)
    smooth = values
    if cutoff < 0.5 * fps:
        b, a = butter(order, cutoff / (0.5 * fps))
        smooth = filtfilt(b, a, values, axis=0, padlen=min(frames - 1, 3 * max(len(a), len(b))))
    return smooth, np.gradient(smooth, 1.0 / fps, axis=0, edge_order=2), second_difference(smooth, fps)


def second_difference(values: np.ndarray, fps: float) -> np.ndarray:
    """Second time derivative of ``values (F, ...)`` (``F ≥ 3``) by central differences, second-order one-sided
    stencils at the ends (``F ≥ 4``; the neighbour's value for three frames), per second squared."""
    result = np.empty_like(values)
    result[1:-1] = values[2:] - 2.0 * values[1:-1] + values[:-2]
    if len(values) >= 4:
        result[0] = 2.0 * values[0] - 5.0 * values[1] + 4.0 * values[2] - values[3]
        result[-1] = 2.0 * values[-1] - 5.0 * values[-2] + 4.0 * values[-3] - values[-4]
    else:
        result[0], result[-1] = result[1], result[-2]
    return result * fps**2

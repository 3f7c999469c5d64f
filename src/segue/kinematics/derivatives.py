"""Derivatives over frames: finite differences of joint positions (velocity, acceleration, jerk), the
Savitzky–Golay derivative of any per-frame signal, and the derivatives of low-pass filtered signals (the zero
moment point's)."""

from __future__ import annotations

from functools import lru_cache
from math import factorial

import numpy as np

from .smoothing import correlate_frames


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


def savgol_derivative(values: np.ndarray, length: int, polyorder: int, deriv: int, delta: float) -> np.ndarray:
    """The Savitzky–Golay derivative of ``values`` along frames, the same numbers as
    ``scipy.signal.savgol_filter(values, length, polyorder, deriv=deriv, delta=delta, axis=0, mode="interp")``
    (scipy 1.17's computation step by step), without importing ``scipy.signal`` (its import loads
    ``scipy.stats``), ``scipy.ndimage`` or ``scipy.linalg``, whose imports cost more than a command's work: its
    least-squares fits are NumPy's ``lstsq``, the same LAPACK driver (``gelsd``) as scipy's, given scipy's
    cut-off of small singular values.

    Inside, the convolution with the least-squares coefficients of a centred window of ``length`` frames; in the
    ``length // 2`` frames at each end, the derivative of the polynomial fitted to the first or last ``length``
    frames (Savitzky & Golay 1964).

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Float samples, one per frame.
    length : int
        The window, odd, ``polyorder < length <= F``.
    polyorder : int
        Degree of the fitted polynomials.
    deriv : int
        Order of the derivative, ``0 <= deriv``.
    delta : float
        Seconds (or any unit) between frames.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
        Units of ``values`` per ``delta ** deriv``.
    """
    values = np.asarray(values, dtype=np.float64)
    half = length // 2
    if deriv > polyorder:
        return np.zeros_like(values)
    result = correlate_frames(values, _savgol_coefficients(length, polyorder, deriv, delta)[::-1])  # the convolution
    count = values.shape[0]
    for start, first, stop in ((0, 0, half), (count - length, count - half, count)):
        window = values[start:start + length].reshape(length, -1)
        result[first:stop] = _edge_fit(window, polyorder, deriv, first - start, stop - start, delta).reshape(
            (stop - first, *values.shape[1:]))
    return result


@lru_cache(maxsize=64)
def _savgol_coefficients(length: int, polyorder: int, deriv: int, delta: float) -> np.ndarray:
    """The least-squares weights ``(length,)`` of the ``deriv``-th derivative at the centre of a window of
    ``length`` frames (read-only: shared by every call with the same window)."""
    half = length // 2
    steps = np.flip(np.arange(-half, length - half, dtype=np.float64))
    design = steps ** np.arange(polyorder + 1, dtype=np.float64).reshape(-1, 1)
    unit = np.zeros(polyorder + 1)
    unit[deriv] = factorial(deriv) / delta**deriv
    coefficients = np.linalg.lstsq(design, unit, rcond=np.finfo(np.float64).eps)[0]  # scipy's default cond
    coefficients.flags.writeable = False
    return coefficients


@lru_cache(maxsize=64)
def _scaled_vander(length: int, polyorder: int) -> tuple[np.ndarray, np.ndarray]:
    """The Vandermonde matrix ``(length, polyorder + 1)`` of frames ``0 .. length - 1``, its columns divided by
    their norms, and those norms (as ``np.polyfit`` scales them; read-only)."""
    frames = np.arange(length, dtype=np.float64)
    vander = frames[:, None] ** np.flip(np.arange(polyorder + 1, dtype=np.float64))[None, :]
    scale = np.sqrt(np.sum(vander * vander, axis=0))
    vander /= scale
    vander.flags.writeable = scale.flags.writeable = False
    return vander, scale


def _edge_fit(window: np.ndarray, polyorder: int, deriv: int, first: int, stop: int, delta: float) -> np.ndarray:
    """The ``deriv``-th derivative, at frames ``first .. stop - 1`` of ``window (L, C)``, of each column's
    least-squares polynomial of degree ``polyorder`` (columns scaled as ``np.polyfit`` does), per
    ``delta ** deriv``: ``(stop - first, C)``."""
    vander, scale = _scaled_vander(window.shape[0], polyorder)
    polynomial = (np.linalg.lstsq(vander, window, rcond=window.shape[0] * np.finfo(np.float64).eps)[0].T / scale).T
    degree = polynomial.shape[0]
    if deriv >= degree:
        polynomial = np.zeros_like(polynomial[:1])
    elif deriv:
        polynomial = polynomial[:-deriv].copy()
        for k in range(deriv):
            polynomial *= np.arange(degree - k - 1, deriv - k - 1, -1, dtype=np.float64).reshape(-1, 1)
    at = np.arange(first, stop, dtype=np.float64).reshape(-1, 1)
    curve = np.zeros_like(at)
    for coefficient in polynomial:
        curve = curve * at + coefficient
    return curve / delta**deriv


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
    values = np.asarray(values, dtype=float)
    frames = len(values)
    if frames < 3:
        return values.copy(), np.zeros_like(values), np.zeros_like(values)
    smooth = values
    if cutoff < 0.5 * fps:
        b, a = butterworth_low_pass(order, cutoff / (0.5 * fps))
        smooth = zero_phase_filter(b, a, values, min(frames - 1, 3 * max(len(a), len(b))))
    return smooth, np.gradient(smooth, 1.0 / fps, axis=0, edge_order=2), second_difference(smooth, fps)


def butterworth_low_pass(order: int, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """The digital Butterworth low-pass filter's coefficients, the same numbers as ``scipy.signal.butter(order,
    cutoff)`` (scipy 1.17's computation step by step: the analogue prototype's poles, pre-warped to the
    cut-off, moved to the z-plane by the bilinear transform, multiplied out), without importing
    ``scipy.signal``, whose import (it loads ``scipy.stats``) costs more than a command's work.

    Parameters
    ----------
    order : int
        The filter's order, ``>= 1``.
    cutoff : float
        The cut-off frequency (−3 dB) as a fraction of the Nyquist frequency, ``0 < cutoff < 1``.

    Returns
    -------
    b, a : numpy.ndarray, shape (order + 1,)
        Numerator and denominator of the transfer function in powers of ``z⁻¹`` (``a[0] = 1``).
    """
    steps = np.arange(-order + 1, order, 2, dtype=np.float64)
    warped = float(2 * 2.0 * np.tan(np.pi * np.asarray(cutoff, dtype=np.float64) / 2.0))
    poles = warped * -np.exp(1j * np.pi * steps / (2 * order))
    gain = 1.0 * warped**order
    digital_poles = (4.0 + poles) / (4.0 - poles)
    gain = gain * np.real(np.prod(np.ones(0)) / np.prod(4.0 - poles))
    b = np.multiply(np.atleast_1d(np.asarray(gain, dtype=np.float64)), _polynomial(-np.ones(order)))
    a = _polynomial(digital_poles)
    if np.all(np.sort(digital_poles.imag) == np.sort(np.conj(digital_poles).imag)):
        a = np.real(a).copy()
    return b, a


def _polynomial(roots: np.ndarray) -> np.ndarray:
    """The coefficients of ``prod (z - root)``, highest power first, multiplied out one root after the other."""
    product = np.ones((1,), dtype=roots.dtype)
    for root in roots:
        product = np.convolve(product, np.stack((np.ones_like(roots[0]), -root)), mode="full")
    return product


def zero_phase_filter(b: np.ndarray, a: np.ndarray, values: np.ndarray, padding: int) -> np.ndarray:
    """``values`` filtered forwards and backwards along frames, the same numbers as ``scipy.signal.filtfilt(b, a,
    values, axis=0, padlen=padding)`` (scipy 1.17's computation step by step; the recursion in the order of
    scipy's direct form II transposed), without importing ``scipy.signal``.

    The ends are extended by ``padding`` frames of odd reflection (``2 values[0] - values[k]``); each pass starts
    from the filter's steady state for a step of the first value it meets.

    Parameters
    ----------
    b, a : numpy.ndarray, shape (N,)
        The filter's coefficients (:func:`butterworth_low_pass`), ``a[0] = 1``.
    values : numpy.ndarray, shape (F, ...)
        Float samples, one per frame, ``padding < F``.
    padding : int
        Frames of reflection at each end, ``>= 1``.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
        The filtered values.
    """
    first, last = values[:1], values[-1:]
    extended = np.concatenate((2 * first - values[padding:0:-1], values, 2 * last - values[-2:-(padding + 2):-1]))
    companion = np.zeros((len(a) - 1, len(a) - 1))
    companion[0] = -a[1:] / (1.0 * a[0])
    companion[np.arange(1, len(a) - 1), np.arange(0, len(a) - 2)] = 1
    steady = np.linalg.solve(np.eye(len(a) - 1) - companion.T, b[1:] - a[1:] * b[0])
    steady = steady.reshape((-1,) + (1,) * (values.ndim - 1))
    forwards = _filter_pass(b, a, extended, steady * extended[0])
    backwards = _filter_pass(b, a, forwards[::-1], steady * forwards[-1])
    return backwards[::-1][padding:-padding]


def _filter_pass(b: np.ndarray, a: np.ndarray, values: np.ndarray, state: np.ndarray) -> np.ndarray:
    """One pass of the filter ``b / a`` (``a[0] = 1``, ``len(b) = len(a) >= 2``) over the frames of ``values``
    from the delay ``state (N - 1, ...)``, in direct form II transposed: ``y = z₀ + b₀ x``, ``zᵢ = (zᵢ₊₁ + x bᵢ₊₁)
    − y aᵢ₊₁``, the last ``x b − y a``."""
    state = np.array(state, dtype=np.float64)
    result = np.empty_like(values)
    b, a = b.tolist(), a.tolist()  # the same doubles, multiplied faster
    last = len(b) - 1
    for frame, sample in enumerate(values):
        output = state[0] + b[0] * sample
        result[frame] = output
        for k in range(last - 1):
            state[k] = state[k + 1] + sample * b[k + 1] - output * a[k + 1]
        state[last - 1] = sample * b[last] - output * a[last]
    return result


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

"""Filters along frames with the numbers of scipy.ndimage's (scipy 1.17's computations step by step), without
importing ``scipy.ndimage``, whose import costs more than a short command's work: the correlation with a
kernel, the Gaussian filter, the running mean, and the running minimum and maximum. Values ``(F, ...)`` are filtered along the
first axis, each column on its own; the ends are extended with zeros (``"constant"``) or the end values
(``"nearest"``)."""

from __future__ import annotations

import numpy as np

#: how a filter sees beyond the clip's ends: zeros, or the first and last values repeated.
ENDS = ("constant", "nearest")


def _extended(values: np.ndarray, before: int, after: int, ends: str) -> np.ndarray:
    """``values (F, ...)`` with ``before`` and ``after`` frames added as ``ends`` says (:data:`ENDS`)."""
    if ends not in ENDS:
        raise ValueError(f"ends {ends!r}: expected one of {', '.join(ENDS)}")
    shape = values.shape[1:]
    if ends == "constant":
        head, tail = np.zeros((before, *shape)), np.zeros((after, *shape))
    else:
        head, tail = np.repeat(values[:1], before, axis=0), np.repeat(values[-1:], after, axis=0)
    return np.concatenate((head, values, tail))


def correlate_frames(values: np.ndarray, kernel: np.ndarray, ends: str = "constant") -> np.ndarray:
    """``scipy.ndimage.correlate1d(values, kernel, axis=0, mode=ends)`` for an odd number of weights, the same
    numbers: frame ``i`` gets ``sum_k kernel[k] values[i + k - K // 2]``.

    A kernel symmetric (or antisymmetric) about its centre to within machine epsilon is applied as scipy
    applies it: the centre's product first, then from the outermost pair inwards each pair's sum (or
    difference) times the weight before the centre; any other kernel one product at a time, the last first.

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Float samples, ``F >= 1``.
    kernel : numpy.ndarray, shape (K,)
        Weights, ``K`` odd.
    ends : str
        :data:`ENDS`.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
    """
    kernel = np.asarray(kernel, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    half, count = len(kernel) // 2, len(values)
    padded = _extended(values, half, half, ends)

    def shifted(offset: int) -> np.ndarray:
        return padded[half + offset: half + offset + count]

    before, after = kernel[:half][::-1], kernel[half + 1:]  # the weights at offsets -1, -2, … and +1, +2, …
    eps = np.finfo(np.float64).eps
    if np.all(np.abs(after - before) <= eps) or np.all(np.abs(after + before) <= eps):
        sign = 1.0 if np.all(np.abs(after - before) <= eps) else -1.0
        result = shifted(0) * kernel[half]
        for offset in range(-half, 0):
            pair = shifted(offset) + shifted(-offset) if sign > 0 else shifted(offset) - shifted(-offset)
            result += pair * kernel[half + offset]
        return result
    result = shifted(half) * kernel[-1]
    for offset in range(-half, half):
        result += shifted(offset) * kernel[half + offset]
    return result


def gaussian_frames(values: np.ndarray, sigma: float, truncate: float = 4.0, ends: str = "nearest") -> np.ndarray:
    """``scipy.ndimage.gaussian_filter1d(values, sigma, axis=0, mode=ends, truncate=truncate)``, the same numbers:
    the normalised Gaussian of ``sigma`` frames over ``int(truncate sigma + 0.5)`` frames each side.

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Float samples, ``F >= 1``.
    sigma : float
        Standard deviation, frames, ``> 0``.
    truncate : float
        Radius in standard deviations.
    ends : str
        :data:`ENDS`.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
    """
    radius = int(truncate * float(sigma) + 0.5)
    steps = np.arange(-radius, radius + 1)
    weights = np.exp(-0.5 / (sigma * sigma) * steps ** 2)
    return correlate_frames(values, (weights / weights.sum())[::-1], ends)


def running_mean(values: np.ndarray, size: int, ends: str = "constant") -> np.ndarray:
    """The mean of the ``size`` frames around each frame: ``scipy.ndimage.uniform_filter1d(values, size, axis=0,
    mode=ends)``, the same numbers (scipy's running sum: the first window's sum, then each frame's entering value
    added and leaving value subtracted, every sum divided by ``size``).

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Float samples.
    size : int
        Frames averaged, ``>= 1``: frame ``i`` averages frames ``i - size // 2`` to ``i + (size - 1) // 2``.
    ends : str
        :data:`ENDS`.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
    """
    values = np.asarray(values, dtype=float)
    frames = len(values)
    if not frames:
        return values.copy()
    before = size // 2
    extended = _extended(values, before, size - before - 1, ends)
    first = np.cumsum(extended[:size], axis=0)[-1:]
    changes = extended[size : size + frames - 1] - extended[: frames - 1]
    return np.cumsum(np.concatenate((first, changes)), axis=0) / size


def running_extreme(values: np.ndarray, reach: int, largest: bool = False) -> np.ndarray:
    """The least (or largest) value within ``reach`` frames of each frame, the ends extended by the end values:
    ``scipy.ndimage.minimum_filter1d`` (``maximum_filter1d``) ``(values, 2 reach + 1, axis=0, mode="nearest")``
    for values without NaN.

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Samples.
    reach : int
        Frames on each side, ``>= 0``.
    largest : bool
        The maximum instead of the minimum.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
    """
    values = np.asarray(values)
    if not len(values):
        return values.copy()
    windows = np.lib.stride_tricks.sliding_window_view(_extended(values, reach, reach, "nearest"), 2 * reach + 1,
                                                       axis=0)
    return windows.max(axis=-1) if largest else windows.min(axis=-1)

"""Runs of frames: the one convention for frame intervals, and the mask operations built on it.

An interval is ``(start, stop)`` of 0-based frames with ``stop`` excluded, as in Python slices and ``--frames A:B``;
a mask is a bool array ``(F,)``. The command line's support syntax ``left:A-B`` names the first and the last frame
(both included) and is converted to this form where it is parsed.
"""

from __future__ import annotations

import numpy as np


def intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True of a mask as intervals.

    Parameters
    ----------
    mask : array_like, shape (F,)
        Bool mask over frames.

    Returns
    -------
    list of (int, int)
        ``[(start, stop), ...]``, ``stop`` excluded.
    """
    starts, stops = _runs(mask)
    return [(int(a), int(b)) for a, b in zip(starts, stops)]


def mask_from_intervals(spans, num_frames: int) -> np.ndarray:
    """A mask that is True on intervals.

    Parameters
    ----------
    spans : iterable of (int, int)
        ``(start, stop)`` intervals, ``stop`` excluded.
    num_frames : int
        Length ``F`` of the mask.

    Returns
    -------
    numpy.ndarray, shape (F,)
        Bool mask.
    """
    change = np.zeros(num_frames + 1, dtype=np.intp)
    for start, stop in spans:
        change[start] += 1
        change[stop] -= 1
    return np.cumsum(change[:-1]) > 0


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop (excluded) indices of the runs of True in ``mask (F,)``."""
    padded = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return edges[0::2], edges[1::2]


def keep_touching(mask: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The runs of True of a mask that hold a frame of ``edges``.

    Parameters
    ----------
    mask, edges : array_like, shape (F,)
        Bool masks.

    Returns
    -------
    numpy.ndarray, shape (F,)
        Bool mask.
    """
    return hysteresis(np.asarray(mask, dtype=bool) & edges, mask)


def hysteresis(strict: np.ndarray, loose: np.ndarray) -> np.ndarray:
    """The runs of a loose mask that contain at least one frame of a strict one.

    Parameters
    ----------
    strict : array_like, shape (F,)
        Frames that start a run (they count as ``loose`` too).
    loose : array_like, shape (F,)
        Frames a run may extend over.

    Returns
    -------
    numpy.ndarray, shape (F,)
        Bool mask.
    """
    loose = np.asarray(loose, dtype=bool) | strict
    starts, stops = _runs(loose)
    hits = np.cumsum(np.concatenate(([0], np.asarray(strict, dtype=np.intp))))
    keep = hits[stops] - hits[starts] > 0
    return mask_from_intervals(zip(starts[keep], stops[keep]), len(loose))


def close_gaps(mask: np.ndarray, longest: int) -> np.ndarray:
    """A mask with its short gaps between two runs of True filled.

    Parameters
    ----------
    mask : array_like, shape (F,)
        Bool mask.
    longest : int
        The longest gap filled, frames.

    Returns
    -------
    numpy.ndarray, shape (F,)
        Bool mask.
    """
    gaps_start, gaps_stop = _runs(~np.asarray(mask, dtype=bool))
    inner = (gaps_start > 0) & (gaps_stop < len(mask)) & (gaps_stop - gaps_start <= longest)
    filled = np.array(mask, dtype=bool)
    return filled | mask_from_intervals(zip(gaps_start[inner], gaps_stop[inner]), len(mask))


def drop_short(mask: np.ndarray, shortest: int) -> np.ndarray:
    """A mask without its short runs of True.

    Parameters
    ----------
    mask : array_like, shape (F,)
        Bool mask.
    shortest : int
        Runs shorter than this many frames are dropped.

    Returns
    -------
    numpy.ndarray, shape (F,)
        Bool mask.
    """
    starts, stops = _runs(mask)
    keep = stops - starts >= shortest
    return mask_from_intervals(zip(starts[keep], stops[keep]), len(mask))


def widen(mask: np.ndarray, reach: int) -> np.ndarray:
    """A mask with each run of True widened by ``reach`` frames at both ends (within the clip), for each column
    alike: ``scipy.ndimage.binary_dilation`` along frames with a centred line of ``2 reach + 1`` frames, or
    ``reach`` iterations of the 1-D default, without importing ``scipy.ndimage``.

    Parameters
    ----------
    mask : array_like, shape (F, ...)
        Bool mask over frames (columns after the first axis, widened each on its own).
    reach : int
        Frames added before and after each run, ``>= 0``.

    Returns
    -------
    numpy.ndarray, shape (F, ...)
        Bool mask.
    """
    mask = np.asarray(mask, dtype=bool)
    count = np.cumsum(np.concatenate((np.zeros((1, *mask.shape[1:]), dtype=np.intp), mask)), axis=0)
    frames = np.arange(len(mask))
    first, stop = np.maximum(frames - reach, 0), np.minimum(frames + reach + 1, len(mask))
    return count[stop] - count[first] > 0


def label_runs(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """The runs of True of a mask numbered 1, 2, … in order, 0 off every run: ``scipy.ndimage.label`` of a 1-D
    mask, without importing ``scipy.ndimage``.

    Parameters
    ----------
    mask : array_like, shape (F,)
        Bool mask.

    Returns
    -------
    labels : numpy.ndarray of int32, shape (F,)
        Each frame's run number.
    runs : int
        How many runs.
    """
    mask = np.asarray(mask, dtype=bool)
    starts = mask & ~np.concatenate(([False], mask[:-1]))
    return np.where(mask, np.cumsum(starts), 0).astype(np.int32), int(starts.sum())

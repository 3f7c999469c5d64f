"""The library frames nearest a seam's pose, without comparing every frame: a k-d tree over a few principal
components of the frames' features, whose distances are lower bounds of the full ones.

Method ``match`` compares a seam's pose and orientation features (``D`` numbers: the weighted points and the
orientation axes of :class:`segue.synthesis.matching.MotionLibrary`) with every library frame's. An orthonormal
projection ``W`` (``d × D``, ``d ≪ D``) can only shorten a vector, ``|W (x − q)| ≤ |x − q|``, so a frame's
distance in the projection is a lower bound of its full distance. :meth:`FrameIndex.nearest` returns the ``k``
frames nearest the query in the projection (:class:`scipy.spatial.cKDTree`, exact) and the ``k``-th distance
there, squared: every frame not returned lies at least that far in full. :func:`segue.synthesis.matching.search`
turns that bound into an exact search. ``W`` is the leading principal axes of a sample of the frames (motion
features are strongly correlated: a few axes carry most of their spread, which makes the bound tight); any
orthonormal ``W`` would keep the search exact, a good one keeps it fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: most frames the principal axes are computed from (evenly spaced through the library).
BASIS_SAMPLE = 20_000


@dataclass(frozen=True, eq=False)
class FrameIndex:
    """A k-d tree over the projected features of ``T`` frames.

    Attributes
    ----------
    basis : ndarray, shape (d, D)
        Orthonormal rows: the leading principal axes of the features ``[pose, axes]`` of the frames.
    split : int
        Columns of ``basis`` that multiply the pose features (the rest multiply the orientation features).
    tree : scipy.spatial.cKDTree
        Over the projected features ``(T, d)``.
    """

    basis: np.ndarray
    split: int
    tree: object

    @classmethod
    def of(cls, pose: np.ndarray, axes: np.ndarray, dimensions: int) -> FrameIndex:
        """The index of frames with pose features ``pose (T, A)`` and orientation features ``axes (T, B)``,
        projected on their ``dimensions`` leading principal axes (fewer where ``A + B`` is smaller)."""
        from scipy.spatial import cKDTree

        step = max(1, len(pose) // BASIS_SAMPLE)
        sample = np.concatenate((pose[::step], axes[::step]), axis=1)
        sample = sample - sample.mean(axis=0)
        spread, axes_found = np.linalg.eigh(sample.T @ sample)  # ascending
        basis = axes_found[:, ::-1][:, : min(dimensions, sample.shape[1])].T
        split = pose.shape[1]
        projected = pose @ basis[:, :split].T + axes @ basis[:, split:].T
        return cls(basis, split, cKDTree(projected, balanced_tree=False, compact_nodes=False))

    def __len__(self) -> int:
        return int(self.tree.n)

    def nearest(self, pose: np.ndarray, axes: np.ndarray, count: int) -> tuple[np.ndarray, float]:
        """The ``count`` frames nearest a query in the projection and a bound on all the others.

        Parameters
        ----------
        pose, axes : ndarray, shape (A,) and (B,)
            The query's features, weighted as the frames'.
        count : int
            Frames wanted (at most ``T``).

        Returns
        -------
        frames : ndarray of int, shape (count,)
            Nearest first.
        bound : float
            A lower bound of the squared full distance ``|x − q|²`` of every frame not in ``frames``: the
            squared projected distance of the last of them (infinite when ``count`` is every frame).
        """
        query = self.basis[:, : self.split] @ pose + self.basis[:, self.split :] @ axes
        count = min(count, len(self))
        distances, frames = self.tree.query(query, k=count)
        distances, frames = np.atleast_1d(distances), np.atleast_1d(frames)
        return frames.astype(np.intp), float(distances[-1]) ** 2 if count < len(self) else np.inf

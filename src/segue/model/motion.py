"""A motion: a skeleton plus per-frame arrays of local joint rotations and translations, and a frame rate.

Shapes: ``F`` frames, ``J`` joints. ``rotations (F, J, 4)`` are unit quaternions ``(w, x, y, z)`` of each
joint relative to its parent (see :mod:`segue.model.rotation`); ``translations (F, J, 3)`` are each joint's
translation relative to its parent in file units: the skeleton offset, with the values of the joint's
position channels in their place where it has them (the root's world position, usually). Frame ``k`` is at
time ``k / fps`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .checks import expect_instance, expect_positive
from .rotation import quat_slerp, quat_unroll
from .skeleton import Skeleton, expect_skeleton


@dataclass(frozen=True, eq=False)
class Motion:
    """Local joint rotations and translations of every frame (arrays, no per-pose objects).

    Attributes
    ----------
    skeleton : Skeleton
        The joint hierarchy, ``J`` joints.
    rotations : numpy.ndarray, shape (F, J, 4)
        Local rotations, unit quaternions ``(w, x, y, z)`` relative to the parent.
    translations : numpy.ndarray, shape (F, J, 3)
        Local translations relative to the parent, file units.
    fps : float
        Frames per second (> 0).
    source : str or None
        The file the motion was read from, if any; writers refuse to overwrite it.
    """

    skeleton: Skeleton
    rotations: np.ndarray
    translations: np.ndarray
    fps: float
    source: str | None = None

    def __post_init__(self) -> None:
        expect_skeleton(self.skeleton)
        rotations = np.asarray(self.rotations, dtype=float)
        translations = np.asarray(self.translations, dtype=float)
        joints = self.skeleton.num_joints
        if rotations.ndim != 3 or rotations.shape[1:] != (joints, 4):
            raise ValueError(f"rotations must be shaped (F, {joints}, 4), got {rotations.shape}")
        if translations.shape != rotations.shape[:2] + (3,):
            raise ValueError(f"translations must be shaped {rotations.shape[:2] + (3,)}, got {translations.shape}")
        object.__setattr__(self, "rotations", rotations)
        object.__setattr__(self, "translations", translations)
        object.__setattr__(self, "fps", expect_positive(self.fps, "fps"))

    @property
    def num_frames(self) -> int:
        """Number of frames ``F``."""
        return self.rotations.shape[0]

    def __len__(self) -> int:
        return self.num_frames

    @property
    def frame_time(self) -> float:
        """Seconds between frames."""
        return 1.0 / self.fps

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) / self.fps

    def __getitem__(self, frames: slice | Sequence[int] | np.ndarray) -> Motion:
        """The motion at a slice or an index array of frames (a single int keeps a one-frame motion)."""
        if isinstance(frames, (int, np.integer)):
            frames = [int(frames)]
        return replace(self, rotations=self.rotations[frames], translations=self.translations[frames])

    def with_arrays(self, rotations: np.ndarray | None = None, translations: np.ndarray | None = None) -> Motion:
        """A copy with new rotations and/or translations (same skeleton and fps).

        Parameters
        ----------
        rotations : numpy.ndarray, shape (F, J, 4), optional
            New local rotations; None keeps these.
        translations : numpy.ndarray, shape (F, J, 3), optional
            New local translations, file units; None keeps these.

        Returns
        -------
        Motion
        """
        return replace(
            self,
            rotations=self.rotations if rotations is None else rotations,
            translations=self.translations if translations is None else translations,
        )

    def root_positions(self) -> np.ndarray:
        """Translations of the first root: its position in the world.

        Returns
        -------
        numpy.ndarray, shape (F, 3)
            File units.
        """
        return self.translations[:, self.skeleton.roots[0]]


def concatenate(motions: Sequence[Motion]) -> Motion:
    """Motions of one skeleton hierarchy and frame rate joined end to end.

    Parameters
    ----------
    motions : sequence of Motion
        The motions, in order; the first one's offsets are kept.

    Returns
    -------
    Motion
        ``sum(F_i)`` frames.

    Raises
    ------
    ValueError
        When the skeletons or the frame rates differ, or there is nothing to join.
    """
    for number, motion in enumerate(motions):
        expect_motion(motion, f"motions[{number}]")
    if not motions:
        raise ValueError("nothing to concatenate")
    first = motions[0]
    for other in motions[1:]:
        if not first.skeleton.same_hierarchy(other.skeleton):
            raise ValueError("cannot join motions of different skeletons (joint names or hierarchy differ)")
        if abs(other.fps - first.fps) > 1e-9 * first.fps:
            raise ValueError(f"cannot join motions at {first.fps:g} and {other.fps:g} fps: resample first")
    return replace(
        first,
        rotations=np.concatenate([m.rotations for m in motions]),
        translations=np.concatenate([m.translations for m in motions]),
    )


def resample(motion: Motion, fps: float) -> Motion:
    """The motion at another frame rate: slerp of rotations and lerp of translations between source frames.

    New frame ``k`` lies at time ``k / fps``; frames up to the source's duration are kept. Where a new frame
    falls exactly on a source frame (120 → 30 fps keeps every fourth), its values are copied exactly.

    Parameters
    ----------
    motion : Motion
        The source.
    fps : float
        The new frame rate, frames per second (> 0).

    Returns
    -------
    Motion
        ``floor(duration · fps) + 1`` frames.
    """
    expect_motion(motion)
    fps = expect_positive(fps, "fps")
    count = int(np.floor(motion.duration * fps + 1e-9)) + 1
    position = np.arange(count) * (motion.fps / fps)
    lower = np.minimum(np.floor(position + 1e-9).astype(np.intp), motion.num_frames - 1)
    upper = np.minimum(lower + 1, motion.num_frames - 1)
    weight = np.clip(position - lower, 0.0, 1.0)
    weight[np.abs(weight) < 1e-9] = 0.0
    rotations = quat_unroll(motion.rotations)
    new_rotations = quat_slerp(rotations[lower], rotations[upper], weight[:, None])
    exact = weight == 0.0
    new_rotations[exact] = motion.rotations[lower[exact]]
    t = weight[:, None, None]
    new_translations = (1.0 - t) * motion.translations[lower] + t * motion.translations[upper]
    new_translations[exact] = motion.translations[lower[exact]]
    return Motion(motion.skeleton, new_rotations, new_translations, fps)


def expect_motion(value: object, name: str = "motion") -> Motion:
    """``value`` when it is a :class:`~segue.model.motion.Motion` (else TypeError naming ``name``)."""
    return expect_instance(value, Motion, name, "a Motion (segue.read_bvh reads one)")

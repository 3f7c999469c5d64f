"""Forward kinematics: world rotations and positions of every joint (and End Site) at every frame.

Quaternions are ``(w, x, y, z)`` (:mod:`segue.model.rotation`); lengths in file units. Everything is vectorised
over frames; the loop runs over the depths of the tree (the joints of one depth together).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..model.checks import expect_array, expect_flag
from ..model.motion import Motion, expect_motion
from ..model.rotation import mul_components, quat_rotate, rotate_components
from ..model.skeleton import Skeleton, expect_skeleton, joint_depths


def forward_kinematics(
    skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World rotations and positions of every joint.

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy (only ``parents`` is used), ``J`` joints.
    rotations : array_like, shape (..., J, 4)
        Local rotations, unit quaternions ``(w, x, y, z)``.
    translations : array_like, shape (..., J, 3)
        Local translations, file units.

    Returns
    -------
    world_rot : numpy.ndarray, shape (..., J, 4)
        World rotations, unit quaternions.
    world_pos : numpy.ndarray, shape (..., J, 3)
        World positions, file units.
    """
    expect_skeleton(skeleton)
    joints = skeleton.num_joints
    rotations = expect_array(rotations, (..., joints, 4), "rotations", "(..., joints, 4) quaternions (w, x, y, z)")
    translations = expect_array(translations, (..., joints, 3), "translations", "(..., joints, 3) local positions")
    lead = np.broadcast_shapes(rotations.shape[:-2], translations.shape[:-2])
    world_rot, world_pos = _world_components(skeleton.parents, rotations, translations, lead, None)
    world_rot = np.ascontiguousarray(world_rot.transpose(2, 0, 1)).reshape(lead + (joints, 4))
    world_pos = np.ascontiguousarray(world_pos.transpose(2, 0, 1)).reshape(lead + (joints, 3))
    return world_rot, world_pos


def world_components(skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`forward_kinematics` of frames ``(F, J, ·)`` in its kernel's layout, component-first and joint-major:
    the same values, without turning them back into frames-first arrays (for code that goes on in that layout).

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy, ``J`` joints.
    rotations : numpy.ndarray, shape (F, J, 4)
        Local rotations, unit quaternions ``(w, x, y, z)``.
    translations : numpy.ndarray, shape (F, J, 3)
        Local translations, file units.

    Returns
    -------
    world_rot : numpy.ndarray, shape (J, 4, F)
        World rotations: ``world_rot[j, :, f]`` is joint ``j``'s quaternion at frame ``f``.
    world_pos : numpy.ndarray, shape (J, 3, F)
        World positions, file units.
    """
    return _world_components(skeleton.parents, rotations, translations, (len(rotations),), None)


def _world_components(parents: np.ndarray, rotations: np.ndarray, translations: np.ndarray,
                      lead: tuple[int, ...], chain: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The kernel of :func:`forward_kinematics`: world rotations ``(K, 4, N)`` and positions ``(K, 3, N)``
    (component-first, joint-major, ``N`` the product of ``lead``) of the joints ``chain`` (all where None) of
    ``(..., J, ·)`` arrays; ``parents (K,)`` numbers the chain's own joints, each after its parent (-1 for a
    root)."""
    joints = rotations.shape[-2]
    # Component-first, joint-major copies (K, 4, N): every component of a joint is one contiguous array, so
    # the loop over joints runs on long vectors. The loop turns them into world values in place (a joint's
    # local value is read only when its own world value is computed, after its parent's), so the only
    # fresh memory is these copies and the results: each new page costs about a microsecond on first touch.
    # np.array always copies: the inputs are never written to, whatever their layout.
    rotations = np.broadcast_to(rotations, lead + (joints, 4)).reshape(-1, joints, 4)
    translations = np.broadcast_to(translations, lead + (joints, 3)).reshape(-1, joints, 3)
    if chain is not None:  # np.take: a gather along the joints much quicker than fancy indexing here
        rotations, translations = np.take(rotations, chain, axis=1), np.take(translations, chain, axis=1)
    world_rot = np.array(rotations.transpose(1, 2, 0), order="C")
    world_pos = np.array(translations.transpose(1, 2, 0), order="C")
    # One depth at a time, all its joints together (a root's world values are its local values): the same
    # arithmetic per element as joint by joint, in as many steps as the tree is deep.
    for joints_at, parents_at in _depth_levels(np.asarray(parents, dtype=np.intp).tobytes()):
        parent_rot = world_rot[parents_at]
        local_rot, local_pos = world_rot[joints_at], world_pos[joints_at]
        rot = tuple(parent_rot[:, k] for k in range(4))
        offset = rotate_components(rot, tuple(local_pos[:, k] for k in range(3)))
        world_rot[joints_at] = np.stack(mul_components(rot, tuple(local_rot[:, k] for k in range(4))), axis=1)
        world_pos[joints_at] = world_pos[parents_at] + np.stack(offset, axis=1)
    return world_rot, world_pos


@lru_cache(maxsize=256)
def _depth_levels(parents: bytes) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The joints below the roots by depth, ``(joints, their parents)`` for depth 1, 2, …, of the parents
    array ``(K,)`` of :func:`_world_components` (as bytes of ``intp``, for the cache)."""
    parents = np.frombuffer(parents, dtype=np.intp)
    depth = joint_depths(parents)
    return tuple((np.flatnonzero(depth == level), parents[depth == level]) for level in range(1, depth.max(initial=0) + 1))


def point_positions(skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray,
                    points: Sequence[int]) -> np.ndarray:
    """World positions of a few points (joints and End Sites, numbered as :attr:`WorldPose.points`): the forward
    kinematics of the joints above them only (the same arithmetic as :meth:`WorldPose.compute`, so the same
    values, without the other joints' work).

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy, ``J`` joints and ``E`` End Sites.
    rotations : array_like, shape (..., J, 4)
        Local rotations, unit quaternions ``(w, x, y, z)``.
    translations : array_like, shape (..., J, 3)
        Local translations, file units.
    points : sequence of int
        Point indices, ``0 <= point < J + E`` (``J + e`` is End Site ``e``).

    Returns
    -------
    numpy.ndarray, shape (..., P, 3)
        File units.
    """
    expect_skeleton(skeleton)
    joints = skeleton.num_joints
    rotations = expect_array(rotations, (..., joints, 4), "rotations", "(..., joints, 4) quaternions (w, x, y, z)")
    translations = expect_array(translations, (..., joints, 3), "translations", "(..., joints, 3) local positions")
    points = np.asarray(points, dtype=np.intp).reshape(-1)
    if np.any((points < 0) | (points >= joints + skeleton.num_end_sites)):
        raise ValueError(f"points must be in 0..{joints + skeleton.num_end_sites - 1}, got {points.tolist()}")
    sites = points[points >= joints] - joints
    owners = np.concatenate((points[points < joints], skeleton.end_site_parents[sites]))
    needed = np.zeros(joints, dtype=bool)
    for joint in owners:
        while joint >= 0 and not needed[joint]:
            needed[joint] = True
            joint = skeleton.parents[joint]
    chain = np.flatnonzero(needed)  # parents before children: ascending order keeps them so
    renumbered = np.full(joints, -1)
    renumbered[chain] = np.arange(len(chain))
    parents = np.where(skeleton.parents[chain] >= 0, renumbered[skeleton.parents[chain]], -1)
    lead = np.broadcast_shapes(rotations.shape[:-2], translations.shape[:-2])
    world_rot, world_pos = _world_components(parents, rotations, translations, lead, chain)
    world_rot = world_rot.transpose(2, 0, 1)
    world_pos = world_pos.transpose(2, 0, 1)
    out = np.empty((world_pos.shape[0], len(points), 3))
    is_joint = points < joints
    out[:, is_joint] = world_pos[:, renumbered[points[is_joint]]]
    if len(sites):
        parent = renumbered[skeleton.end_site_parents[sites]]
        out[:, ~is_joint] = world_pos[:, parent] + quat_rotate(world_rot[:, parent], skeleton.end_site_offsets[sites])
    return out.reshape(lead + (len(points), 3))


def joint_world(skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray,
                joint: int) -> tuple[np.ndarray, np.ndarray]:
    """World rotation and position of one joint: :func:`forward_kinematics` of the chain from its root down to
    it only (the same arithmetic, so the same values, without the other joints' work).

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy (only ``parents`` is used).
    rotations : array_like, shape (..., J, 4)
        Local rotations, unit quaternions ``(w, x, y, z)``.
    translations : array_like, shape (..., J, 3)
        Local translations, file units.
    joint : int
        The joint.

    Returns
    -------
    world_rot : numpy.ndarray, shape (..., 4)
        Its world rotations, unit quaternions.
    world_pos : numpy.ndarray, shape (..., 3)
        Its world positions, file units.
    """
    rotations = np.asarray(rotations, dtype=float)
    translations = np.asarray(translations, dtype=float)
    chain = [joint]
    while skeleton.parents[chain[-1]] >= 0:
        chain.append(int(skeleton.parents[chain[-1]]))
    root, *below = chain[::-1]
    world_rot = tuple(rotations[..., root, c] for c in range(4))
    world_pos = tuple(translations[..., root, c] for c in range(3))
    for j in below:
        offset = rotate_components(world_rot, tuple(translations[..., j, c] for c in range(3)))
        world_rot = mul_components(world_rot, tuple(rotations[..., j, c] for c in range(4)))
        world_pos = tuple(np.add(p, o) for p, o in zip(world_pos, offset))
    lead = np.broadcast_shapes(rotations.shape[:-2], translations.shape[:-2])
    return (np.stack(np.broadcast_arrays(*world_rot), axis=-1).reshape(lead + (4,)),
            np.stack(np.broadcast_arrays(*world_pos), axis=-1).reshape(lead + (3,)))


def end_site_positions(skeleton: Skeleton, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """World positions of the End Sites, from the joints' world transforms.

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy, ``E`` End Sites.
    world_rot : numpy.ndarray, shape (..., J, 4)
        World rotations of the joints.
    world_pos : numpy.ndarray, shape (..., J, 3)
        World positions of the joints, file units.

    Returns
    -------
    numpy.ndarray, shape (..., E, 3)
        File units.
    """
    parents = skeleton.end_site_parents
    return world_pos[..., parents, :] + quat_rotate(world_rot[..., parents, :], skeleton.end_site_offsets)


@dataclass(frozen=True, eq=False)
class WorldPose:
    """The world transforms of a motion's frames: what forward kinematics computes per motion (the data, next to
    the unchanging :class:`segue.character.Character`, its model).

    Attributes
    ----------
    rotations : numpy.ndarray, shape (..., J, 4)
        World rotations of the joints, unit quaternions ``(w, x, y, z)``.
    positions : numpy.ndarray, shape (..., J, 3)
        World positions of the joints, file units.
    points : numpy.ndarray, shape (..., J + E, 3)
        World positions of every point: the joints, then the End Sites (point indices as
        :mod:`segue.character.bodymap` numbers them), file units.
    """

    rotations: np.ndarray
    positions: np.ndarray
    points: np.ndarray

    @property
    def num_joints(self) -> int:
        """Number of joints ``J`` (the points after them are End Sites)."""
        return self.positions.shape[-2]

    @classmethod
    def compute(cls, skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray) -> WorldPose:
        """Forward kinematics of local rotations and translations.

        Parameters
        ----------
        skeleton : Skeleton
            The hierarchy, ``J`` joints.
        rotations : array_like, shape (..., J, 4)
            Local rotations, unit quaternions.
        translations : array_like, shape (..., J, 3)
            Local translations, file units.

        Returns
        -------
        WorldPose
        """
        world_rot, world_pos = forward_kinematics(skeleton, rotations, translations)
        return cls.from_joints(skeleton, world_rot, world_pos)

    @classmethod
    def of(cls, motion: Motion) -> WorldPose:
        """Forward kinematics of every frame of a motion.

        Parameters
        ----------
        motion : Motion
            ``F`` frames.

        Returns
        -------
        WorldPose
            Arrays ``(F, J, …)`` and ``(F, J + E, 3)``.
        """
        return cls.compute(motion.skeleton, motion.rotations, motion.translations)

    @classmethod
    def from_joints(cls, skeleton: Skeleton, world_rot: np.ndarray, world_pos: np.ndarray) -> WorldPose:
        """The pose of joints whose world transforms are known, its End Sites added.

        Parameters
        ----------
        skeleton : Skeleton
            The hierarchy, for its End Sites.
        world_rot : numpy.ndarray, shape (..., J, 4)
            The joints' world rotations, known already.
        world_pos : numpy.ndarray, shape (..., J, 3)
            The joints' world positions, file units.

        Returns
        -------
        WorldPose
        """
        points = np.concatenate((world_pos, end_site_positions(skeleton, world_rot, world_pos)), axis=-2)
        return cls(world_rot, world_pos, points)


def fk(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """World rotations and positions of every joint of a motion.

    Parameters
    ----------
    motion : Motion
        ``F`` frames, ``J`` joints.

    Returns
    -------
    world_rot : numpy.ndarray, shape (F, J, 4)
        Unit quaternions.
    world_pos : numpy.ndarray, shape (F, J, 3)
        File units.
    """
    expect_motion(motion)
    return forward_kinematics(motion.skeleton, motion.rotations, motion.translations)


def world_positions(motion: Motion, end_sites: bool = False) -> np.ndarray:
    """World positions of a motion's joints, and of its End Sites if asked.

    Parameters
    ----------
    motion : Motion
        ``F`` frames, ``J`` joints, ``E`` End Sites.
    end_sites : bool
        Append the End Sites (:attr:`WorldPose.points`).

    Returns
    -------
    numpy.ndarray, shape (F, J, 3) or (F, J + E, 3)
        File units.
    """
    expect_motion(motion)
    expect_flag(end_sites, "end_sites")
    if not end_sites:
        return fk(motion)[1]
    return WorldPose.of(motion).points

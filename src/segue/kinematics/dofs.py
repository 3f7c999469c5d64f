"""Forward kinematics, vectorised over frames.

World rotation of joint ``j``: ``Q_j = Q_parent * q_j``; world position: ``P_j = P_parent + Q_parent · t_j``
(``q_j``, ``t_j`` local rotation and translation, :mod:`segue.model.motion`). Roots take their local values as world
values. The Python loop runs over joints, each step vectorised over all frames.

The second half works on the pose as its channels state it (:class:`EulerDofs`): forward kinematics from
Euler channel angles that also gives every channel's world axis (:func:`dof_forward_kinematics`), and the
Jacobian of points fixed to joints with respect to every channel and the root translation
(:func:`point_jacobian`); the centre-of-mass Jacobian is in :mod:`segue.kinematics.com`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model.rotation import quat_from_euler, quat_to_euler, quat_to_matrix
from ..model.skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, Skeleton, joint_depths


@dataclass(frozen=True, eq=False)
class EulerDofs:
    """The degrees of freedom of a skeleton's pose: one per Euler rotation channel, and a root translation.

    Column ``d < D`` of a Jacobian is rotation channel ``d``; channels are in joint order, then in each joint's
    channel order; angles are in radians. Columns ``D, D + 1, D + 2`` are the local X, Y, Z translation of
    ``translation_joint`` (file units): the position channels that carry the body through the world.

    Attributes
    ----------
    skeleton : Skeleton
        The hierarchy, ``J`` joints.
    joint : numpy.ndarray, shape (D,)
        The joint of each rotation channel.
    axis : numpy.ndarray, shape (D,)
        Its axis, 0, 1, 2 for X, Y, Z.
    slot : numpy.ndarray, shape (D,)
        Its place in the joint's channel order.
    translation_joint : int
        The joint whose translation the last three columns are.
    """

    skeleton: Skeleton
    joint: np.ndarray
    axis: np.ndarray
    slot: np.ndarray
    translation_joint: int

    @property
    def num_rotations(self) -> int:
        """``D``, the number of rotation channels."""
        return len(self.joint)

    @property
    def num_columns(self) -> int:
        """``D + 3``: rotation channels and the translation."""
        return len(self.joint) + 3

    def of_joints(self, joints) -> np.ndarray:
        """The rotation channels of some joints.

        Parameters
        ----------
        joints : iterable of int
            Joint indices.

        Returns
        -------
        numpy.ndarray, shape (d,)
            Channel indices, in column order.
        """
        return np.flatnonzero(np.isin(self.joint, np.asarray(list(joints), dtype=np.intp)))

    def names(self) -> list[str]:
        """Column names, e.g. ``'Hips.Zrotation'`` … ``'Hips.Xposition'``.

        Returns
        -------
        list of str
            ``D + 3`` names.
        """
        rotations = [f"{self.skeleton.names[j]}.{'XYZ'[a]}rotation" for j, a in zip(self.joint, self.axis)]
        name = self.skeleton.names[self.translation_joint]
        return rotations + [f"{name}.{axis}position" for axis in "XYZ"]

    @cached_property
    def subtree(self) -> np.ndarray:
        """``subtree[a, b]``: joint ``b`` is ``a`` or lies below it, bool ``(J, J)``."""
        return np.stack([self.skeleton.descendants(j) for j in range(self.skeleton.num_joints)])

    @cached_property
    def slot_column(self) -> np.ndarray:
        """Column of each joint's ``s``-th channel ``(3, J)``, ``D`` where the joint has no such channel."""
        column = np.full((3, self.skeleton.num_joints), self.num_rotations, dtype=np.intp)
        column[self.slot, self.joint] = np.arange(self.num_rotations)
        return column

    @cached_property
    def slot_parts(self) -> np.ndarray:
        """``(3, 3J, 3, 3)``: constant, cosine and sine parts of the rotation of every joint's every slot."""
        return np.moveaxis(_ROTATION_PARTS[self.slot_axis.ravel()], -3, 0)

    @cached_property
    def columns_index(self) -> np.ndarray:
        """``arange(D)``, kept for indexing."""
        return np.arange(self.num_rotations)

    @cached_property
    def slot_axis(self) -> np.ndarray:
        """Axis of each joint's ``s``-th channel ``(3, J)`` (0 where it has none)."""
        axis = np.zeros((3, self.skeleton.num_joints), dtype=np.intp)
        axis[self.slot, self.joint] = self.axis
        return axis

    @cached_property
    def levels(self) -> tuple[np.ndarray, ...]:
        """Joints grouped by depth in the tree (roots first): each group's parents lie in the group before."""
        depth = joint_depths(self.skeleton.parents)
        return tuple(np.flatnonzero(depth == d) for d in range(depth.max() + 1))


def euler_dofs(skeleton: Skeleton, translation_joint: int | None = None) -> EulerDofs:
    """The degrees of freedom of a skeleton.

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy.
    translation_joint : int, optional
        The joint whose translation is free; default the first root.

    Returns
    -------
    EulerDofs
    """
    joints, axes, slots = [], [], []
    for j in range(skeleton.num_joints):
        for k, axis in enumerate(skeleton.rotation_order(j)):
            joints.append(j)
            axes.append("XYZ".index(axis))
            slots.append(k)
    translation_joint = int(skeleton.roots[0] if translation_joint is None else translation_joint)
    if not 0 <= translation_joint < skeleton.num_joints:
        raise ValueError(f"translation joint {translation_joint} out of range (the skeleton has {skeleton.num_joints} joints)")
    arrays = [np.array(a, dtype=np.intp) for a in (joints, axes, slots)]
    for array in arrays:
        array.setflags(write=False)
    return EulerDofs(skeleton, *arrays, translation_joint)


def euler_angles(dofs: EulerDofs, rotations: np.ndarray, joints=None) -> np.ndarray:
    """Channel angles of local rotations, continuous along frames.

    A joint without rotation channels must have the identity rotation (as BVH gives it).

    Parameters
    ----------
    dofs : EulerDofs
        The channels, ``D`` rotations.
    rotations : array_like, shape (F, J, 4)
        Local rotations, unit quaternions.
    joints : iterable of int, optional
        Only the channels of these joints are computed (the others are NaN); None: all.

    Returns
    -------
    numpy.ndarray, shape (F, D)
        Radians.
    """
    rotations = np.asarray(rotations, dtype=float)
    skeleton = dofs.skeleton
    angles = np.full(rotations.shape[:1] + (dofs.num_rotations,), np.nan)
    # One conversion per Euler order, for all the joints that have it.
    groups: dict[str, list[int]] = {}
    for j in range(skeleton.num_joints) if joints is None else joints:
        order = skeleton.rotation_order(j)
        if order:
            groups.setdefault(order, []).append(int(j))
    for order, members in groups.items():
        columns = np.concatenate([np.flatnonzero(dofs.joint == j) for j in members])
        values = quat_to_euler(rotations[:, members], order, degrees=False)
        angles[:, columns] = values.reshape(len(rotations), -1)
    return angles


def euler_rotations(dofs: EulerDofs, angles: np.ndarray, rotations: np.ndarray, joints) -> np.ndarray:
    """Local rotations with those of some joints rebuilt from their channel angles (the inverse of
    :func:`euler_angles`, one conversion per Euler order).

    Parameters
    ----------
    dofs : EulerDofs
        The channels.
    angles : array_like, shape (F, D)
        Channel angles, radians.
    rotations : array_like, shape (F, J, 4)
        Local rotations whose other joints are kept.
    joints : iterable of int
        The joints rebuilt.

    Returns
    -------
    numpy.ndarray, shape (F, J, 4)
        Unit quaternions.
    """
    rotations = np.array(rotations, dtype=float)
    angles = np.asarray(angles, dtype=float)
    groups: dict[str, list[int]] = {}
    for j in joints:
        order = dofs.skeleton.rotation_order(int(j))
        if order:
            groups.setdefault(order, []).append(int(j))
    for order, members in groups.items():
        columns = np.concatenate([np.flatnonzero(dofs.joint == j) for j in members])
        values = angles[:, columns].reshape(len(angles), len(members), len(order))
        rotations[:, members] = quat_from_euler(values, order, degrees=False)
    return rotations


def matrix_forward_kinematics(
    levels: tuple[np.ndarray, ...], parents: np.ndarray, local_rot: np.ndarray, translations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World rotation matrices and positions, one tree level at a time.

    For one pose or a few, where the per-joint loop of :func:`segue.kinematics.forward.forward_kinematics`
    costs more than the arithmetic.

    Parameters
    ----------
    levels : tuple of numpy.ndarray
        The joints by depth, roots first (:attr:`EulerDofs.levels`).
    parents : numpy.ndarray, shape (J,)
        Parent of each joint.
    local_rot : numpy.ndarray, shape (N, J, 3, 3)
        Local rotation matrices.
    translations : numpy.ndarray, shape (N, J, 3)
        Local translations, file units.

    Returns
    -------
    world_rot : numpy.ndarray, shape (N, J, 3, 3)
    world_pos : numpy.ndarray, shape (N, J, 3)
        File units.
    """
    world_rot = np.empty_like(local_rot)
    world_pos = np.empty_like(translations)
    roots = levels[0]
    world_rot[:, roots] = local_rot[:, roots]
    world_pos[:, roots] = translations[:, roots]
    for level in levels[1:]:
        parent = parents[level]
        parent_rot = world_rot[:, parent]
        world_rot[:, level] = parent_rot @ local_rot[:, level]
        world_pos[:, level] = world_pos[:, parent] + (parent_rot @ translations[:, level, :, None])[..., 0]
    return world_rot, world_pos


@dataclass(frozen=True, eq=False)
class DofKinematics:
    """World transforms of a pose given by its channel angles, with the world axis of every channel.

    Attributes
    ----------
    dofs : EulerDofs
        The channels.
    world_rot : numpy.ndarray, shape (..., J, 3, 3)
        World rotation matrices (``...``: the leading dimensions of the angles).
    world_pos : numpy.ndarray, shape (..., J, 3)
        World positions, file units.
    axes : numpy.ndarray, shape (..., D, 3)
        Unit world axes of the rotation channels.
    translation_axes : numpy.ndarray, shape (..., 3, 3)
        Columns: the world directions of the translation joint's local X, Y, Z (its parent's world rotation).
    """

    dofs: EulerDofs
    world_rot: np.ndarray
    world_pos: np.ndarray
    axes: np.ndarray
    translation_axes: np.ndarray


def _rotation_parts() -> np.ndarray:
    """``(3, 3, 3, 3)``: for each axis a, the constant, cosine and sine parts of the rotation about a (entry
    ``(i, k)`` of the rotation by θ is ``constant[i, k] + cos θ · cosine[i, k] + sin θ · sine[i, k]``)."""
    parts = np.zeros((3, 3, 3, 3))
    for a in range(3):
        i, k = (a + 1) % 3, (a + 2) % 3
        parts[a, 0, a, a] = 1.0
        parts[a, 1, i, i] = parts[a, 1, k, k] = 1.0
        parts[a, 2, i, k], parts[a, 2, k, i] = -1.0, 1.0
    return parts


_ROTATION_PARTS = _rotation_parts()


def dof_forward_kinematics(
    dofs: EulerDofs, angles: np.ndarray, translations: np.ndarray, pre_rotations: np.ndarray | None = None
) -> DofKinematics:
    """Forward kinematics from channel angles, with every channel's world axis.

    The same world transforms as :func:`segue.kinematics.forward.forward_kinematics` (which works from
    quaternions), computed level by level of the tree with rotation matrices so that the partial products giving
    each channel's world axis come out on the way; this is what the COM Jacobian and the balance optimiser
    evaluate many times per pose.

    Parameters
    ----------
    dofs : EulerDofs
        The channels.
    angles : array_like, shape (..., D)
        Channel angles, radians.
    translations : array_like, shape (..., J, 3)
        Local translations, file units.
    pre_rotations : numpy.ndarray, shape (J, 3, 3), optional
        Constant rotations applied before each joint's channels (local rotation = pre-rotation · channel
        rotations): a reduced tree uses them for the fixed joints it leaves out.

    Returns
    -------
    DofKinematics
    """
    angles = np.asarray(angles, dtype=float)
    translations = np.asarray(translations, dtype=float)
    skeleton = dofs.skeleton
    joints = skeleton.num_joints
    if angles.ndim == 1 and translations.ndim == 2:
        lead = ()
        angles, translations = angles[None], translations[None]
    else:
        lead = np.broadcast_shapes(angles.shape[:-1], translations.shape[:-2])
        angles = np.broadcast_to(angles, lead + angles.shape[-1:]).reshape(-1, dofs.num_rotations)
        translations = np.broadcast_to(translations, lead + (joints, 3)).reshape(-1, joints, 3)
    count = len(angles)
    # Every joint has three channel slots; an empty slot is a rotation by 0 (column D of the padded angles).
    padded = np.concatenate((angles, np.zeros((count, 1))), axis=1)[:, dofs.slot_column.ravel(), None, None]
    constant, cosine, sine = dofs.slot_parts
    slots = (constant + np.cos(padded) * cosine + np.sin(padded) * sine).reshape(count, 3, joints, 3, 3)
    # prefix[:, s]: the product of a joint's channels before slot s; the local rotation is that of all three.
    prefix = np.empty_like(slots)
    if pre_rotations is None:
        prefix[:, 0] = np.eye(3)
        prefix[:, 1] = slots[:, 0]
    else:
        prefix[:, 0] = pre_rotations
        prefix[:, 1] = pre_rotations @ slots[:, 0]
    prefix[:, 2] = prefix[:, 1] @ slots[:, 1]
    local_rot = prefix[:, 2] @ slots[:, 2]
    parents = skeleton.parents
    world_rot, world_pos = matrix_forward_kinematics(dofs.levels, parents, local_rot, translations)
    roots = dofs.levels[0]
    parent_rot = world_rot[:, np.maximum(parents, 0)]
    parent_rot[:, roots] = np.eye(3)
    # Channel d turns about column axis[d] of (parent world rotation x its joint's earlier channels).
    frames = parent_rot[:, dofs.joint] @ prefix[:, dofs.slot, dofs.joint]
    axes = np.swapaxes(frames, -1, -2)[:, dofs.columns_index, dofs.axis]
    translation_axes = parent_rot[:, dofs.translation_joint]
    return DofKinematics(
        dofs,
        world_rot.reshape(lead + (joints, 3, 3)),
        world_pos.reshape(lead + (joints, 3)),
        axes.reshape(lead + (dofs.num_rotations, 3)),
        translation_axes.reshape(lead + (3, 3)),
    )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of vectors (:func:`numpy.cross` with less overhead on small arrays).

    Parameters
    ----------
    a, b : array_like, shape (..., 3)
        Vectors, broadcast.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
    """
    a = np.asarray(a)
    b = np.asarray(b)
    return a[..., _NEXT] * b[..., _AFTER] - a[..., _AFTER] * b[..., _NEXT]


_NEXT = np.array([1, 2, 0])


_AFTER = np.array([2, 0, 1])


def point_jacobian(kinematics: DofKinematics, joint: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Jacobians of world points fixed to joints, by every channel and the translation.

    Column ``d`` is ``mu_d x (x - p_j)`` for the channels of the joints above the point (paper eq. 12), zero for
    the others; the translation columns are the translation axes for points below the translation joint.

    Parameters
    ----------
    kinematics : DofKinematics
        The pose.
    joint : numpy.ndarray, shape (P,)
        The joint each point is fixed to.
    points : numpy.ndarray, shape (..., P, 3)
        The points' world positions, file units.

    Returns
    -------
    numpy.ndarray, shape (..., P, 3, D + 3)
        File units per radian (rotation columns) and per file unit (translation columns).
    """
    dofs = kinematics.dofs
    joint = np.asarray(joint, dtype=np.intp)
    points = np.asarray(points, dtype=float)
    above = dofs.subtree[dofs.joint][:, joint].T  # (P, D): the channel's joint is above the point
    arm = points[..., :, None, :] - kinematics.world_pos[..., None, dofs.joint, :]
    rotation = cross(kinematics.axes[..., None, :, :], arm) * above[..., None]
    moved = dofs.subtree[dofs.translation_joint, joint].astype(float)
    translation = kinematics.translation_axes[..., None, :, :] * moved[:, None, None]
    return np.concatenate((np.swapaxes(rotation, -1, -2), translation), axis=-1)


@dataclass(frozen=True, eq=False)
class ReducedTree:
    """A skeleton cut down to the joints that move, the others frozen at one pose (see :func:`reduce_tree`).

    Attributes
    ----------
    dofs : EulerDofs
        The channels of the reduced skeleton: the kept joints' channels, the translation joint's translation;
        its joint ``k`` stands for original joint ``joints[k]``.
    joints : numpy.ndarray, shape (K,)
        Original index of each kept joint.
    pre_rotations : numpy.ndarray, shape (K, 3, 3)
        Constant rotation before each kept joint's channels: the frozen joints between it and its kept parent,
        and its own rotation when none of its channels is kept.
    translations : numpy.ndarray, shape (K, 3)
        Local translations of the kept joints, file units (the translation joint's is its own local
        translation, to be replaced by the variable one).
    columns : numpy.ndarray, shape (D_k,)
        Original rotation-channel index of each reduced channel.
    keeper : numpy.ndarray, shape (J,)
        For each original joint, the kept joint (reduced index) it rides on.
    world_rot, world_pos : numpy.ndarray, shapes (J, 3, 3) and (J, 3)
        The original pose's world transforms.
    """

    dofs: EulerDofs
    joints: np.ndarray
    pre_rotations: np.ndarray
    translations: np.ndarray
    columns: np.ndarray
    keeper: np.ndarray
    world_rot: np.ndarray
    world_pos: np.ndarray

    def attach(self, joint: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points fixed to original joints, as points of the reduced tree (the same world points at the frozen pose,
        riding on the kept joint).

        Parameters
        ----------
        joint : numpy.ndarray, shape (P,)
            Original joints.
        offset : numpy.ndarray, shape (P, 3)
            Offsets in those joints' frames, file units.

        Returns
        -------
        kept : numpy.ndarray, shape (P,)
            Reduced joint indices.
        local : numpy.ndarray, shape (P, 3)
            Offsets in the kept joints' frames, file units.
        """
        joint = np.asarray(joint, dtype=np.intp)
        world = self.world_pos[joint] + np.einsum("pij,pj->pi", self.world_rot[joint], offset)
        kept = self.keeper[joint]
        original = self.joints[kept]
        local = np.einsum("pji,pj->pi", self.world_rot[original], world - self.world_pos[original])
        return kept, local

    def kinematics(self, angles: np.ndarray, translation: np.ndarray) -> DofKinematics:
        """World transforms of the kept joints.

        Parameters
        ----------
        angles : array_like, shape (..., D_k)
            Reduced channel angles, radians.
        translation : array_like, shape (..., 3)
            The translation joint's local translation, file units.

        Returns
        -------
        DofKinematics
        """
        translations = np.repeat(self.translations[None], int(np.prod(np.shape(translation)[:-1])), axis=0)
        translations = translations.reshape(np.shape(translation)[:-1] + self.translations.shape)
        translations[..., self.dofs.translation_joint, :] = translation
        return dof_forward_kinematics(self.dofs, angles, translations, self.pre_rotations)


def reduce_tree(dofs: EulerDofs, joints, rotations: np.ndarray, translations: np.ndarray) -> ReducedTree:
    """Freeze every joint but some at one pose.

    The kept joints are ``joints``, the roots and the joints from the root to the translation joint; every
    other joint rides rigidly on its nearest kept ancestor. All channels of the given joints stay free.
    Evaluating the reduced tree gives the same world transforms for the kept joints as the full one, at a
    fraction of the cost when few joints move (the balance optimiser frees the legs, spine and pelvis only).

    Parameters
    ----------
    dofs : EulerDofs
        The full tree's channels.
    joints : iterable of int
        The joints that move.
    rotations : numpy.ndarray, shape (J, 4)
        Local rotations of the pose, unit quaternions.
    translations : numpy.ndarray, shape (J, 3)
        Local translations of the pose, file units.

    Returns
    -------
    ReducedTree
    """
    skeleton = dofs.skeleton
    parents = skeleton.parents
    keep = np.zeros(skeleton.num_joints, dtype=bool)
    keep[np.asarray(list(joints), dtype=np.intp)] = True
    keep[skeleton.roots] = True
    joint = dofs.translation_joint
    while joint >= 0:
        keep[joint] = True
        joint = parents[joint]
    local_rot = quat_to_matrix(rotations)
    world_rot, world_pos = (v[0] for v in matrix_forward_kinematics(dofs.levels, parents, local_rot[None], translations[None]))
    moving = np.asarray(sorted(set(np.asarray(list(joints), dtype=np.intp).tolist())), dtype=np.intp)
    kept = np.flatnonzero(keep)
    index = np.full(skeleton.num_joints, -1, dtype=np.intp)
    index[kept] = np.arange(len(kept))
    keeper = np.empty(skeleton.num_joints, dtype=np.intp)
    for j in range(skeleton.num_joints):
        keeper[j] = index[j] if keep[j] else keeper[parents[j]]
    new_parents = np.where(parents[kept] < 0, -1, keeper[np.maximum(parents[kept], 0)])
    pre_rotations = np.empty((len(kept), 3, 3))
    offsets = np.empty((len(kept), 3))
    channels = []
    for k, j in enumerate(kept):
        is_moving = j in moving
        position = tuple(c for c in skeleton.channels[j] if c in POSITION_CHANNELS) if j == dofs.translation_joint else ()
        rotation = tuple(c for c in skeleton.channels[j] if c in ROTATION_CHANNELS) if is_moving else ()
        channels.append(position + rotation)
        if new_parents[k] < 0:
            frame_rot, frame_pos = np.eye(3), np.zeros(3)
            fixed = np.eye(3)
        else:
            parent = kept[new_parents[k]]
            frame_rot, frame_pos = world_rot[parent], world_pos[parent]
            fixed = frame_rot.T @ world_rot[parents[j]]
        pre_rotations[k] = fixed if is_moving else fixed @ local_rot[j]
        offsets[k] = frame_rot.T @ (world_pos[j] - frame_pos)
    reduced = Skeleton(tuple(skeleton.names[j] for j in kept), new_parents, offsets, tuple(channels))
    reduced_dofs = euler_dofs(reduced, int(index[dofs.translation_joint]))
    columns = dofs.of_joints(moving)
    return ReducedTree(reduced_dofs, kept, pre_rotations, offsets, columns, keeper, world_rot, world_pos)

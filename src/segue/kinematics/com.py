"""Centre of mass of a motion and its Jacobian with respect to every Euler channel and the root translation.

With the body model of :mod:`segue.character.segments` (point masses ``m_s`` fixed in joint frames), the whole-body COM is
``c = Σ m_s x_s / M``. Turning rotation channel ``d`` of joint ``j`` (world axis ``μ_d`` through the joint's
position ``p_j``) moves every mass below ``j`` about that axis, so (paper eq. 11–13, mass-weighted subtree form)

    ∂c/∂θ_d = (M_j / M) · μ_d × (c_j − p_j),

with ``M_j`` and ``c_j`` the mass and COM of the subtree below ``j`` (``M_j c_j`` is summed once per joint,
not once per channel). A root translation moves the subtree of the translation joint rigidly:
``∂c/∂t = (M_t / M) · R_parent``. Angles are in radians, lengths in file units; columns follow
:class:`segue.kinematics.dofs.EulerDofs`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..model.motion import Motion, expect_motion
from ..model.rotation import quat_rotate
from .dofs import DofKinematics, EulerDofs, euler_angles
from .forward import fk, world_components


def motion_com(motion: Motion, body: BodyModel) -> np.ndarray:
    """Centre of mass of every frame of a motion.

    Parameters
    ----------
    motion : Motion
        ``F`` frames.
    body : BodyModel
        The segment masses on its skeleton.

    Returns
    -------
    numpy.ndarray, shape (F, 3)
        World positions, file units.
    """
    world_rot, world_pos = fk(motion)
    return center_of_mass(body, world_rot, world_pos)


@lru_cache(maxsize=256)
def _mass_layout(body: BodyModel, dofs: EulerDofs) -> tuple[np.ndarray, np.ndarray]:
    """``(W, M)``: ``W[j, s]`` the mass of segment ``s`` if it lies below joint ``j`` (else 0), ``M = W.sum(1)``."""
    owner = np.zeros((dofs.skeleton.num_joints, body.num_segments))
    owner[body.joint, np.arange(body.num_segments)] = body.mass
    weights = dofs.subtree.astype(float) @ owner
    return weights, weights.sum(axis=1)


def com_jacobian(body: BodyModel, kinematics: DofKinematics) -> tuple[np.ndarray, np.ndarray]:
    """COM and its Jacobian at the poses of ``kinematics``.

    Parameters
    ----------
    body : BodyModel
        The segment masses.
    kinematics : DofKinematics
        World transforms and channel axes of the poses (:func:`segue.kinematics.dofs.dof_forward_kinematics`).

    Returns
    -------
    com : numpy.ndarray, shape (..., 3)
        World positions, file units.
    jacobian : numpy.ndarray, shape (..., 3, D + 3)
        Column ``d < D``: the derivative by rotation channel ``d`` (file units per radian); columns ``D..D+2``:
        by the local X, Y, Z translation of the translation joint (see :class:`segue.kinematics.dofs.EulerDofs`).
    """
    segments = segment_positions(body, kinematics.world_rot, kinematics.world_pos)
    return _com_jacobian(body, kinematics.dofs, segments, kinematics.world_pos, kinematics.axes, kinematics.translation_axes)


def _com_jacobian(
    body: BodyModel, dofs: EulerDofs, segments: np.ndarray, world_pos: np.ndarray, axes: np.ndarray, translation_axes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """COM and Jacobian (see :func:`com_jacobian`) from the segment positions ``(..., S, 3)``, the joint
    positions ``(..., J, 3)``, the world axes of the channels ``(..., D, 3)`` and the translation axes
    ``(..., 3, 3)`` (columns: the world directions of the translation joint's local X, Y, Z)."""
    total = body.total_mass
    weights, mass = _mass_layout(body, dofs)
    # First moment M_j c_j of the masses below each joint. (A stacked product, one small one per frame: a
    # single large BLAS product would start threads, which on a busy machine cost more than they save.)
    moment = weights @ segments
    com = (body.mass / total) @ segments
    # (M_j / M) μ × (c_j − p_j) = μ × (M_j c_j − M_j p_j) / M, the arm per joint, then per channel.
    arm = ((moment - mass[:, None] * world_pos) * (1.0 / total))[..., dofs.joint, :]
    rotations = dofs.num_rotations
    jacobian = np.empty(arm.shape[:-2] + (3, rotations + 3))
    # μ × arm, component by component, straight into the Jacobian's rows.
    mu_x, mu_y, mu_z = axes[..., 0], axes[..., 1], axes[..., 2]
    arm_x, arm_y, arm_z = arm[..., 0], arm[..., 1], arm[..., 2]
    np.subtract(mu_y * arm_z, mu_z * arm_y, out=jacobian[..., 0, :rotations])
    np.subtract(mu_z * arm_x, mu_x * arm_z, out=jacobian[..., 1, :rotations])
    np.subtract(mu_x * arm_y, mu_y * arm_x, out=jacobian[..., 2, :rotations])
    np.multiply(translation_axes, mass[dofs.translation_joint] / total, out=jacobian[..., rotations:])
    return com, jacobian


def motion_com_jacobian(
    motion: Motion, body: BodyModel, dofs: EulerDofs, angles: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """COM and its Jacobian for every frame of a motion (see :func:`com_jacobian`).

    The columns are derivatives by the channel angles of the motion's rotations. An Euler rotation has two sets
    of angles, and the middle channel's column changes sign between them: pass the angles one works with (which
    also saves converting them). Vectorised over frames without products of rotation matrices, in the layout of
    the forward kinematics' kernel (component-first, joint-major: every step runs on long contiguous rows of
    frames, and nothing is transposed until the Jacobian is written): the world quaternions
    (:func:`segue.kinematics.forward.world_components`), the entries of their rotation matrices, and the world
    axis of every channel gathered from the matrices' columns (:func:`_channel_axes`).

    Parameters
    ----------
    motion : Motion
        ``F`` frames.
    body : BodyModel
        The segment masses.
    dofs : EulerDofs
        The channels (``D`` rotations and the translation).
    angles : numpy.ndarray, shape (F, D), optional
        The channel angles of ``motion.rotations``, radians; :func:`segue.kinematics.dofs.euler_angles` of them
        when None.

    Returns
    -------
    com : numpy.ndarray, shape (F, 3)
        File units.
    jacobian : numpy.ndarray, shape (F, 3, D + 3)
        Columns as :func:`com_jacobian`.
    """
    expect_motion(motion)
    world_rot, world_pos = world_components(motion.skeleton, motion.rotations, motion.translations)
    angles = euler_angles(dofs, motion.rotations) if angles is None else np.asarray(angles, dtype=float)
    matrices = _matrix_entries(world_rot)
    total = body.total_mass
    weights, mass = _mass_layout(body, dofs)
    # Segment COMs x_s = p_j + R_j o_s, (3, S, F).
    # (np.take: a gather much quicker than fancy indexing here)
    rot, offset = np.take(matrices, body.joint, axis=2), body.offset[:, :, None]
    segments = np.take(world_pos, body.joint, axis=0).transpose(1, 0, 2) + (rot[:, 0] * offset[:, 0] + rot[:, 1] * offset[:, 1]
                                                          + rot[:, 2] * offset[:, 2])
    com = (body.mass / total) @ segments
    # (M_j / M) μ × (c_j − p_j) = μ × (M_j c_j − M_j p_j) / M: the arm per joint (3, J, F), then per channel.
    arm = np.take((weights @ segments - mass[:, None] * world_pos.transpose(1, 0, 2)) * (1.0 / total), dofs.joint,
                  axis=1)
    mu = _channel_axes(dofs, matrices, angles)
    rotations = dofs.num_rotations
    jacobian = np.empty((world_rot.shape[-1], 3, rotations + 3))
    rows = jacobian.transpose(1, 2, 0)  # (3, D + 3, F): μ × arm, component by component, straight into it
    np.subtract(mu[1] * arm[2], mu[2] * arm[1], out=rows[0, :rotations])
    np.subtract(mu[2] * arm[0], mu[0] * arm[2], out=rows[1, :rotations])
    np.subtract(mu[0] * arm[1], mu[1] * arm[0], out=rows[2, :rotations])
    # A root translation moves the translation joint's subtree along its parent's axes: (M_t / M) R_parent.
    parent = dofs.skeleton.parents[dofs.translation_joint]
    rows[:, rotations:] = (matrices[:, :, parent] if parent >= 0 else np.eye(3)[:, :, None]) * (
        mass[dofs.translation_joint] / total)
    return np.ascontiguousarray(com.T), jacobian


def _matrix_entries(world_rot: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(3, 3, J, F)`` (row, column, joint, frame) of unit quaternions ``(J, 4, F)``."""
    w, x, y, z = world_rot[:, 0], world_rot[:, 1], world_rot[:, 2], world_rot[:, 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    matrices = np.empty((3, 3) + w.shape)
    np.subtract(1.0, 2.0 * (yy + zz), out=matrices[0, 0])
    np.multiply(2.0, xy - zw, out=matrices[0, 1])
    np.multiply(2.0, xz + yw, out=matrices[0, 2])
    np.multiply(2.0, xy + zw, out=matrices[1, 0])
    np.subtract(1.0, 2.0 * (xx + zz), out=matrices[1, 1])
    np.multiply(2.0, yz - xw, out=matrices[1, 2])
    np.multiply(2.0, xz - yw, out=matrices[2, 0])
    np.multiply(2.0, yz + xw, out=matrices[2, 1])
    np.subtract(1.0, 2.0 * (xx + yy), out=matrices[2, 2])
    return matrices


def _channel_axes(dofs: EulerDofs, matrices: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """World axes ``(3, D, F)`` of every rotation channel from the world rotation matrices ``(3, 3, J, F)``
    (:func:`_matrix_entries`) and the channel angles ``(F, D)``, radians.

    Channel ``k`` of a joint turns about its parent's rotation times the joint's channels before ``k``, applied
    to the channel's elementary axis ``e_k`` (eq. 13). For the first channel that is a column of the parent's
    matrix; for the last, a column of the joint's own matrix (the rotations after it leave ``e_k`` alone); for
    the middle one of three, ``R_0(θ_0) e_1 = cos θ_0 e_1 + sin θ_0 (e_0 × e_1)``, a mix of two of the
    parent's columns. Above a root the parent's rotation is the identity: its columns are the elementary axes.
    """
    layout = _axis_layout(dofs)
    identity = np.eye(3)[:, :, None]
    columns = matrices.reshape(3, -1, matrices.shape[-1])  # (3, 3 J, F): column c of joint j at c J + j
    axes = np.take(columns, layout.entries, axis=1)
    axes[:, layout.unrotated] = identity[:, layout.column[layout.unrotated]]
    middle = layout.middle
    if len(middle):
        first = angles[:, middle - 1].T
        mixed = np.take(columns, layout.other_entries, axis=1)
        mixed[:, layout.unrotated_middle] = identity[:, layout.other[layout.unrotated_middle]]
        axes[:, middle] = np.cos(first) * axes[:, middle] + (np.sin(first) * layout.sign[:, None]) * mixed
    return axes


@dataclass(frozen=True)
class _AxisLayout:
    """Where each channel's world axis is found (see :func:`_channel_axes`): ``matrix (D,)`` the joint whose
    world matrix holds it, ``column (D,)`` its column, ``unrotated`` the channels whose matrix is the identity
    above a root instead; ``middle (M,)`` the middle channels of three, with ``other (M,)`` the second column
    mixed in, ``sign (M,)`` of ``e_0 × e_1 = sign · e_other``, and ``unrotated_middle`` those of roots;
    ``entries (D,)`` and ``other_entries (M,)`` those columns' places among a frame's ``3 J`` columns,
    ``column · J + joint``."""

    matrix: np.ndarray
    column: np.ndarray
    unrotated: np.ndarray
    middle: np.ndarray
    other: np.ndarray
    sign: np.ndarray
    unrotated_middle: np.ndarray
    entries: np.ndarray
    other_entries: np.ndarray


@lru_cache(maxsize=64)
def _axis_layout(dofs: EulerDofs) -> _AxisLayout:
    parents = dofs.skeleton.parents[dofs.joint]
    counts = np.bincount(dofs.joint, minlength=dofs.skeleton.num_joints)[dofs.joint]
    last = dofs.slot == counts - 1
    matrix = np.where(last, dofs.joint, np.maximum(parents, 0))
    unrotated = ~last & (parents < 0)
    middle = np.flatnonzero(~last & (dofs.slot == 1))
    first_axis = dofs.axis[middle - 1]
    other = 3 - first_axis - dofs.axis[middle]
    sign = np.where((dofs.axis[middle] - first_axis) % 3 == 1, 1.0, -1.0)
    joints = dofs.skeleton.num_joints
    return _AxisLayout(matrix, dofs.axis.copy(), np.flatnonzero(unrotated), middle, other, sign,
                       np.flatnonzero(unrotated[middle]), dofs.axis * joints + matrix, other * joints + matrix[middle])


def pinocchio_model(body: BodyModel, dofs: EulerDofs, translations: np.ndarray):
    """The same tree and masses as a pinocchio model (``pip install pin``), to compare with or to go on in it.

    Each Euler channel becomes a revolute joint about its axis (``JointModelRX/RY/RZ``, in channel order at
    the joint's position), the translation joint gets a 3-DOF ``JointModelTranslation`` before its rotations,
    and every segment an inertia of its mass at its offset (no rotational inertia).

    Parameters
    ----------
    body : BodyModel
        The segment masses.
    dofs : EulerDofs
        The channels, ``D + 3`` columns.
    translations : numpy.ndarray, shape (J, 3)
        The fixed local translations, file units.

    Returns
    -------
    model : pinocchio.Model
    columns : numpy.ndarray, shape (D + 3,)
        For each of our Jacobian columns, its column in pinocchio's configuration (and velocity) vector:
        ``q[columns] = (angles, translation)``.
    """
    import pinocchio

    skeleton = dofs.skeleton
    model = pinocchio.Model()
    revolute = (pinocchio.JointModelRX, pinocchio.JointModelRY, pinocchio.JointModelRZ)
    frame_of = {}  # our joint -> the pinocchio joint carrying its frame (0, the universe, for none)
    columns = np.zeros(dofs.num_columns, dtype=int)
    for j in range(skeleton.num_joints):
        parent = 0 if skeleton.parents[j] < 0 else frame_of[int(skeleton.parents[j])]
        placement = pinocchio.SE3(np.eye(3), np.array(translations[j], dtype=float))
        if j == dofs.translation_joint:
            parent = model.addJoint(parent, pinocchio.JointModelTranslation(), pinocchio.SE3.Identity(), f"{skeleton.names[j]}.translation")
            columns[dofs.num_rotations :] = model.joints[parent].idx_v + np.arange(3)
            placement = pinocchio.SE3.Identity()
        for d in np.flatnonzero(dofs.joint == j):
            parent = model.addJoint(parent, revolute[int(dofs.axis[d])](), placement, f"{skeleton.names[j]}.{d}")
            columns[d] = model.joints[parent].idx_v
            placement = pinocchio.SE3.Identity()
        if not placement.isIdentity():
            raise ValueError(f"joint {skeleton.names[j]!r} has no channels: pinocchio needs a joint to hang it on")
        frame_of[j] = parent
    for mass, joint, offset in zip(body.mass, body.joint, body.offset):
        inertia = pinocchio.Inertia(float(mass), np.array(offset, dtype=float), np.zeros((3, 3)))
        model.appendBodyToJoint(frame_of[int(joint)], inertia, pinocchio.SE3.Identity())
    return model, columns


@dataclass(frozen=True, eq=False)
class BodyModel:
    """Segments fixed in joint frames: segment ``s`` weighs ``mass[s]``, has its COM at ``offset[s]`` in the frame of
    joint ``joint[s]`` and turns with that joint.

    Attributes
    ----------
    names : tuple of str, length S
        Segment names, e.g. ``'head'``, ``'upper_trunk'``, ``'left_thigh'``.
    mass : numpy.ndarray, shape (S,)
        Segment masses, kilograms (or fractions of the body mass when the total is 1).
    joint : numpy.ndarray, shape (S,)
        Joint index each segment is attached to.
    offset : numpy.ndarray, shape (S, 3)
        Segment COM in that joint's frame, file units.
    sex : str
        ``'male'`` or ``'female'`` (the table used).
    moments : numpy.ndarray, shape (S, 3, 3), optional
        Second moment of each segment about its COM, ``J = Σ m d dᵀ`` in the owning joint's frame (mass × file
        units²; the inertia tensor is ``tr(J) 1 − J``); None for point masses.
    """

    names: tuple[str, ...]
    mass: np.ndarray
    joint: np.ndarray
    offset: np.ndarray
    sex: str
    moments: np.ndarray | None = None

    @property
    def total_mass(self) -> float:
        """Total mass ``M`` of the segments: kilograms, or 1 with ``mass=1``."""
        return float(self.mass.sum())

    @property
    def num_segments(self) -> int:
        """Number of segments (point masses)."""
        return len(self.names)


def segment_positions(body: BodyModel, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """World positions of the segment COMs from world joint rotations and positions.

    Parameters
    ----------
    body : BodyModel
        ``S`` segments.
    world_rot : numpy.ndarray, shape (..., J, 4) or (..., J, 3, 3)
        World rotations, quaternions (as :func:`segue.kinematics.forward.forward_kinematics` gives) or rotation
        matrices.
    world_pos : numpy.ndarray, shape (..., J, 3)
        World positions, file units.

    Returns
    -------
    numpy.ndarray, shape (..., S, 3)
        File units.
    """
    rot = world_rot[..., body.joint, :] if world_rot.shape[-1] == 4 else world_rot[..., body.joint, :, :]
    if rot.shape[-1] == 4:
        local = quat_rotate(rot, body.offset)
    else:
        local = (rot @ body.offset[..., None])[..., 0]
    return world_pos[..., body.joint, :] + local


def center_of_mass(body: BodyModel, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """Whole-body centre of mass from world joint rotations and positions.

    Parameters
    ----------
    body : BodyModel
        The segment masses.
    world_rot : numpy.ndarray, shape (..., J, 4) or (..., J, 3, 3)
        World rotations (see :func:`segment_positions`).
    world_pos : numpy.ndarray, shape (..., J, 3)
        World positions, file units.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        File units.
    """
    return np.einsum("s,...sc->...c", body.mass / body.total_mass, segment_positions(body, world_rot, world_pos))

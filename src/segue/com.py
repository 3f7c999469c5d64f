"""Centre of mass of a motion and its Jacobian with respect to every Euler channel and the root translation.

With the body model of :mod:`segue.body` (point masses ``m_s`` fixed in joint frames), the whole-body COM is
``c = Σ m_s x_s / M``. Turning rotation channel ``d`` of joint ``j`` (world axis ``μ_d`` through the joint's
position ``p_j``) moves every mass below ``j`` about that axis, so (paper eq. 11–13, mass-weighted subtree form)

    ∂c/∂θ_d = (M_j / M) · μ_d × (c_j − p_j),

with ``M_j`` and ``c_j`` the mass and COM of the subtree below ``j`` (``M_j c_j`` is summed once per joint,
not once per channel). A root translation moves the subtree of the translation joint rigidly:
``∂c/∂t = (M_t / M) · R_parent``. Angles are in radians, lengths in file units; columns follow
:class:`segue.kinematics.EulerDofs`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .body import BodyModel, center_of_mass, segment_positions
from .kinematics import DofKinematics, EulerDofs, cross, dof_forward_kinematics, euler_angles, fk
from .motion import Motion


def motion_com(motion: Motion, body: BodyModel) -> np.ndarray:
    """Centre of mass ``(F, 3)`` of every frame of ``motion``, file units."""
    world_rot, world_pos = fk(motion)
    return center_of_mass(body, world_rot, world_pos)


def subtree_mass(body: BodyModel, dofs: EulerDofs) -> np.ndarray:
    """Mass of the subtree below (and including) each joint ``(J,)``."""
    return _mass_layout(body, dofs)[1]


@lru_cache(maxsize=256)
def _mass_layout(body: BodyModel, dofs: EulerDofs) -> tuple[np.ndarray, np.ndarray]:
    """``(W, M)``: ``W[j, s]`` the mass of segment ``s`` if it lies below joint ``j`` (else 0), ``M = W.sum(1)``."""
    owner = np.zeros((dofs.skeleton.num_joints, body.num_segments))
    owner[body.joint, np.arange(body.num_segments)] = body.mass
    weights = dofs.subtree.astype(float) @ owner
    return weights, weights.sum(axis=1)


def com_jacobian(body: BodyModel, kinematics: DofKinematics) -> tuple[np.ndarray, np.ndarray]:
    """COM ``(..., 3)`` and its Jacobian ``(..., 3, D + 3)`` at the poses of ``kinematics``.

    Column ``d < D`` is the derivative with respect to rotation channel ``d`` (per radian), columns ``D..D+2``
    with respect to the local X, Y, Z translation of the translation joint (see :class:`segue.kinematics.EulerDofs`).
    """
    dofs = kinematics.dofs
    total = body.total_mass
    segments = segment_positions(body, kinematics.world_rot, kinematics.world_pos)
    # First moment M_j c_j of the masses below each joint.
    weights, mass = _mass_layout(body, dofs)
    moment = weights @ segments
    com = moment[..., dofs.skeleton.roots, :].sum(axis=-2) / total
    joint = dofs.joint
    # (M_j / M) μ × (c_j − p_j) = μ × (M_j c_j − M_j p_j) / M.
    arm = (moment[..., joint, :] - mass[joint, None] * kinematics.world_pos[..., joint, :]) / total
    rotation = cross(kinematics.axes, arm)
    translation = kinematics.translation_axes * (mass[dofs.translation_joint] / total)
    return com, np.concatenate((np.swapaxes(rotation, -1, -2), translation), axis=-1)


def motion_com_jacobian(motion: Motion, body: BodyModel, dofs: EulerDofs) -> tuple[np.ndarray, np.ndarray]:
    """COM ``(F, 3)`` and its Jacobian ``(F, 3, D + 3)`` for every frame of ``motion`` (see :func:`com_jacobian`)."""
    kinematics = dof_forward_kinematics(dofs, euler_angles(dofs, motion.rotations), motion.translations)
    return com_jacobian(body, kinematics)


def pinocchio_model(body: BodyModel, dofs: EulerDofs, translations: np.ndarray):
    """The same tree and masses as a pinocchio model (``pip install pin``), to compare with or to go on in it.

    Each Euler channel becomes a revolute joint about its axis (``JointModelRX/RY/RZ``, in channel order at
    the joint's position), the translation joint gets a 3-DOF ``JointModelTranslation`` before its rotations,
    and every segment an inertia of its mass at its offset (no rotational inertia). ``translations (J, 3)``
    are the fixed local translations. Returns the model and, for each of our Jacobian columns, its column
    in pinocchio's configuration (and velocity) vector: ``q[columns] = (angles, translation)``.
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

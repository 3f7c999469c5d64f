"""Where the body is and which way it faces on the ground, and moving clips rigidly over it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..character.character import Character
from ..character.scene import Scene
from ..kinematics.forward import forward_kinematics, joint_world
from ..model.motion import Motion, resample
from ..model.rotation import quat_conj, quat_from_axis_angle, quat_mul, quat_rotate
from ..model.skeleton import Skeleton

#: relative frame-rate difference below which two clips count as having the same rate (BVH frame times are
#: written with about six digits).
SAME_RATE = 1e-4


def yaw(angle: np.ndarray, scene: Scene) -> np.ndarray:
    """Rotations about the positive up *axis* (not its sign).

    Headings are angles about this axis measured from the first ground axis towards the second
    (:attr:`segue.character.scene.Scene.ground_axes`): heading ``θ`` means the direction ``cos θ · g0 + sin θ · g1``.

    Parameters
    ----------
    angle : ndarray, shape (...)
        Angles (radians).
    scene : Scene
        The up axis.

    Returns
    -------
    ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    axis = np.zeros(3)
    axis[scene.up_axis] = 1.0
    return quat_from_axis_angle(axis, np.asarray(angle, dtype=float))


@dataclass(frozen=True)
class Facing:
    """Where the body is and which way it faces: the body's root joint and its forward axis.

    Attributes
    ----------
    joint : int
        The joint whose world transform is the character's (the pelvis where a body map is found: on some rigs
        the skeleton's root stays at the origin and the pelvis carries the motion).
    axis : ndarray, shape (3,)
        The joint's forward direction in its own frame (unit).
    scene : Scene
        The scene (up axis, ground plane).
    """

    joint: int
    axis: np.ndarray
    scene: Scene

    def world(self, skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray):
        """The world transform of the facing joint.

        Parameters
        ----------
        skeleton : Skeleton
            The hierarchy.
        rotations, translations : ndarray, shape (..., J, 4) and (..., J, 3)
            Local joint rotations and translations (file units).

        Returns
        -------
        tuple of ndarray
            World rotations ``(..., 4)`` and positions ``(..., 3)`` (file units) of :attr:`joint`.
        """
        return joint_world(skeleton, rotations, translations, self.joint)

    def headings(self, skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """Heading angles of the body (the joint's forward axis on the ground).

        Parameters
        ----------
        skeleton : Skeleton
            The hierarchy.
        rotations, translations : ndarray, shape (..., F, J, 4) and (..., F, J, 3)
            Local joint rotations and translations.

        Returns
        -------
        ndarray, shape (..., F)
            Radians about the positive up axis (:func:`yaw`), unwrapped over frames.
        """
        return self._headings(self.world(skeleton, rotations, translations)[0])

    def pose_headings(self, world_rot: np.ndarray) -> np.ndarray:
        """Heading angles of the body from world rotations already computed.

        Parameters
        ----------
        world_rot : ndarray, shape (..., F, J, 4)
            World rotations of the joints (:class:`segue.kinematics.forward.WorldPose`).

        Returns
        -------
        ndarray, shape (..., F)
            Radians about the positive up axis (:func:`yaw`), unwrapped over frames.
        """
        return self._headings(world_rot[..., self.joint, :])

    def _headings(self, world_rot: np.ndarray) -> np.ndarray:
        """Headings ``(..., F)`` (radians, unwrapped over frames) of the joint's world rotations ``(..., F, 4)``."""
        forward = quat_rotate(world_rot, self.axis)
        g0, g1 = self.scene.ground_axes
        return np.unwrap(np.arctan2(forward[..., g1], forward[..., g0]))

    def track(self, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
        """The body's headings and ground positions over a clip: :meth:`headings` and the facing joint's
        world position on the ground, from one forward kinematics.

        Parameters
        ----------
        motion : Motion
            The clip, ``F`` frames.

        Returns
        -------
        tuple of ndarray
            Headings ``(F,)`` (radians, unwrapped) and ground positions ``(F, 3)`` (file units).
        """
        world_rot, world_pos = self.world(motion.skeleton, motion.rotations, motion.translations)
        return self._headings(world_rot), self.scene.horizontal(world_pos)

    def momentum(self, skeleton: Skeleton) -> Momentum:
        """The joints carrying the body through the world (:meth:`Momentum.of`) of ``skeleton``."""
        return Momentum.of(skeleton, self.joint, self.scene.up)


@dataclass(frozen=True)
class Momentum:
    """Joints whose horizontal translation keeps its velocity when a side is extrapolated (``crossfade``).

    Attributes
    ----------
    skeleton : Skeleton
        The hierarchy.
    joints : ndarray of int, shape (M,)
        The joints, from the skeleton's root down to the pelvis, that have position channels.
    up : ndarray, shape (3,)
        The world up vector.
    """

    skeleton: Skeleton
    joints: np.ndarray
    up: np.ndarray

    @classmethod
    def of(cls, skeleton: Skeleton, body_root: int, up: np.ndarray) -> Momentum:
        """The joints from the skeleton's root down to ``body_root`` (the pelvis) that have position channels.

        Parameters
        ----------
        skeleton : Skeleton
            The hierarchy.
        body_root : int
            The joint that carries the body (the pelvis).
        up : ndarray, shape (3,)
            The world up vector.
        """
        chain = skeleton.chain(root_of(skeleton, body_root), body_root)
        return cls(skeleton, np.array([j for j in chain if skeleton.position_axes(j)], dtype=np.intp), up)

    def up_in_parents(self, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """The up direction in each of :attr:`joints`' parent frame at one pose.

        Parameters
        ----------
        rotations, translations : ndarray, shape (J, 4) and (J, 3)
            Local joint rotations and translations of the pose.

        Returns
        -------
        ndarray, shape (M, 3)
            Unit vectors.
        """
        world_rot = forward_kinematics(self.skeleton, rotations, translations)[0]
        parents = self.skeleton.parents[self.joints]
        ups = quat_rotate(quat_conj(world_rot[np.maximum(parents, 0)]), self.up)
        return np.where((parents < 0)[:, None], self.up, ups).reshape(-1, 3)


def root_of(skeleton: Skeleton, joint: int) -> int:
    """The root joint above ``joint`` (itself if it is a root) of ``skeleton``."""
    while skeleton.parents[joint] >= 0:
        joint = int(skeleton.parents[joint])
    return joint


def find_facing(motion: Motion, character: Character | None = None, sample: int = 200) -> Facing:
    """The :class:`Facing` of ``motion``: the pelvis (else the first root) and its forward axis.

    The forward axis is the body's facing (left-to-right hip axis crossed with up) brought into the joint's
    frame and averaged over ``sample`` frames at most; without a body map, the scene's forward direction at the
    first frame.

    Parameters
    ----------
    motion : Motion
        The clip.
    character : Character, optional
        Its skeleton's body map and scene (default: :meth:`segue.character.Character.of` ``motion``).
    sample : int
        Frames used at most, evenly spaced.

    Returns
    -------
    Facing
        The joint, its forward axis ``(3,)`` in its own frame, and the scene.
    """
    character = Character.of(motion) if character is None else character
    body, scene = character.body_map, character.scene
    joint = body.pelvis if body is not None else int(motion.skeleton.roots[0])
    frames = np.unique(np.linspace(0, motion.num_frames - 1, min(sample, motion.num_frames)).astype(int))
    if body is None:
        frames = frames[:1]
    world_rot, world_pos = forward_kinematics(motion.skeleton, motion.rotations[frames], motion.translations[frames])
    if body is not None:
        hips = world_pos[:, body.left_leg.upper] - world_pos[:, body.right_leg.upper]
        facing = scene.horizontal(np.cross(hips, scene.up))
    else:
        facing = scene.forward[None]
    facing = facing / np.maximum(np.linalg.norm(facing, axis=-1, keepdims=True), 1e-300)
    local = quat_rotate(quat_conj(world_rot[:, joint]), facing).mean(axis=0)
    norm = np.linalg.norm(local)
    if norm < 1e-9:
        raise ValueError("cannot find which way the body faces (its facing averages to nothing over the clip)")
    return Facing(joint, local / norm, scene)


def turn_on_ground(
    rotations: np.ndarray, translations: np.ndarray, roots: np.ndarray, angle: float, pivot: np.ndarray,
    target: np.ndarray, scene: Scene, *, copy: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Motion arrays turned about the vertical line through ``pivot`` and moved so that line goes through
    ``target``; heights are kept.

    Only the roots' values change (their rotations and translations are world values).

    Parameters
    ----------
    rotations, translations : ndarray, shape (F, J, 4) and (F, J, 3)
        Local joint rotations and translations (file units).
    roots : ndarray of int
        The skeleton's root joints.
    angle : float
        Radians about the up axis (:func:`yaw`).
    pivot, target : ndarray, shape (3,)
        Ground points (world, file units).
    scene : Scene
        The up axis.
    copy : bool
        Return new arrays; False: turn the roots of the arrays given, in place (views of a larger motion).

    Returns
    -------
    tuple of ndarray
        The new rotations ``(F, J, 4)`` and translations ``(F, J, 3)`` (the arrays given where not ``copy``).
    """
    turn = yaw(angle, scene)
    if copy:
        rotations = rotations.copy()
        translations = translations.copy()
    shift = scene.horizontal(target - pivot)
    rotations[:, roots] = quat_mul(turn, rotations[:, roots])
    relative = scene.horizontal(translations[:, roots] - pivot)
    vertical = translations[:, roots] - relative
    translations[:, roots] = vertical + quat_rotate(turn, relative) + shift
    return rotations, translations


def same_rate(a: float, b: float) -> bool:
    """Whether two frame rates ``a`` and ``b`` (frames per second) are equal within :data:`SAME_RATE`."""
    return abs(a - b) <= SAME_RATE * a


def at_rate(b: Motion, fps: float, seam: int) -> tuple[Motion, int]:
    """``b`` resampled to ``fps`` with a frame exactly at its frame ``seam``.

    Parameters
    ----------
    b : Motion
        The clip.
    fps : float
        The frame rate wanted.
    seam : int
        A frame of ``b`` (at its own rate) that must stay a frame.

    Returns
    -------
    tuple of (Motion, int)
        ``b`` at ``fps`` (itself where the rates are the same) and the index of that frame in it.
    """
    if same_rate(b.fps, fps):
        return b, seam
    after = resample(b[seam:], fps)
    before = resample(b[seam::-1], fps)[::-1] if seam else b[:0]
    joined_rot = np.concatenate((before.rotations[:-1], after.rotations)) if seam else after.rotations
    joined_trans = np.concatenate((before.translations[:-1], after.translations)) if seam else after.translations
    return Motion(b.skeleton, joined_rot, joined_trans, fps), max(0, len(before) - 1)


def clip_progress(heading: np.ndarray, ground: np.ndarray, start: int, stop: int) -> tuple[float, np.ndarray]:
    """Heading change and ground displacement from frame ``start`` to ``stop`` of a clip, the part beyond the
    clip's ends extrapolated at the end frame's rates.

    Parameters
    ----------
    heading : ndarray, shape (F,)
        The clip's headings (radians, unwrapped).
    ground : ndarray, shape (F, 3)
        The body root's ground positions (file units).
    start, stop : int
        Frames, perhaps beyond the clip's ends.

    Returns
    -------
    tuple
        The heading change (radians) and the ground displacement ``(3,)``.
    """
    last = len(heading) - 1
    def at(frame: int):
        if 0 <= frame <= last:
            return heading[frame], ground[frame]
        edge, inner = (0, min(1, last)) if frame < 0 else (last, max(last - 1, 0))
        steps = abs(frame - edge)
        return (heading[edge] + steps * (heading[edge] - heading[inner]),
                ground[edge] + steps * (ground[edge] - ground[inner]))
    h0, g0 = at(start)
    h1, g1 = at(stop)
    return h1 - h0, g1 - g0

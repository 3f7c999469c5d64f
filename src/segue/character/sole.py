"""The soles of a character: where each foot bears weight, as points fixed in the foot's joint frames.

Points
------
Eight points per foot (:data:`SOLE_POINTS`, left foot then right), each a fixed offset in the frame of the
ankle joint or of the toe joint (:class:`SoleModel`): the heel's back corners, :attr:`SoleSettings.heel_back
<segue.character.settings.SoleSettings.heel_back>` of the foot length behind the ankle; the heel pad's front
corners, under the ankle; the ball's corners, at the toe joint (on a rig without one, at ``ball − heel_back`` of
the foot length ahead of the ankle); the toe tip's corners, at the toe's End Site (or the farthest joint below
the toe) where it lies where a toe tip can, else by the proportions. The corners lie half the sole's width to
either side (``heel_width`` and ``tip_width`` of it at the heel and at the tips). A heel contact puts the heel
pad (:data:`HEEL_PART`: the heel and pad corners) on the ground, a toe contact the forefoot (:data:`TOE_PART`:
ball and tip).

Fitting
-------
:func:`fit_soles` places the points on the frames where the foot is *flat* (its ankle and its toe both within
``flat_clearance`` of their resting heights, the 5th percentiles over the frames; every frame for a foot that is
never flat): per frame the foot's forward direction is the ground direction from the ankle to the toe and the
sole's plane the height of the foot's lowest point (ankle, toe, tip); the points are placed in the world there,
taken into their joint's frame, and the median over the flat frames kept. A toe End Site is the tip only if, on
those frames, it lies 0.7–1.3 times the proportional distance ahead of the ankle, at least ``min_toe`` ahead of the
ball and at most ``tip_height`` above the sole (zero-length toe End Sites, End Sites pointing up or at the bases
of the toes are not tips). A :class:`segue.character.Character` fits its soles once, on the motion it is found
in, and every motion of it reuses them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.forward import WorldPose
from ..model.contacts import FEET, Contacts
from ..model.rotation import quat_conj, quat_rotate
from ..model.skeleton import Skeleton
from .bodymap import BodyMap, Limb
from .scene import Scene
from .settings import SoleSettings

#: the sole points of each foot, in order (``out`` is the foot's outer side).
SOLE_POINTS = ("heel_out", "heel_in", "pad_out", "pad_in", "ball_out", "ball_in", "tip_out", "tip_in")
#: the points a heel contact puts on the ground: the heel pad.
HEEL_PART = np.array([True, True, True, True, False, False, False, False])
#: the points a toe contact puts on the ground: the forefoot (ball and toe tips).
TOE_PART = ~HEEL_PART


@dataclass(frozen=True, eq=False)
class SoleModel:
    """The sole points of both feet, fixed in joint frames: point ``k`` of foot ``s`` (0 left, 1 right) is
    ``offset[s, k]`` in the frame of joint ``joint[s, k]``.

    Attributes
    ----------
    joint : numpy.ndarray, shape (2, K)
        The joint each point is fixed to (``K = 8``, :data:`SOLE_POINTS` order).
    offset : numpy.ndarray, shape (2, K, 3)
        The points in their joints' frames, file units.
    tip_from_end_site : numpy.ndarray, shape (2,)
        Bool, per foot: the toe tip is the rig's End Site (else the proportions).
    """

    joint: np.ndarray
    offset: np.ndarray
    tip_from_end_site: np.ndarray

    def points(self, pose: WorldPose) -> np.ndarray:
        """World positions of the sole points.

        Parameters
        ----------
        pose : WorldPose
            World transforms, rotations ``(..., J, 4)`` and positions ``(..., J, 3)``.

        Returns
        -------
        numpy.ndarray, shape (..., 2, K, 3)
            File units.
        """
        rotations = pose.rotations[..., self.joint, :]
        return pose.positions[..., self.joint, :] + quat_rotate(rotations, self.offset)

    def active(self, contacts: Contacts) -> np.ndarray:
        """Which sole points bear weight.

        Parameters
        ----------
        contacts : Contacts
            Heel and toe contacts of ``F`` frames (the heel pad and the forefoot).

        Returns
        -------
        numpy.ndarray, shape (F, 2, K)
            Bool: a heel contact activates the heel pad, a toe contact the forefoot.
        """
        array = contacts.array
        heel, toe = array[:, 0::2], array[:, 1::2]
        return (heel[..., None] & HEEL_PART) | (toe[..., None] & TOE_PART)


def fit_soles(skeleton: Skeleton, body: BodyMap, scene: Scene, pose: WorldPose,
              settings: SoleSettings = SoleSettings()) -> SoleModel:
    """The sole model of a rig, fitted on the frames of a motion (module docstring, *Fitting*).

    Parameters
    ----------
    skeleton : Skeleton
        The hierarchy.
    body : BodyMap
        Its legs (ankle ``end`` and toe ``tip`` points).
    scene : Scene
        Up axis and body height.
    pose : WorldPose
        World transforms of the frames fitted on, ``points (F, J + E, 3)``.
    settings : SoleSettings
        The proportions.

    Returns
    -------
    SoleModel

    Raises
    ------
    ValueError
        For a foot without a point ahead of its ankle to orient the sole by.
    """
    feet = [_fit_foot(skeleton, leg, side, scene, pose, settings) for side, leg in enumerate(body.legs)]
    joints, offsets, sites = zip(*feet)
    return SoleModel(np.array(joints, dtype=np.intp), np.array(offsets), np.array(sites))


def _fit_foot(skeleton: Skeleton, leg: Limb, side: int, scene: Scene, pose: WorldPose,
              settings: SoleSettings) -> tuple[list[int], np.ndarray, bool]:
    """One foot's owning joints ``(K,)``, local offsets ``(K, 3)`` and whether its tip is the End Site."""
    points, height = pose.points, scene.height
    toe = leg.tip if leg.tip is not None and leg.tip < skeleton.num_joints else None
    tip = _toe_tip(skeleton, leg, points)
    front = toe if toe is not None else tip
    if front is None:
        raise ValueError(f"the {FEET[side]} foot has no toe point ahead of its ankle to orient its sole by")
    frames = _flat_frames(scene, points, [leg.end, front], settings.flat_clearance)
    ankle = points[frames, leg.end]
    forward = scene.horizontal(points[frames, front] - ankle)
    norm = np.linalg.norm(forward, axis=-1, keepdims=True)
    if np.median(norm) < 1e-6 * height:
        raise ValueError(f"the {FEET[side]} foot's toe lies above its ankle: no direction to orient its sole by")
    forward = forward / np.maximum(norm, 1e-12 * height)
    outward = np.cross(scene.up, forward) * (1.0 if side == 0 else -1.0)
    lowest = [leg.end] + [p for p in (toe, tip) if p is not None]
    sole = scene.height_of(points[frames][:, lowest]).min(axis=1)
    length = settings.foot_length * height
    ball = (np.median(np.sum((points[frames, toe] - ankle) * forward, axis=-1)) if toe is not None
            else (settings.ball - settings.heel_back) * length)
    ahead = max((1.0 - settings.heel_back) * length, ball + settings.min_toe * height)
    use_site = tip is not None and _is_tip(np.sum((points[frames, tip] - ankle) * forward, axis=-1),
                                           scene.height_of(points[frames, tip]) - sole, height, ahead, ball, settings)
    owner = leg.end if toe is None else toe
    tip_base, tip_joint = ((points[frames, tip], _owner(skeleton, tip)) if use_site
                           else (ankle + ahead * forward, owner))
    ball_base = points[frames, toe] if toe is not None else ankle + ball * forward
    bases = ((ankle - settings.heel_back * length * forward, leg.end, settings.heel_width),
             (ankle, leg.end, settings.heel_width), (ball_base, owner, 1.0), (tip_base, tip_joint, settings.tip_width))
    joints, offsets = [], []
    for base, joint, width in bases:
        for sign in (1.0, -1.0):
            world = base + (sign * 0.5 * width * settings.width * height) * outward
            world = world + (sole - scene.height_of(world))[:, None] * scene.up
            local = quat_rotate(quat_conj(pose.rotations[frames, joint]), world - pose.positions[frames, joint])
            joints.append(int(joint))
            offsets.append(np.median(local, axis=0))
    return joints, np.array(offsets), bool(use_site)


def _is_tip(ahead_of_ankle: np.ndarray, above_sole: np.ndarray, height: float, ahead: float, ball: float,
            settings: SoleSettings) -> bool:
    """Whether a toe point lies where a toe tip can, from its distances ahead of the ankle and above the sole on
    the flat frames ``(n,)`` (file units): ``tip_range`` of the proportional distance ``ahead``, ``min_toe`` past
    the ``ball``, at most ``tip_height`` above the sole (``height``: the body height)."""
    distance, above = float(np.median(ahead_of_ankle)), float(np.median(above_sole))
    low, high = settings.tip_range
    return (low * ahead <= distance <= high * ahead and above <= settings.tip_height * height
            and distance >= ball + settings.min_toe * height)


def _flat_frames(scene: Scene, points: np.ndarray, foot: list[int], clearance: float) -> np.ndarray:
    """Frames ``(n,)`` where the foot's points ``foot`` all lie within ``clearance`` body heights of their resting
    heights (5th percentiles over the frames of ``points (F, P, 3)``); every frame when there is none."""
    heights = scene.height_of(points[:, foot])
    flat = np.all(heights - np.percentile(heights, 5, axis=0) < clearance * scene.height, axis=1)
    return np.flatnonzero(flat) if flat.any() else np.arange(len(points))


def _owner(skeleton: Skeleton, point: int) -> int:
    """The joint a point is fixed to: itself, or an End Site's parent."""
    joints = skeleton.num_joints
    return point if point < joints else int(skeleton.end_site_parents[point - joints])


def _toe_tip(skeleton: Skeleton, leg: Limb, points: np.ndarray) -> int | None:
    """The candidate toe tip of a leg: of the joints below its toe and their End Sites, the one farthest from the
    ankle (median over the frames of ``points (F, P, 3)``); the toe point itself where nothing lies below it."""
    if leg.tip is None or leg.tip >= skeleton.num_joints:
        return leg.tip
    below = skeleton.descendants(leg.tip)
    joints = [int(j) for j in np.flatnonzero(below) if j != leg.tip]
    sites = [skeleton.num_joints + int(e) for e in np.flatnonzero(below[skeleton.end_site_parents])]
    candidates = joints + sites
    if not candidates:
        return leg.tip
    reach = np.median(np.linalg.norm(points[:, candidates] - points[:, [leg.end]], axis=-1), axis=0)
    return candidates[int(np.argmax(reach))]

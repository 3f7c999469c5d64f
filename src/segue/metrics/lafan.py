"""LaFAN1's transition benchmark protocol (Harvey et al. 2020), for clips of any skeleton.

The protocol as LaFAN1's public benchmark code defines it (``ubisoft-laforge-animation-dataset``,
``lafan1/extract.py``, ``benchmarks.py``), restated here and implemented independently:

* **Windows.** Clips at 30 fps are cut into windows of 65 frames every 40 frames (a window starting at ``i``
  is taken while ``i + 65 < F``). Each window is *centred*: the mean over the window of the root's ground
  position is subtracted; then *turned* about the up axis (through that centre) so that the last context
  frame (frame 9: 10 context frames) faces +X (the first ground axis when X is up). The facing is the root's
  forward direction on the ground (:class:`segue.synthesis.placement.Facing`; the "root" is the pelvis, which carries the
  motion on every rig; LaFAN1's code takes the root's local Y axis, within 3° of the same direction on its rig).
* **Task.** For a transition length ``n`` in 5, 15, 30, 45, the first ``10 + n + 1`` frames of a window are
  used: 10 context frames, ``n`` frames to generate, and the target frame right after the gap.
* **L2Q**: for each generated frame, the L2 norm of the difference of the global quaternions of all joints
  (``(J, 4)`` flattened), averaged over frames and windows. Global quaternions come from forward kinematics of
  local quaternions made continuous over time (LaFAN1 removes sign flips at load; generated frames follow
  their context, so both lie in the same hemisphere).
* **L2P**: global joint positions ``(J·3,)`` normalised per dimension by the mean and standard deviation over
  all frames of all windows of the data set (LaFAN1 takes them over its training windows; segue has no
  training set, so the evaluated windows stand in), then the L2 norm of the difference per frame, averaged.
* **NPSS** (Gopalakrishnan et al. 2019) on global quaternions ``(W, n, J·4)``: for each window and dimension,
  the power spectrum along time (squares of the real parts of the FFT, as LaFAN1 computes it) normalised to
  sum 1, the L1 distance of the cumulative spectra of truth and prediction, averaged over windows and
  dimensions weighted by the truth's total power.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..kinematics.forward import forward_kinematics
from ..model.motion import Motion, resample
from ..model.rotation import quat_unroll
from ..model.skeleton import Skeleton
from ..synthesis.checks import joint_order
from ..synthesis.placement import SAME_RATE, Facing, turn_on_ground

#: the protocol's frame rate, frames per second.
FPS = 30.0
#: frames of a window, and frames between the starts of consecutive windows.
WINDOW = 65
STRIDE = 40
#: context frames before a gap.
CONTEXT = 10
#: the transition lengths evaluated, frames.
LENGTHS = (5, 15, 30, 45)


@dataclass(frozen=True)
class Windows:
    """Benchmark windows of one skeleton, centred and turned.

    Attributes
    ----------
    skeleton : Skeleton
        The skeleton of every window.
    rotations : np.ndarray, shape (W, T, J, 4)
        Local rotations, unit quaternions ``(w, x, y, z)``.
    translations : np.ndarray, shape (W, T, J, 3)
        Local translations, file units.
    fps : float
        Frame rate (30 for the protocol).
    origins : tuple of (str, int)
        ``(clip name, first frame at 30 fps)`` of each window.
    """

    skeleton: Skeleton
    rotations: np.ndarray
    translations: np.ndarray
    fps: float
    origins: tuple[tuple[str, int], ...] = field(default=())

    def __len__(self) -> int:
        return self.rotations.shape[0]

    def motion(self, index: int, frames: slice = slice(None)) -> Motion:
        """Window ``index`` (optionally a slice ``frames`` of its ``T`` frames) as a :class:`Motion`."""
        return Motion(self.skeleton, self.rotations[index, frames], self.translations[index, frames], self.fps)


def at_protocol_rate(motion: Motion) -> Motion:
    """``motion`` resampled to :data:`FPS` (returned unchanged when its rate is 30 up to the precision of BVH
    frame times)."""
    if abs(motion.fps - FPS) <= SAME_RATE * FPS:
        return motion
    return resample(motion, FPS)


def make_windows(
    motion: Motion,
    facing: Facing,
    name: str = "",
    *,
    window: int = WINDOW,
    stride: int = STRIDE,
    context: int = CONTEXT,
    pad: int = 0,
) -> Windows:
    """The protocol's windows of a motion, centred on the ground and turned (see the module docstring).

    Parameters
    ----------
    motion : Motion
        The clip, already at the protocol's rate (:func:`at_protocol_rate`).
    facing : Facing
        How the skeleton's facing is found, and its scene (up axis, ground axes).
    name : str
        The clip's name in :attr:`Windows.origins`.
    window, stride, context : int
        Frames of a window, frames between window starts, context frames before the gap (the last one
        faces +X).
    pad : int
        Frames of the clip around each window kept with it, before and after, centred and turned with it (the
        window's own centre and facing); where the clip has none, its first or last frame repeated. A measure
        whose filter reads frames beyond a window's ends reads the clip's own there.

    Returns
    -------
    Windows
        ``W`` windows of ``window + 2 pad`` frames (the protocol's window from frame ``pad``), starting at
        ``0, stride, …`` while ``start + window < F``.
    """
    scene = facing.scene
    skeleton = motion.skeleton
    starts = list(range(0, motion.num_frames - window, stride))
    roots = np.asarray(skeleton.roots)
    g0, g1 = scene.ground_axes
    target = np.zeros(3)
    target[0 if 0 in (g0, g1) else g0] = 1.0
    target_heading = np.arctan2(target[g1], target[g0])
    rotations, translations = [], []
    for start in starts:
        rot = motion.rotations[start : start + window]
        trans = motion.translations[start : start + window]
        centre = scene.horizontal(facing.world(skeleton, rot, trans)[1].mean(axis=0))
        heading = facing.headings(skeleton, rot[context - 1 : context], trans[context - 1 : context])[0]
        if pad:
            around = np.clip(np.arange(start - pad, start + window + pad), 0, motion.num_frames - 1)
            rot, trans = motion.rotations[around], motion.translations[around]
        rot, trans = turn_on_ground(rot, trans, roots, target_heading - heading, centre, np.zeros(3), scene)
        rotations.append(rot)
        translations.append(trans)
    joints = skeleton.num_joints
    return Windows(
        skeleton,
        np.array(rotations).reshape(-1, window + 2 * pad, joints, 4),
        np.array(translations).reshape(-1, window + 2 * pad, joints, 3),
        motion.fps,
        tuple((name, s) for s in starts),
    )


def join_windows(parts: Sequence[Windows]) -> Windows:
    """Windows of several clips of one skeleton in one batch, on the first one's skeleton.

    Clips may list the same tree's joints in another order (GAMES-105's walk60 lists the arms before the right
    leg): their joints are reordered to the first clip's order (:func:`segue.synthesis.checks.joint_order`: by
    name, or by place where a few are named differently). Windows carry every joint's local translation, so no
    offset is replaced.

    Raises
    ------
    ValueError
        When no clip gave a window (every clip is shorter than the protocol's window), or when a clip's joints
        are not the first one's, naming the clip and the joint.
    """
    parts = [p for p in parts if len(p)]
    if not parts:
        raise ValueError("no windows: every clip is shorter than the protocol's window")
    skeleton = parts[0].skeleton
    orders = []
    for part in parts:
        try:
            orders.append(joint_order(skeleton, part.skeleton))
        except ValueError as error:
            raise ValueError(f"{part.origins[0][0] if part.origins else 'a clip'}: {error}") from None
    return Windows(
        skeleton,
        np.concatenate([p.rotations[:, :, order] for p, order in zip(parts, orders)]),
        np.concatenate([p.translations[:, :, order] for p, order in zip(parts, orders)]),
        parts[0].fps,
        tuple(o for p in parts for o in p.origins),
    )


def global_transforms(skeleton: Skeleton, rotations: np.ndarray, translations: np.ndarray):
    """Global quaternions and positions of windows, from local quaternions made continuous along time.

    Parameters
    ----------
    skeleton : Skeleton
        The windows' skeleton.
    rotations : np.ndarray, shape (..., T, J, 4)
        Local rotations (signs are unrolled along the time axis, -3).
    translations : np.ndarray, shape (..., T, J, 3)
        Local translations, file units.

    Returns
    -------
    rotations : np.ndarray, shape (..., T, J, 4)
        World rotations, unit quaternions.
    positions : np.ndarray, shape (..., T, J, 3)
        World positions, file units.
    """
    rotations = quat_unroll(rotations, axis=rotations.ndim - 3)
    return forward_kinematics(skeleton, rotations, translations)


def position_stats(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean and standard deviation of global positions, L2P's normalisation.

    Parameters
    ----------
    positions : np.ndarray, shape (W, T, J, 3)
        Global positions of every frame of every window, file units.

    Returns
    -------
    mean, std : np.ndarray, shape (J·3,)
        Over all frames of all windows; a dimension that never varies gets the smallest positive standard
        deviation of the others (so it cannot divide by zero).
    """
    flat = positions.reshape(-1, positions.shape[-2] * 3)
    mean = flat.mean(axis=0)
    std = flat.std(axis=0)
    positive = std[std > 0]
    std = np.where(std > 0, std, positive.min() if len(positive) else 1.0)
    return mean, std


def l2q(predicted: np.ndarray, truth: np.ndarray) -> float:
    """L2Q: the mean over windows and frames of the L2 norm of the global quaternion difference.

    Parameters
    ----------
    predicted, truth : np.ndarray, shape (W, n, J, 4)
        Global quaternions of the generated frames and of the captured ones.
    """
    return float(np.mean(np.sqrt(np.sum((predicted - truth) ** 2, axis=(-2, -1)))))


def l2p(predicted: np.ndarray, truth: np.ndarray, mean: np.ndarray, std: np.ndarray) -> float:
    """L2P: the mean over windows and frames of the L2 norm of the normalised global position difference.

    Parameters
    ----------
    predicted, truth : np.ndarray, shape (W, n, J, 3)
        Global positions of the generated frames and of the captured ones, file units.
    mean, std : np.ndarray, shape (J·3,)
        The normalisation, from :func:`position_stats`.
    """
    shape = predicted.shape[:-2] + (-1,)
    a = (predicted.reshape(shape) - mean) / std
    b = (truth.reshape(shape) - mean) / std
    return float(np.mean(np.sqrt(np.sum((a - b) ** 2, axis=-1))))


def npss(truth: np.ndarray, predicted: np.ndarray) -> float:
    """NPSS: the normalised power spectrum similarity of the captured and the generated sequences.

    Parameters
    ----------
    truth, predicted : np.ndarray, shape (W, n, D) or (W, n, J, 4)
        Per window, ``n`` frames of ``D`` dimensions (global quaternions are flattened to ``J·4``).
    """
    truth = truth.reshape(truth.shape[0], truth.shape[1], -1)
    predicted = predicted.reshape(truth.shape)
    truth_power = np.real(np.fft.fft(truth, axis=1)) ** 2
    predicted_power = np.real(np.fft.fft(predicted, axis=1)) ** 2
    truth_total = truth_power.sum(axis=1)
    predicted_total = predicted_power.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        truth_cdf = np.cumsum(truth_power / truth_total[:, None, :], axis=1)
        predicted_cdf = np.cumsum(predicted_power / predicted_total[:, None, :], axis=1)
    distance = np.nan_to_num(np.abs(predicted_cdf - truth_cdf).sum(axis=1))
    return float(np.average(distance, weights=truth_total))

"""The known frames at a seam and the kernels that fill a gap between two seams (module docstring of
:mod:`segue.synthesis.transition`: the methods)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..feet.planting import offset_decay, smootherstep
from ..model.motion import Motion
from ..model.rotation import quat_conj, quat_from_rotvec, quat_mul, quat_normalize, quat_slerp, quat_to_rotvec
from .checks import check_method
from .placement import Momentum
from .settings import BlendSettings


class Frames(NamedTuple):
    """Consecutive frames of one skeleton: what a kernel makes or reads, without a frame rate. A named pair:
    ``rotations, translations = frames`` unpacks it.

    Attributes
    ----------
    rotations : ndarray, shape (..., N, J, 4)
        Local joint rotations, unit quaternions ``(w, x, y, z)``.
    translations : ndarray, shape (..., N, J, 3)
        Local joint translations, file units.
    """

    rotations: np.ndarray
    translations: np.ndarray

    @property
    def num_frames(self) -> int:
        """Number of frames ``N``."""
        return self.rotations.shape[-3]

    def take(self, frames: slice) -> Frames:
        """The frames ``frames`` (a slice over the frame axis)."""
        return Frames(self.rotations[..., frames, :, :], self.translations[..., frames, :, :])

    def reversed(self) -> Frames:
        """The same frames in reverse time order."""
        return self.take(slice(None, None, -1))


@dataclass(frozen=True)
class Side:
    """Known frames on one side of a gap, ordered away from the seam (the seam frame first).

    Attributes
    ----------
    rotations : ndarray, shape (k, J, 4)
        Local rotations, the seam's first.
    translations : ndarray, shape (k, J, 3)
        Local translations, file units.
    direction : int
        -1 before the gap (going away from the seam goes back in time), +1 after it.
    """

    rotations: np.ndarray
    translations: np.ndarray
    direction: int

    @classmethod
    def before(cls, rotations: np.ndarray, translations: np.ndarray) -> Side:
        """The side before a gap from frames ``(k, J, ·)`` in time order ending at the seam."""
        return cls(rotations[::-1], translations[::-1], -1)

    @classmethod
    def after(cls, rotations: np.ndarray, translations: np.ndarray) -> Side:
        """The side after a gap from frames ``(k, J, ·)`` in time order starting at the seam."""
        return cls(rotations, translations, 1)

    @classmethod
    def ending_at(cls, frames: Frames, seam: int, count: int, first: int = 0) -> Side:
        """The side before a gap: its seam and the frames before it.

        Parameters
        ----------
        frames : Frames or Motion
            Local rotations ``(F, J, 4)`` and translations ``(F, J, 3)``.
        seam : int
            The frame that is seam ``A``.
        count : int
            Frames at most, the seam's included (:attr:`segue.synthesis.settings.BlendSettings.seam_frames`).
        first : int
            No frame before this one is taken (the previous gap's end).
        """
        lo = max(first, seam - count + 1)
        return cls.before(frames.rotations[lo : seam + 1], frames.translations[lo : seam + 1])

    @classmethod
    def starting_at(cls, frames: Frames, seam: int, count: int, last: int | None = None) -> Side:
        """The side after a gap: its seam and the frames after it.

        Parameters
        ----------
        frames : Frames or Motion
            Local rotations ``(F, J, 4)`` and translations ``(F, J, 3)``.
        seam : int
            The frame that is seam ``B``.
        count : int
            Frames at most, the seam's included.
        last : int, optional
            No frame after this one is taken (the next gap's start; default: the last frame).
        """
        stop = seam + count if last is None else min(last, seam + count - 1) + 1
        return cls.after(frames.rotations[seam:stop], frames.translations[seam:stop])

    @property
    def rotation(self) -> np.ndarray:
        """Local rotations ``(J, 4)`` at the seam."""
        return self.rotations[0]

    @property
    def translation(self) -> np.ndarray:
        """Local translations ``(J, 3)`` at the seam."""
        return self.translations[0]

    def velocities(self, fps: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The seam's velocities, forward in time, from its frames (second-order one-sided differences, first
        order with two frames).

        Parameters
        ----------
        fps : float
            Frame rate (frames per second).

        Returns
        -------
        tuple of ndarray or None
            Body-frame angular velocities ``(J, 3)`` (rad/s) and translation velocities ``(J, 3)`` (file
            units/s); None with a single frame.
        """
        count = len(self.rotations)
        if count < 2:
            return None
        steps = quat_to_rotvec(quat_mul(quat_conj(self.rotations[:-1]), self.rotations[1:]))
        moves = np.diff(self.translations, axis=0)
        if count >= 3:  # second-order one-sided difference: (3 d1 - d2) / 2
            omega, velocity = 1.5 * steps[0] - 0.5 * steps[1], 1.5 * moves[0] - 0.5 * moves[1]
        else:
            omega, velocity = steps[0], moves[0]
        scale = self.direction * fps
        return omega * scale, velocity * scale

    def extrapolate(self, count: int, fps: float, halflife: float, momentum: Momentum) -> Frames:
        """Frames going from the seam into the gap (nearest first): the seam pose moved on with the seam velocity
        decaying with ``halflife``, except that the joints of ``momentum`` keep the horizontal part of their
        translation velocity (dead blending).

        Parameters
        ----------
        count : int
            Frames to make.
        fps : float
            Frame rate.
        halflife : float
            Half-life of the velocity (seconds).
        momentum : Momentum
            The joints that carry the body (their ground velocity is kept).

        Returns
        -------
        Frames
            ``count`` frames ``(count, J, ·)``.
        """
        joints = self.rotations.shape[1]
        velocities = self.velocities(fps)
        if velocities is None:
            return Frames(np.broadcast_to(self.rotation, (count, joints, 4)).copy(),
                          np.broadcast_to(self.translation, (count, joints, 3)).copy())
        omega, velocity = (-self.direction * v for v in velocities)  # into the gap
        times = np.arange(1, count + 1)[:, None, None] / fps
        tau = halflife / np.log(2.0)
        travel = tau * (1.0 - np.exp(-times / tau))
        rotations = quat_mul(self.rotation, quat_from_rotvec(travel * omega))
        moved = travel * velocity
        kept, up = momentum.joints, momentum.up_in_parents(self.rotation, self.translation)
        vertical = np.sum(velocity[kept] * up, axis=-1, keepdims=True) * up
        moved[:, kept] = travel * vertical + times * (velocity[kept] - vertical)
        return Frames(rotations, self.translation + moved)


def known_frames(motion: Motion, gaps: Sequence[tuple[int, int]]) -> Motion:
    """The frames of ``motion`` outside its ``gaps`` ``(A, B)`` (the seams included): all that in-betweening
    may read, and what its scene is inferred from."""
    outside = np.ones(motion.num_frames, dtype=bool)
    for start, end in gaps:
        outside[start + 1 : end] = False
    return motion[np.flatnonzero(outside)]


def _tangents(before: Side, after: Side, fps: float, duration: float, natural: bool):
    """Interpolation chords and seam tangent offsets in normalised time, for rotations and translations.

    Returns ``(chord_rot, chord_trans, (m0_rot, m0_trans), (m1_rot, m1_trans))``: chords ``(J, 3)``
    (``log(q_A⁻¹ q_B)`` and ``p_B - p_A``) and the seam velocities minus the chord's, times the gap's
    duration. A side with one frame has no velocity of its own: with ``natural`` it takes the natural end of
    the cubic (zero acceleration, ``-m_other / 2``), else no offset (the chord's velocity).
    """
    chord_rot = quat_to_rotvec(quat_mul(quat_conj(before.rotation), after.rotation))
    chord_trans = after.translation - before.translation
    zero = (np.zeros_like(chord_rot), np.zeros_like(chord_trans))
    start = before.velocities(fps)
    end = after.velocities(fps)
    m0 = zero if start is None else (start[0] * duration - chord_rot, start[1] * duration - chord_trans)
    m1 = zero if end is None else (end[0] * duration - chord_rot, end[1] * duration - chord_trans)
    if natural and start is None:
        m0 = (-0.5 * m1[0], -0.5 * m1[1])
    elif natural and end is None:
        m1 = (-0.5 * m0[0], -0.5 * m0[1])
    return chord_rot, chord_trans, m0, m1


def _with_offsets(before: Side, chord_rot, chord_trans, s, offset_rot, offset_trans):
    """``slerp(q_A, q_B, s) · exp(offset_rot)`` and ``lerp(p_A, p_B, s) + offset_trans`` over ``(N, J, ·)``."""
    s = s[:, None, None]
    # The offset multiplies on the right of the slerp (not inside its exponential), so that where it is
    # zero it adds its rate to the slerp's body angular velocity at both seams.
    rotations = quat_mul(quat_mul(before.rotation, quat_from_rotvec(s * chord_rot)), quat_from_rotvec(offset_rot))
    translations = before.translation + s * chord_trans + offset_trans
    return quat_normalize(rotations), translations


def fill_gap(
    before: Side,
    after: Side,
    count: int,
    fps: float,
    method: str,
    momentum: Momentum | None = None,
    *,
    settings: BlendSettings = BlendSettings(),
    lead_out: Frames | None = None,
    lead_in: Frames | None = None,
) -> Frames:
    """The frames strictly between two seams, by one of the methods (module docstring of
    :mod:`segue.synthesis.transition`).

    Parameters
    ----------
    before, after : Side
        The known frames on each side of the gap.
    count : int
        New frames to make (>= 1).
    fps : float
        Frame rate.
    method : str
        One of :data:`segue.synthesis.checks.METHODS` but ``match`` (``interp``, ``hermite``, ``crossfade``,
        ``inertialize``).
    momentum : Momentum, optional
        The joints whose horizontal translation keeps its velocity in ``crossfade``'s extrapolations (needed
        by that method only).
    settings : BlendSettings
        ``blend_time`` (``inertialize``), ``halflife`` and ``seam_frames`` (``crossfade``'s extrapolations).
    lead_out, lead_in : Frames, optional
        Real source frames that ``crossfade`` uses where they exist (up to ``count`` each): ``lead_out``
        continues ``before`` into the gap (nearest first), ``lead_in`` leads into ``after`` (in time order,
        ending just before the seam).

    Returns
    -------
    Frames
        ``count`` frames ``(count, J, ·)``.
    """
    check_method(method)
    duration = (count + 1) / fps
    s = np.arange(1, count + 1) / (count + 1)
    if method == "interp":
        rotations = quat_slerp(before.rotation, after.rotation, s[:, None])
        translations = before.translation + s[:, None, None] * (after.translation - before.translation)
        return Frames(rotations, translations)
    if method == "crossfade":
        if momentum is None:
            raise ValueError("crossfade needs the joints that carry the body (momentum)")
        out = _track(before, lead_out, count, fps, settings, momentum)
        into = _track(after, None if lead_in is None else lead_in.reversed(), count, fps, settings, momentum).reversed()
        w = smootherstep(s)
        rotations = quat_slerp(out.rotations, into.rotations, np.broadcast_to(w[:, None], out.rotations.shape[:2]))
        translations = (1.0 - w)[:, None, None] * out.translations + w[:, None, None] * into.translations
        return Frames(rotations, translations)
    chord_rot, chord_trans, m0, m1 = _tangents(before, after, fps, duration, natural=method == "hermite")
    if method == "hermite":
        h10 = (s * (1.0 - s) ** 2)[:, None, None]
        h11 = (-(s**2) * (1.0 - s))[:, None, None]
        offsets = [h10 * a + h11 * b for a, b in zip(m0, m1)]
    else:  # inertialize
        reach = min(1.0, settings.blend_time / duration)
        rise = (reach * offset_decay(s / reach))[:, None, None]
        fall = (reach * offset_decay((1.0 - s) / reach))[:, None, None]
        offsets = [rise * a - fall * b for a, b in zip(m0, m1)]
    return Frames(*_with_offsets(before, chord_rot, chord_trans, s, *offsets))


def _track(side: Side, real: Frames | None, count: int, fps: float, settings: BlendSettings,
           momentum: Momentum) -> Frames:
    """``count`` frames going from ``side``'s seam into the gap (nearest first): the ``real`` source frames
    (same order) where given, then the extrapolation of the last of them (or of the seam itself)."""
    if real is None or not real.num_frames:
        return side.extrapolate(count, fps, settings.halflife, momentum)
    real_rot, real_trans = np.asarray(real.rotations)[:count], np.asarray(real.translations)[:count]
    missing = count - len(real_rot)
    if missing <= 0:
        return Frames(real_rot, real_trans)
    # Seen from the last real frame, the real frames and the side lie away from the gap.
    last = Side(
        np.concatenate((real_rot[::-1], side.rotations))[: settings.seam_frames],
        np.concatenate((real_trans[::-1], side.translations))[: settings.seam_frames],
        side.direction,
    )
    extrapolated = last.extrapolate(missing, fps, settings.halflife, momentum)
    return Frames(np.concatenate((real_rot, extrapolated.rotations)),
                  np.concatenate((real_trans, extrapolated.translations)))

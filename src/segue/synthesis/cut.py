"""Choosing where a transition leaves the first clip and joins the second (module docstring of
:mod:`segue.synthesis.transition`, *Choosing the cut*)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..character.character import Character
from ..character.scene import Scene
from ..kinematics.forward import world_positions
from ..model.motion import Motion
from .placement import Facing, find_facing
from .settings import CutSettings


@dataclass(frozen=True)
class Cut:
    """Where a transition leaves clip ``a`` and joins clip ``b``.

    Attributes
    ----------
    from_frame : int
        Last frame of ``a`` kept (a frame of ``a``).
    to_frame : int
        First frame of ``b`` kept (a frame of ``b`` as given, at ``b``'s own frame rate).
    length : int
        Number of new frames between them (at ``a``'s frame rate).
    cost : float or None
        Pose distance between frame ``from_frame`` of ``a`` and the frame of ``b`` ``length + 1`` frames before
        ``to_frame``: root mean square distance of the joints over the compared window after the best
        alignment on the ground, in body heights; None where the cut was given.
    reason : str
        One line saying what was chosen and why.
    """

    from_frame: int
    to_frame: int
    length: int
    cost: float | None
    reason: str


def _window_offsets(fps: float, settings: CutSettings) -> np.ndarray:
    """Frame offsets ``(W,)`` of the pose window around a frame: :attr:`CutSettings.window_samples` over
    :attr:`CutSettings.window_s` on either side."""
    half = max(1, round(settings.window_s * fps))
    return np.unique(np.round(np.linspace(-half, half, settings.window_samples)).astype(int))


def _clouds(positions: np.ndarray, offsets: np.ndarray, scene: Scene):
    """Per frame: the joint point cloud over the window ``frame + offsets`` (clipped to the clip), split into
    centred ground coordinates ``(F, P, 2)``, their squared norm ``(F,)`` and heights ``(F, P)``."""
    frames = np.clip(np.arange(len(positions))[:, None] + offsets, 0, len(positions) - 1)
    cloud = positions[frames].reshape(len(positions), -1, 3)
    ground = scene.ground(cloud)
    ground = ground - ground.mean(axis=1, keepdims=True)
    return ground, np.sum(ground**2, axis=(1, 2)), scene.height_of(cloud)


def _pair_costs(a, b, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """Squared point-cloud distances of the frame pairs ``(rows[n], columns[n])`` after the best rotation about
    the up axis and shift on the ground (Kovar, Gleicher, Pighin 2002): with centred ground clouds the best
    rotation leaves ``|a|² + |b|² - 2 |(Σ a·b, Σ a × b)|``; heights do not move."""
    ga, na, ha = (x[rows] for x in a)
    gb, nb, hb = (x[columns] for x in b)
    dot = np.einsum("npk,npk->n", ga, gb)
    cross = np.einsum("np,np->n", ga[..., 1], gb[..., 0]) - np.einsum("np,np->n", ga[..., 0], gb[..., 1])
    return na + nb - 2.0 * np.hypot(dot, cross) + np.sum((ha - hb) ** 2, axis=1)


def _grid_costs(a, b, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """The same for every pair of ``rows × columns`` ``(R, C)``, by matrix products over the points."""
    ga, na, ha = (x[rows] for x in a)
    gb, nb, hb = (x[columns] for x in b)
    dot = ga[..., 0] @ gb[..., 0].T + ga[..., 1] @ gb[..., 1].T
    cross = ga[..., 1] @ gb[..., 0].T - ga[..., 0] @ gb[..., 1].T
    heights = np.sum(ha**2, axis=1)[:, None] + np.sum(hb**2, axis=1)[None] - 2.0 * ha @ hb.T
    return na[:, None] + nb[None] - 2.0 * np.hypot(dot, cross) + heights


def _ground_speeds(facing: Facing, motion: Motion) -> np.ndarray:
    """Ground speed of the body's root ``(F,)`` in body heights per second (central differences)."""
    position = facing.scene.ground(facing.world(motion.skeleton, motion.rotations, motion.translations)[1])
    if len(position) < 2:
        return np.zeros(len(position))
    return np.linalg.norm(np.gradient(position, axis=0), axis=-1) * motion.fps / facing.scene.height


def length_for(speed_from: np.ndarray, speed_to: np.ndarray, fps: float,
               settings: CutSettings = CutSettings()) -> np.ndarray:
    """Transition lengths for root ground speeds: the time to change speed at
    :attr:`CutSettings.comfortable_acceleration`, between its shortest and longest length.

    Parameters
    ----------
    speed_from, speed_to : ndarray, shape (N,)
        Root ground speeds (body heights / s) at the two ends.
    fps : float
        Frame rate of the transition.
    settings : CutSettings
        The acceleration and the bounds (seconds).

    Returns
    -------
    ndarray of int, shape (N,)
        New frames, at least 1.
    """
    seconds = np.clip(np.abs(speed_to - speed_from) / settings.comfortable_acceleration, settings.min_length_s,
                      settings.max_length_s)
    return np.maximum(1, np.round(seconds * fps)).astype(int)


@dataclass(frozen=True, eq=False)
class _Candidates:
    """What the cut search compares: both clips' window clouds (:func:`_clouds`) and root ground speeds
    ``(F,)``, and what the caller fixed (``to_frame`` of ``b``, ``length``; None where searched)."""

    clouds_a: tuple
    clouds_b: tuple
    speed_a: np.ndarray
    speed_b: np.ndarray
    fps: float
    to_frame: int | None
    length: int | None
    settings: CutSettings

    def lengths(self, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """The length of each pair (frames of ``a``, frames of ``b`` whose speed counts), given or chosen."""
        if self.length is not None:
            return np.full(len(rows), self.length)
        return length_for(self.speed_a[rows], self.speed_b[columns], self.fps, self.settings)

    def evaluate(self, rows: np.ndarray, columns: np.ndarray):
        """Valid candidates ``(i, k, length, squared cost)`` as flat arrays: ``rows × columns`` (frames of
        ``a`` and frames ``k`` of ``b``), or with ``to_frame`` given one ``k`` per row, set by the length."""
        if self.to_frame is not None:
            n = self.lengths(rows, np.full(len(rows), self.to_frame))
            k = self.to_frame - n - 1
            keep = k >= 0
            rows, k, n = rows[keep], k[keep], n[keep]
            return rows, k, n, _pair_costs(self.clouds_a, self.clouds_b, rows, k)
        i, k = (x.ravel() for x in np.meshgrid(rows, columns, indexing="ij"))
        n = self.lengths(i, k)
        cost = _grid_costs(self.clouds_a, self.clouds_b, rows, columns).ravel()
        keep = k + n + 1 <= len(self.speed_b) - 1
        return i[keep], k[keep], n[keep], cost[keep]


def find_cut(
    a: Motion,
    b: Motion,
    from_frame: int | None = None,
    to_frame: int | None = None,
    length: int | None = None,
    *,
    facing: Facing | None = None,
    settings: CutSettings = CutSettings(),
    character: Character | None = None,
) -> Cut:
    """Choose what is not given of ``from_frame``, ``to_frame`` and ``length`` by the smallest pose distance
    (module docstring of :mod:`segue.synthesis.transition`).

    Frame ``k = to_frame - length - 1`` of ``b`` is compared with ``from_frame`` of ``a``: the transition then
    replays ``b``'s progress from a pose like ``a``'s. Pairs are searched on a grid of
    :attr:`CutSettings.grid_s` seconds, then at every frame around the five best grid pairs.

    Parameters
    ----------
    a, b : Motion
        The clips, ``b`` at ``a``'s frame rate.
    from_frame, to_frame : int, optional
        Last frame of ``a`` kept and first frame of ``b`` kept; searched when None.
    length : int, optional
        New frames; from the root speeds when None (:func:`length_for`).
    facing : Facing, optional
        The body's facing and scene (default :func:`segue.synthesis.placement.find_facing` of ``a``).
    settings : CutSettings
        Window, grid and length rule.
    character : Character, optional
        ``a``'s character (the one ``facing`` was found with): each clip's window clouds and root speeds are then
        found once and kept with it (:meth:`segue.character.Character.clip_analysis`).

    Returns
    -------
    Cut
        The frames, the length, the pose distance (body heights) and the reason.
    """
    facing = find_facing(a) if facing is None else facing
    offsets = _window_offsets(a.fps, settings)

    def features(clip: Motion) -> tuple[tuple, np.ndarray]:
        return _clouds(world_positions(clip), offsets, facing.scene), _ground_speeds(facing, clip)

    if character is None:
        (clouds_a, speed_a), (clouds_b, speed_b) = features(a), features(b)
    else:
        key = ("cut features", facing.joint, *facing.axis, *offsets)
        (clouds_a, speed_a), (clouds_b, speed_b) = (character.clip_analysis(clip, key, lambda clip=clip: features(clip))
                                                    for clip in (a, b))
    search = _Candidates(clouds_a, clouds_b, speed_a, speed_b, a.fps, to_frame, length, settings)
    step = max(1, round(settings.grid_s * a.fps))
    rows = np.array([from_frame]) if from_frame is not None else np.arange(0, a.num_frames, step)
    i, k, _, cost = search.evaluate(rows, np.arange(0, b.num_frames, step))
    if not len(i):
        if to_frame is not None:
            raise ValueError(
                f"to_frame {to_frame} leaves too few frames of the second clip before it to compare poses: "
                "give from_frame and length as well"
            )
        needed = (length if length is not None else int(length_for(np.zeros(1), np.zeros(1), a.fps, settings)[0])) + 2
        raise ValueError(f"the second clip is too short for a transition: it needs at least {needed} frames")
    near_rows, near_columns = set(), set()
    for index in np.argsort(cost)[:5]:
        near_rows.update(range(max(0, i[index] - step + 1), min(a.num_frames, i[index] + step)))
        near_columns.update(range(max(0, k[index] - step + 1), min(b.num_frames, k[index] + step)))
    fine_rows = rows if from_frame is not None else np.array(sorted(near_rows))
    fine = search.evaluate(fine_rows, np.array(sorted(near_columns)))
    pick = int(np.argmin(fine[3]))
    chosen_i, chosen_k, chosen_n = (int(x[pick]) for x in fine[:3])
    points = search.clouds_a[2].shape[1]
    distance = float(np.sqrt(max(fine[3][pick], 0.0) / points) / facing.scene.height)
    searched = [name for name, value in (("from", from_frame), ("to", to_frame), ("length", length)) if value is None]
    reason = (
        f"searched {'/'.join(searched)} over {len(i) + len(fine[0])} frame pairs: frame {chosen_i} of the first clip "
        f"is closest to frame {chosen_k} of the second (pose distance {distance:.3f} body heights RMS over "
        f"{len(offsets)} frames x {points // len(offsets)} joints, aligned on the ground)"
    )
    if length is None:
        reason += (
            f"; length {chosen_n} frames ({chosen_n / a.fps:.2f} s) to change the root's ground speed from "
            f"{search.speed_a[chosen_i]:.2f} to {search.speed_b[chosen_k if to_frame is None else to_frame]:.2f} "
            f"body heights/s at {settings.comfortable_acceleration:g} body heights/s² (at least "
            f"{settings.min_length_s:g} s)"
        )
    return Cut(chosen_i, chosen_k + chosen_n + 1, chosen_n, distance, reason)

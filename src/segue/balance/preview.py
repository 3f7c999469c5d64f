"""Planning dynamic balance over a window of frames: a ZMP reference inside the support, and the COM path that
realises it on the cart-table model (Kajita et al. 2003), as one banded least-squares problem.

**ZMP reference** (:func:`zmp_reference`). Over a single support the reference rolls from the stance foot's heel
to its ball (heel only: the heel; toe only: the ball); over a double support it moves in a straight line from
where the last single support left it to where the next one takes it up (at an end of the motion, or between
two double supports with no single support, it is the mid-point of both soles' centres); on flight frames it is
undefined (NaN).

**COM path** (:func:`com_path`). The COM is moved horizontally by a displacement ``d`` (body heights) over the
frames of the window, zero at and beyond its held ends. By the cart-table model the ZMP moves by
``d − k d̈`` with ``k = c_h / g`` (the COM height over gravity, seconds²), so the ZMP of the displaced motion is
predicted as ``p + d − k d̈`` from the measured ``p``. The displacement minimises

``Σ w_t ‖p_t + d_t − k_t d̈_t − r_t‖² + λ Σ ‖d⃛_t‖² + μ Σ ‖d_t‖² + ρ Σ_flight ‖d̈_t‖²``

with ``r`` the reference, ``w_t`` the tracking weight (larger where the predicted ZMP is outside the support
polygon shrunk by a margin: an active set re-chosen a few times), the jerk ``d⃛`` over the frames that touch
the window (so ``d`` and ``ḋ`` meet zero at the seams), the closeness ``μ`` and, on flight frames, ``ρ``
keeping the COM's acceleration (a ballistic path stays ballistic; the caller says which frames are in flight).
Derivatives are finite differences, so the normal equations are banded (half-bandwidth 3); they are solved
densely by :func:`numpy.linalg.solve` (a window's frames make a small system, and NumPy's LAPACK spares the
in-betweening command the import of ``scipy.linalg``, which costs more than the command's work).
"""

from __future__ import annotations

import numpy as np

from ..model.intervals import intervals
from .settings import PreviewSettings


def zmp_reference(heels: np.ndarray, balls: np.ndarray, heel_on: np.ndarray, toe_on: np.ndarray) -> np.ndarray:
    """The planned ZMP of every frame (module docstring).

    Parameters
    ----------
    heels, balls : ndarray, shape (F, 2, 2)
        Per frame and foot (left, right), the ground-plane centre of the sole at the heel and at the ball.
    heel_on, toe_on : ndarray, shape (F, 2)
        Bool: the heel, the toe of each foot in contact.

    Returns
    -------
    ndarray, shape (F, 2)
        Ground-plane points, the units of ``heels``; NaN on frames with no contact.
    """
    frames = len(heels)
    heel_on, toe_on = np.asarray(heel_on, dtype=bool), np.asarray(toe_on, dtype=bool)
    on = heel_on | toe_on
    reference = np.full((frames, 2), np.nan)
    single = on[:, 0] != on[:, 1]
    for start, stop in intervals(single):
        for side in (0, 1):
            run = np.arange(start, stop)[on[start:stop, side]]
            for a, b in intervals(np.isin(np.arange(frames), run)):
                roll = np.linspace(0.0, 1.0, b - a)[:, None] if b - a > 1 else np.full((1, 1), 0.5)
                roll = np.where(heel_on[a:b, side, None] & ~toe_on[a:b, side, None], 0.0, roll)
                roll = np.where(toe_on[a:b, side, None] & ~heel_on[a:b, side, None], 1.0, roll)
                reference[a:b] = heels[a:b, side] + roll * (balls[a:b, side] - heels[a:b, side])
    middle = 0.25 * (heels[:, 0] + balls[:, 0] + heels[:, 1] + balls[:, 1])
    for start, stop in intervals(on[:, 0] & on[:, 1]):
        before = reference[start - 1] if start > 0 and single[start - 1] else middle[start]
        after = reference[stop] if stop < frames and single[stop] else middle[stop - 1]
        share = np.arange(1, stop - start + 1)[:, None] / (stop - start + 1)
        reference[start:stop] = before + share * (after - before)
    return reference


def difference_operator(count: int, order: int, fps: float) -> np.ndarray:
    """Central finite differences of ``order`` 2 or 3 over ``count`` unknowns padded with 3 zeros at both ends.

    Parameters
    ----------
    count : int
        Unknowns ``N`` (frames of the window strictly between its held ends).
    order : int
        2 (acceleration, one row per unknown) or 3 (jerk, one row per stencil touching an unknown).
    fps : float
        Frames per second.

    Returns
    -------
    ndarray, shape (N, N) for order 2, (N + 3, N) for order 3
        Per second to the ``order``.
    """
    if order == 2:
        stencil, rows, offset = np.array([1.0, -2.0, 1.0]), count, -1
    elif order == 3:
        stencil, rows, offset = np.array([-1.0, 3.0, -3.0, 1.0]), count + 3, -3
    else:
        raise ValueError(f"difference order {order}: expected 2 or 3")
    operator = np.zeros((rows, count))
    for row in range(rows):
        for k, value in enumerate(stencil):
            column = row + offset + k
            if 0 <= column < count:
                operator[row, column] = value
    return operator * fps**order


def com_path(
    zmp: np.ndarray,
    reference: np.ndarray,
    lever: np.ndarray,
    outside: np.ndarray,
    fps: float,
    settings: PreviewSettings = PreviewSettings(),
    taper: np.ndarray | None = None,
    airborne: np.ndarray | None = None,
) -> np.ndarray:
    """The COM displacement that moves the ZMP towards the reference (module docstring), for one active set.

    Parameters
    ----------
    zmp : ndarray, shape (N, 2)
        The measured ZMP of the frames strictly between the window's held ends, body heights.
    reference : ndarray, shape (N, 2)
        The planned ZMP (:func:`zmp_reference`), body heights; NaN on flight frames.
    lever : ndarray, shape (N,)
        ``k = c_h / g`` per frame, seconds².
    outside : ndarray, shape (N,)
        Bool: the frames whose ZMP is taken as outside the support (weighted
        :attr:`PreviewSettings.outside_weight`, the others :attr:`PreviewSettings.track_weight`).
    fps : float
        Frames per second.
    settings : PreviewSettings
        The weights.
    taper : ndarray, shape (N,), optional
        ``d = taper · u`` with ``u`` solved for, its jerk penalised as well (:func:`seam_taper`: ``d`` then meets
        the seams with zero velocity and acceleration); ``d = u`` when None.
    airborne : ndarray, shape (N,), optional
        Bool: the frames whose acceleration is kept (weighted :attr:`PreviewSettings.flight_weight`); the
        frames without a reference when None.

    Returns
    -------
    ndarray, shape (N, 2)
        The displacement ``d``, body heights (zero at and beyond the held ends).
    """
    count = len(zmp)
    flight = np.isnan(reference).any(axis=1)
    airborne = flight if airborne is None else np.asarray(airborne, dtype=bool)
    weight = np.where(outside, settings.outside_weight, settings.track_weight) * ~flight
    acceleration = difference_operator(count, 2, fps)
    jerk = difference_operator(count, 3, fps)
    # d = taper · u: every operator acts on u through the diagonal factor (the bands stay), and u's own jerk is
    # penalised too, so that u stays smooth where the taper is small and d meets the seams C2
    tapered = taper is not None
    taper = taper if tapered else np.ones(count)
    own_jerk = tapered * jerk.T @ jerk
    acceleration, jerk, scale = acceleration * taper, jerk * taper, np.diag(taper)
    model = scale - lever[:, None] * acceleration  # u ↦ d − k d̈
    normal = (model.T * weight) @ model + settings.jerk_weight * (jerk.T @ jerk + own_jerk)
    normal += settings.closeness * (scale**2 + tapered * 1e-6 * np.eye(count))
    normal += settings.flight_weight * (acceleration.T * airborne) @ acceleration
    error = np.where(flight[:, None], 0.0, reference - zmp)
    right = (model.T * weight) @ error
    return taper[:, None] * np.linalg.solve(normal, right)


def seam_taper(count: int, frames: int, hold: tuple[int, int] = (0, 0)) -> np.ndarray:
    """Zero over ``hold`` frames from each held end (its own count per end), then a quintic smoothstep ``10u³ − 15u⁴ + 6u⁵`` over
    ``frames`` frames, 1 between: a displacement multiplied by it joins the seams with zero value, velocity and
    acceleration (C2).

    Parameters
    ----------
    count : int
        Frames ``N`` strictly between the held ends.
    frames : int
        Frames of each ramp (at least 1; the ramps meet in the middle of a short window).
    hold : (int, int)
        Frames kept at zero next to the first and the last held end.

    Returns
    -------
    ndarray, shape (N,)
        In ``[0, 1]``.
    """
    steps = np.arange(1, count + 1)
    ramps = [(end - held) / max(frames, 1) for end, held in zip((steps, count + 1 - steps), hold)]
    u = np.clip(np.minimum(*ramps), 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def hip_drop(hips: np.ndarray, ankles: np.ndarray, shift: np.ndarray, supporting: np.ndarray,
             reach: np.ndarray | None = None) -> np.ndarray:
    """How far the hips must come down so that a horizontal ``shift`` keeps every support foot within the
    distance its hip had from it (the legs' reach in the source pose, which the limb IK met), or within
    ``reach`` where that is longer.

    Parameters
    ----------
    hips, ankles : ndarray, shape (N, 2, 3)
        Per frame and leg (left, right), the hip and the ankle: two ground coordinates then the height.
    shift : ndarray, shape (N, 2)
        The horizontal move of the body, the units of ``hips``.
    supporting : ndarray, shape (N, 2)
        Bool: the leg's foot supports (held where it is).
    reach : ndarray, shape (N, 2), optional
        How far each hip may be from its ankle, the units of ``hips`` (the leg's reach less a margin, which the
        limb IK meets to rounding); the source's own distance where that is longer. None: the source's distance.

    Returns
    -------
    ndarray, shape (N,)
        The drop ``δ >= 0`` of the hips per frame (the largest the supporting legs need), the units of ``hips``;
        where the shift alone takes the hip farther from a support ankle than its reach, the drop to the
        ankle's height (the caller then shortens the shift).
    """
    vector = hips - ankles
    own = np.linalg.norm(vector, axis=-1)
    reach = own if reach is None else np.maximum(own, reach)
    across = np.linalg.norm(vector[..., :2] + shift[:, None], axis=-1)
    rise = vector[..., 2]
    allowed = np.sqrt(np.maximum(reach**2 - across**2, 0.0))
    need = np.where(supporting, np.maximum(rise - allowed, 0.0), 0.0)
    return need.max(axis=1)


def smooth_envelope(
    values: np.ndarray, fps: float, jerk_weight: float, flight: np.ndarray | None = None, flight_weight: float = 0.0,
    passes: int = 20,
) -> np.ndarray:
    """A smooth curve at least as large as ``values``, zero beyond both ends: the least-squares fit
    ``(I + λ D₃ᵀD₃) y = v`` (:func:`difference_operator`) raised where it falls short, ``passes`` times, then
    the largest of it and ``values`` (what is still short is a small remainder).

    Parameters
    ----------
    values : ndarray, shape (N,)
        Non-negative values.
    fps : float
        Frames per second.
    jerk_weight : float
        λ, seconds⁶.
    flight, flight_weight : ndarray, shape (N,), float
        Frames whose second difference is weighted by ``flight_weight`` (seconds⁴) as well: a flight phase
        keeps its acceleration.
    passes : int
        Raising passes.

    Returns
    -------
    ndarray, shape (N,)
    """
    count = len(values)
    if not np.any(values > 0):
        return np.zeros(count)
    jerk = difference_operator(count, 3, fps)
    normal = jerk_weight * jerk.T @ jerk + np.eye(count)
    if flight is not None:
        acceleration = difference_operator(count, 2, fps)
        normal += flight_weight * (acceleration.T * flight) @ acceleration
    goal, fitted = values.copy(), np.zeros(count)
    for _ in range(passes):
        fitted = np.linalg.solve(normal, goal)
        goal = goal + np.maximum(values - fitted, 0.0)
    return np.maximum(fitted, values)

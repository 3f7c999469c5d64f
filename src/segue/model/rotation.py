"""Rotations as unit quaternions over NumPy arrays: the conventions of segue, stated once.

Conventions
-----------
* **Quaternion order** is scalar first, ``(w, x, y, z)``, shaped ``(..., 4)``. Quaternions are unit length
  and describe *active* rotations of column vectors: ``quat_rotate(q, v) = q v q*``. The product
  ``quat_mul(a, b)`` is the Hamilton product, so ``quat_mul(a, b)`` rotates first by ``b``, then by ``a``.
* **Euler angles** follow BVH: a channel order such as ``"ZXY"`` means *intrinsic* rotations in the listed
  order, ``R = Rz(a) · Rx(b) · Ry(c)`` (scipy's upper-case sequences). Angles are in degrees unless a
  function says otherwise. Orders of one, two or three axes are allowed (BVH joints may have fewer than
  three rotation channels); consecutive axes must differ.
* **Rotation vectors** (log map) are ``axis * angle`` in radians, shaped ``(..., 3)``.

All functions are pure and broadcast over leading dimensions.
"""

from __future__ import annotations

import math
import sys
import warnings

import numpy as np

AXES = "XYZ"


def check_order(order: str) -> str:
    """A valid Euler order, upper-cased.

    Parameters
    ----------
    order : str
        One to three of the axes ``X``, ``Y``, ``Z`` (any case), no axis twice in a row.

    Returns
    -------
    str
        ``order`` upper-cased.

    Raises
    ------
    ValueError
        Naming the order and what was expected.
    """
    order = order.upper()
    if not 1 <= len(order) <= 3 or any(a not in AXES for a in order):
        raise ValueError(f"Euler order {order!r}: expected 1 to 3 of the axes X, Y, Z")
    if any(a == b for a, b in zip(order, order[1:])):
        raise ValueError(f"Euler order {order!r}: the same axis twice in a row")
    return order


def quat_identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity quaternions.

    Parameters
    ----------
    shape : tuple of int
        The leading shape.

    Returns
    -------
    numpy.ndarray, shape shape + (4,)
        ``(1, 0, 0, 0)`` everywhere.
    """
    q = np.zeros(tuple(shape) + (4,))
    q[..., 0] = 1.0
    return q


def mul_components(a, b):
    """Hamilton product ``a * b`` on quaternion components: the kernel behind :func:`quat_mul`.

    Exposed for component-first layouts (see :mod:`segue.kinematics.forward`).

    Parameters
    ----------
    a, b : tuple of 4 arrays or scalars
        Components ``(w, x, y, z)``, broadcasting against each other.

    Returns
    -------
    tuple of 4 arrays
        The components ``(w, x, y, z)`` of the product.
    """
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def rotate_components(q, v):
    """Rotate vector components by quaternion components: ``q v q*``, the kernel behind :func:`quat_rotate`.

    Parameters
    ----------
    q : tuple of 4 arrays or scalars
        Unit quaternion components ``(w, x, y, z)``.
    v : tuple of 3 arrays or scalars
        Vector components ``(x, y, z)``.

    Returns
    -------
    tuple of 3 arrays
        The rotated vector's components.
    """
    w, x, y, z = q
    vx, vy, vz = v
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx))


def _components(a: np.ndarray) -> tuple[np.ndarray, ...]:
    a = np.asarray(a, dtype=float)
    return tuple(a[..., i] for i in range(a.shape[-1]))


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions: rotate by ``b`` first, then by ``a``.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Quaternions ``(w, x, y, z)``, broadcasting against each other.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        The products.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i, component in enumerate(mul_components(_components(a), _components(b))):
        out[..., i] = component
    return out


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors by unit quaternions: ``q v q*``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    v : array_like, shape (..., 3)
        Vectors, broadcasting against ``q``'s leading shape.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The rotated vectors.
    """
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    out = np.empty(np.broadcast_shapes(q.shape[:-1], v.shape[:-1]) + (3,))
    for i, component in enumerate(rotate_components(_components(q), _components(v))):
        out[..., i] = component
    return out


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate quaternions: the inverse rotations of unit quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions ``(w, x, y, z)``.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        ``(w, -x, -y, -z)``.
    """
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Quaternions scaled to unit length.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Non-zero quaternions.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions.
    """
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions of rotations about axes.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit rotation axes.
    angle : array_like, shape (...)
        Angles, radians (right-handed about ``axis``).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate((np.cos(half), np.sin(half) * axis), axis=-1)


def quat_from_euler(angles: np.ndarray, order: str, degrees: bool = True) -> np.ndarray:
    """Quaternions from Euler angles in the BVH (intrinsic) convention.

    Parameters
    ----------
    angles : array_like, shape (..., len(order))
        One angle per axis of ``order``.
    order : str
        Euler order, e.g. ``"ZXY"``: ``R = Rz(a) · Rx(b) · Ry(c)``.
    degrees : bool
        Angles in degrees (else radians).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    order = check_order(order)
    angles = np.asarray(angles, dtype=float)
    if angles.shape[-1] != len(order):
        raise ValueError(f"Euler order {order!r} needs {len(order)} angles, got shape {angles.shape}")
    out = np.empty(angles.shape[:-1] + (4,))
    for i, component in enumerate(euler_components([angles[..., n] for n in range(len(order))], order, degrees)):
        out[..., i] = component
    return out


def _cos_sin_half(angle: np.ndarray, degrees: bool) -> tuple[np.ndarray, np.ndarray]:
    """``cos(angle / 2)`` and ``sin(angle / 2)`` from one ``tan(angle / 4)`` (one transcendental call, not two).

    With ``t = tan(angle / 4)`` and ``k = 2 / (1 + t²)``: ``cos(angle / 2) = (1 - t²) / (1 + t²) = k - 1``,
    ``sin(angle / 2) = 2t / (1 + t²) = t k``; angles are first reduced to one period of the quaternion (720°),
    so ``|angle / 4| <= 90°``.
    """
    period = 720.0 if degrees else 4.0 * np.pi
    angle = np.asarray(angle, dtype=float)
    if angle.size and (angle.max() >= period / 2 or angle.min() <= -period / 2):
        angle = np.remainder(angle + period / 2, period) - period / 2
    t = np.tan(angle * (np.pi / period))
    k = 2.0 / (1.0 + t * t)
    return k - 1.0, t * k


def euler_components(angles: list[np.ndarray], order: str, degrees: bool = True) -> tuple[np.ndarray, ...]:
    """Quaternion components from one array of angles per axis of an Euler order.

    Multiplies the elementary rotations ``q_1 * q_2 * q_3`` directly, skipping the components known to be
    zero: the same result as scipy's ``Rotation.from_euler(order.upper(), angles)`` (checked in the tests),
    many times faster, which the BVH reader needs.

    Parameters
    ----------
    angles : list of array_like
        One array per axis of ``order``, all of one shape.
    order : str
        Euler order (BVH, intrinsic).
    degrees : bool
        Angles in degrees (else radians).

    Returns
    -------
    tuple of 4 numpy.ndarray
        The components ``(w, x, y, z)``, each shaped like the angles.
    """
    order = check_order(order)
    w = None  # None stands for the scalar part of the identity, 1
    v: list[np.ndarray | None] = [None, None, None]  # None: exactly zero
    for angle, axis in zip(angles, order):
        k = AXES.index(axis)
        c, s = _cos_sin_half(angle, degrees)
        if w is None:
            w, v[k] = c, s
            continue
        # (w, v) * (c, s e_k) = (w c - s v_k, c v + s w e_k + s v x e_k); (v x e_k)_a = epsilon_{abk} v_b.
        new_v: list[np.ndarray | None] = [None, None, None]
        new_w = w * c if v[k] is None else w * c - s * v[k]
        new_v[k] = s * w if v[k] is None else v[k] * c + s * w
        for a in range(3):
            if a == k:
                continue
            b = 3 - a - k
            positive = (a - b) * (b - k) * (k - a) > 0  # the sign of epsilon_{abk}
            if v[b] is None:
                new_v[a] = None if v[a] is None else v[a] * c
            elif v[a] is None:
                new_v[a] = s * v[b] if positive else -(s * v[b])
            else:
                new_v[a] = v[a] * c + s * v[b] if positive else v[a] * c - s * v[b]
        w, v = new_w, new_v
    zero = np.zeros(np.shape(w))
    return (w, *(zero if x is None else x for x in v))


#: from this many quaternions on, :func:`principal_euler` calls scipy's compiled loop (imported then if it is
#: not yet, as its import costs about what :func:`numpy_principal_euler` spends on this many).
SCIPY_EULER_FROM = 20_000
#: the C library's ``atan2``, element by element: scipy's compiled code calls it, where ``np.arctan2`` takes
#: a vectorised approximation that differs from it in the last bit on some inputs.
_C_ATAN2 = np.frompyfunc(math.atan2, 2, 1)


def _atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``atan2`` of arrays, element by element with the C library's function (:data:`_C_ATAN2`)."""
    return _C_ATAN2(y, x).astype(np.float64)


def principal_euler(q: np.ndarray, order: str) -> np.ndarray:
    """scipy's Euler angles of quaternions: ``Rotation.from_quat(q, scalar_first=True).as_euler(order)``, to the
    last bit: scipy's own where ``scipy.spatial`` is imported already or from :data:`SCIPY_EULER_FROM`
    quaternions on, else :func:`numpy_principal_euler` (the same numbers), which spares a short command the
    import of ``scipy.spatial``, longer than its work. Arguments, result and errors as
    :func:`numpy_principal_euler`'s.
    """
    if len(q) < SCIPY_EULER_FROM and "scipy.spatial.transform" not in sys.modules:
        return numpy_principal_euler(q, order)
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Gimbal lock detected": the third angle is set to zero
        return Rotation.from_quat(q, scalar_first=True).as_euler(order, degrees=False)


def numpy_principal_euler(q: np.ndarray, order: str) -> np.ndarray:
    """scipy 1.17's computation of ``Rotation.from_quat(q, scalar_first=True).as_euler(order)`` step by step
    in NumPy, the same numbers to the last bit: each quaternion divided by its norm, then Bernardes & Viollet
    2022 ("Quaternion to Euler angles conversion: a direct, general and computationally efficient method"),
    with the C library's ``atan2`` and ``hypot`` as scipy's compiled loop calls them (so about 1 µs a
    quaternion: :func:`principal_euler` chooses).

    Parameters
    ----------
    q : numpy.ndarray, shape (N, 4)
        Quaternions ``(w, x, y, z)``, of any norm but zero.
    order : str
        Three axes, scipy's convention (upper case intrinsic, lower case extrinsic).

    Returns
    -------
    numpy.ndarray, shape (N, 3)
        Radians, each in ``[-π, π]``, the middle one in ``[-π/2, π/2]`` (Tait-Bryan orders) or ``[0, π]``
        (proper Euler); at gimbal lock the third is zero (scipy warns there; this does not).

    Raises
    ------
    ValueError
        For a quaternion of norm zero, as scipy.
    """
    w, x, y, z = (q[:, k] for k in range(4))
    norm = np.sqrt((x * x + y * y + z * z) + w * w)
    if np.any(norm == 0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    quat = (x / norm, y / norm, z / norm, w / norm)  # scipy's order, scalar last
    extrinsic = order.islower()
    # The method is stated for extrinsic sequences: an intrinsic one is the reversed extrinsic one.
    i, j, k = ("xyz".index(axis) for axis in (order.lower() if extrinsic else order.lower()[::-1]))
    symmetric = i == k
    if symmetric:
        k = 3 - i - j
    sign = (i - j) * (j - k) * (k - i) // 2  # +1 for an even permutation, -1 for an odd one
    if symmetric:
        a, b, c, d = quat[3], quat[i], quat[j], quat[k] * sign
    else:
        a, b, c, d = quat[3] - quat[j], quat[i] + quat[k] * sign, quat[j] + quat[3], quat[k] * sign - quat[i]
    first, third = (0, 2) if extrinsic else (2, 0)
    angles = np.empty((len(q), 3))
    angles[:, 1] = 2 * _atan2(np.hypot(c, d), np.hypot(a, b))
    at_zero = np.abs(angles[:, 1]) <= 1e-7
    at_pi = ~at_zero & (np.abs(angles[:, 1] - np.pi) <= 1e-7)
    half_sum, half_diff = _atan2(b, a), _atan2(d, c)
    angles[:, first] = half_sum - half_diff
    angles[:, third] = half_sum + half_diff
    angles[at_zero | at_pi, 2] = 0.0
    angles[at_zero, 0] = 2 * half_sum[at_zero]
    angles[at_pi, 0] = 2 * half_diff[at_pi] * (-1 if extrinsic else 1)
    if not symmetric:
        angles[:, third] *= sign
        angles[:, 1] -= np.pi / 2
    return np.where(angles < -np.pi, angles + 2 * np.pi, np.where(angles > np.pi, angles - 2 * np.pi, angles))


def _euler_pair(q: np.ndarray, order: str) -> tuple[np.ndarray, np.ndarray]:
    """The two Euler solutions ``(F, ..., 3)`` (radians) of a three-axis order for quaternions ``(F, ..., 4)``."""
    # At gimbal lock the principal solution has the third angle zero: valid, continuity is handled below.
    first = principal_euler(np.asarray(q, dtype=float).reshape(-1, 4), order)
    first = _through_gimbal_lock(first.reshape(np.shape(q)[:-1] + (3,)), q, order)
    second = first + np.pi
    # Tait-Bryan orders (three distinct axes): (a + pi, pi - b, c + pi); proper Euler (i, j, i): (a + pi, -b, c + pi).
    second[..., 1] = (np.pi - first[..., 1]) if order[0] != order[2] else -first[..., 1]
    return first, second


def _through_gimbal_lock(angles: np.ndarray, q: np.ndarray, order: str) -> np.ndarray:
    """scipy's Euler angles ``(F, ..., 3)`` (radians) with the gimbal-locked frames made continuous.

    At gimbal lock (middle angle at ±90° for Tait-Bryan orders, at 0° or 180° for proper Euler) only the sum
    or difference of the outer angles is determined, and scipy sets the third angle to zero: a jump when a
    motion passes through the lock. A locked frame keeps instead the third angle ``c`` of the last unlocked
    frame before it and solves the first angle for it, from ``q1(a) = q · q3(c)* · q2(b)*``.
    """
    middle = angles[..., 1]
    tilt = np.cos(middle) if order[0] != order[2] else np.sin(middle)
    locked = (angles[..., 2] == 0.0) & (np.abs(tilt) < 1e-6)
    if not locked[1:].any():
        return angles
    frames = np.arange(len(angles)).reshape((-1,) + (1,) * (locked.ndim - 1))
    last_unlocked = np.maximum.accumulate(np.where(locked, 0, frames), axis=0)
    third = np.take_along_axis(angles[..., 2], last_unlocked, axis=0)[locked]
    q_locked = np.asarray(q, dtype=float)[locked]
    unit = np.eye(3)
    rest = quat_mul(
        quat_from_axis_angle(unit[AXES.index(order[1])], middle[locked]),
        quat_from_axis_angle(unit[AXES.index(order[2])], third),
    )
    first_rotation = quat_mul(q_locked, quat_conj(rest))
    k = AXES.index(order[0])
    angles = angles.copy()
    angles[locked, 0] = 2.0 * np.arctan2(first_rotation[:, k + 1], first_rotation[:, 0])
    angles[locked, 2] = third
    return angles


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``[-π, π)``.

    Parameters
    ----------
    angle : array_like, any shape
        Angles in radians.

    Returns
    -------
    numpy.ndarray, same shape
        ``angle`` plus the multiple of ``2π`` that brings it into ``[-π, π)``.
    """
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def quat_to_euler(q: np.ndarray, order: str, degrees: bool = True) -> np.ndarray:
    """Euler angles of quaternions, continuous along the first axis.

    Every frame takes, among the equivalent solutions (the two Euler families and all multiples of 360°), the
    one nearest the previous frame's, so a turn of more than 360° is written as a growing angle, never as a
    jump, and a middle angle passing ±90° goes on past it. The first frame takes scipy's solution (middle
    angle within ±90°), and so does every frame where even the nearest solution moves an angle by more than
    :data:`EULER_JUMP` (a jump in the data, such as the T-pose first frame of the CMU conversions): there
    the curve cannot be continuous, and the principal solution keeps the angles of a file as they were read.
    Near gimbal lock only the sum (or difference) of the outer angles is well determined, and a joint that
    hovers there (a knee bent to 90° about the middle axis) may wind its outer angles up over several turns,
    in opposite directions, continuously. For orders of fewer than three axes, the rotation is expressed in
    a completed three-axis order and the family whose extra angles are nearest zero is taken; a rotation the
    order cannot express is projected onto it.

    Parameters
    ----------
    q : array_like, shape (F, ..., 4) or (4,)
        Unit quaternions ``(w, x, y, z)``, frames first.
    order : str
        Euler order (BVH, intrinsic), one to three axes.
    degrees : bool
        Return degrees (else radians).

    Returns
    -------
    numpy.ndarray, shape (F, ..., len(order))
        The angles.
    """
    order = check_order(order)
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        return quat_to_euler(q[None], order, degrees)[0]
    full = order
    for axis in AXES:
        if len(full) == 3:
            break
        if axis != full[-1]:
            full += axis
    first, second = _euler_pair(q, full)
    n = len(order)
    if n < 3:
        # Keep the family whose dropped angles are nearest zero; the kept angles then express the rotation.
        drop_first = np.abs(wrap_angle(first[..., n:])).sum(-1)
        drop_second = np.abs(wrap_angle(second[..., n:])).sum(-1)
        chosen = np.where((drop_second < drop_first)[..., None], second, first)[..., :n]
        chosen = np.unwrap(chosen, axis=0)
    else:
        chosen = _continuous_euler(first, second)
    return np.degrees(chosen) if degrees else chosen


#: the largest change of one Euler angle (radians) from a frame to the next that still counts as continuous.
EULER_JUMP = np.pi / 2


def _continuous_euler(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Continuous angles ``(F, ..., 3)`` from the two Euler families of each frame (see :func:`quat_to_euler`).

    A greedy walk along axis 0: each frame keeps the family held on the previous frame unless the other one
    is nearer; where the step to it is larger than :data:`EULER_JUMP`, the frame takes the principal family
    ``first`` instead. Only the frames where the family could change or the step is large are visited in
    order (usually few).
    """

    families = (first, second)
    distance, large = {}, {}
    for held in (0, 1):
        for taken in (0, 1):
            step = np.abs(wrap_angle(families[taken][1:] - families[held][:-1]))
            distance[held, taken] = step.sum(-1)
            large[held, taken] = step.max(-1) > EULER_JUMP
    leave = {0: distance[0, 1] < distance[0, 0], 1: distance[1, 0] < distance[1, 1]}
    events = leave[0] | leave[1] | large[0, 0] | large[1, 1]
    use_second = np.zeros(first.shape[:-1], dtype=bool)
    for index in np.ndindex(*first.shape[1:-1]):
        column = (slice(None),) + index
        state, start = 0, 0
        for k in np.flatnonzero(events[column]):
            use_second[column][start : k + 1] = bool(state)
            new = 1 - state if leave[state][column][k] else state
            if large[state, new][column][k]:
                new = 0
            state, start = new, k + 1
        use_second[column][start:] = bool(state)
    return np.unwrap(np.where(use_second[..., None], second, first), axis=0)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        Rotation matrices (acting on column vectors).

    Raises
    ------
    ValueError
        For a quaternion of norm zero.

    Notes
    -----
    The same numbers as ``Rotation.from_quat(q, scalar_first=True).as_matrix()`` (scipy 1.17's computation step
    by step: each quaternion divided by its norm, then the products of its components), without importing
    ``scipy.spatial``, whose import costs more than a short command's work.
    """
    q = np.asarray(q, dtype=float)
    w, x, y, z = (q[..., k] for k in range(4))
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    if np.any(norm == 0):
        raise ValueError("Found zero norm quaternions in `quat`.")
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    entries = (x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw),
               2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw),
               2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2)
    return np.stack(entries, axis=-1).reshape(q.shape[:-1] + (3, 3))


def quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternions of rotation matrices, with ``w >= 0``.

    Parameters
    ----------
    m : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    from scipy.spatial.transform import Rotation

    m = np.asarray(m, dtype=float)
    flat = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    flat *= np.where(flat[:, :1] < 0, -1.0, 1.0)
    return flat.reshape(m.shape[:-2] + (4,))


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Log map: rotation vectors of unit quaternions.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``, of either sign.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        ``axis * angle``, radians, angle in ``[0, π]``.
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    sin_half = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, q[..., :1])
    # angle / sin(angle / 2) -> 2 as the angle goes to zero.
    scale = np.where(sin_half > 1e-12, angle / np.maximum(sin_half, 1e-300), 2.0)
    return scale * q[..., 1:]


def quat_from_rotvec(v: np.ndarray) -> np.ndarray:
    """Exp map: unit quaternions of rotation vectors.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Rotation vectors ``axis * angle``, radians.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    v = np.asarray(v, dtype=float)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(angle / 2) / angle -> 1/2 as the angle goes to zero.
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5 - angle**2 / 48.0)
    return np.concatenate((np.cos(half), scale * v), axis=-1)


def quat_unroll(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Quaternions with their signs flipped so that neighbours along an axis lie in one hemisphere (``dot >= 0``).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions.
    axis : int
        The axis along which neighbours are compared (frames).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        The same rotations.
    """
    q = np.moveaxis(np.array(q, dtype=float), axis, 0)
    if len(q) > 1:
        dots = np.sum(q[1:] * q[:-1], axis=-1)
        flips = np.cumsum(dots < 0, axis=0) % 2 == 1
        q[1:] = np.where(flips[..., None], -q[1:], q[1:])
    return np.moveaxis(q, 0, axis)


def quat_slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation from ``a`` to ``b``, along the shorter arc.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    t : array_like, shape (...)
        Interpolation parameters, broadcast; ``t = 0`` returns ``a`` exactly and ``t = 1`` returns ``b`` (up to
        sign).

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    close = sin_theta < 1e-9
    safe = np.where(close, 1.0, sin_theta)
    wa = np.where(close, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(close, t, np.sin(t * theta) / safe)
    out = quat_normalize(wa * a + wb * b)
    return np.where(t == 0, a, out)


def quat_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Shortest-arc rotations taking directions ``u`` to directions ``v``.

    For opposite directions the rotation is by 180° about an axis perpendicular to ``u``.

    Parameters
    ----------
    u, v : array_like, shape (..., 3)
        Directions, any non-zero length.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    w = 1.0 + np.sum(u * v, axis=-1, keepdims=True)
    axis = np.cross(u, v)
    # Opposite directions: any axis perpendicular to u.
    helper = np.where(np.abs(u[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    perp = np.cross(u, helper)
    opposite = w < 1e-12
    q = np.concatenate((np.where(opposite, 0.0, w), np.where(opposite, perp, axis)), axis=-1)
    return quat_normalize(q)


def quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle of the rotation between unit quaternions.

    Parameters
    ----------
    a, b : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)``.

    Returns
    -------
    numpy.ndarray, shape (...)
        Radians, in ``[0, π]``.
    """
    dot = np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def quat_mean(quaternions: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The normalised (weighted) mean of quaternions along the first axis, each taken on the first one's hemisphere.

    Parameters
    ----------
    quaternions : array_like, shape (K, ..., 4)
        ``K`` unit quaternions ``(w, x, y, z)`` per element of ``...``.
    weights : array_like, shape (K,), optional
        Weights of the ``K`` quaternions, summing to 1; None gives each the same weight.

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        Unit quaternions: the sign-aligned mean, normalised (a good average for rotations close to each other).
    """
    quaternions = np.asarray(quaternions, dtype=float)
    aligned = np.where(np.sum(quaternions * quaternions[:1], axis=-1, keepdims=True) < 0, -quaternions, quaternions)
    if weights is None:
        return quat_normalize(aligned.mean(axis=0))
    return quat_normalize(np.einsum("k,k...->...", weights, aligned))

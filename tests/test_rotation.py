"""Quaternion and Euler conversions against scipy's Rotation, and the continuity of written Euler angles."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from segue.model.rotation import (
    EULER_JUMP,
    SCIPY_EULER_FROM,
    check_order,
    numpy_principal_euler,
    principal_euler,
    quat_angle,
    quat_between,
    quat_conj,
    quat_from_axis_angle,
    quat_from_euler,
    quat_from_matrix,
    quat_from_rotvec,
    quat_mean,
    quat_mul,
    quat_rotate,
    quat_slerp,
    quat_to_euler,
    quat_to_matrix,
    quat_to_rotvec,
    quat_unroll,
    wrap_angle,
)

TAIT_BRYAN = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"]
PROPER_EULER = ["XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]
TWO_AXES = ["XY", "XZ", "YX", "YZ", "ZX", "ZY"]
ONE_AXIS = ["X", "Y", "Z"]
ALL_ORDERS = TAIT_BRYAN + PROPER_EULER + TWO_AXES + ONE_AXIS

seeds = st.integers(min_value=0, max_value=2**32 - 1)


def scipy_rotation(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.asarray(q).reshape(-1, 4), scalar_first=True)


def rotation_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (radians) between rotations, computed by scipy (atan2-based, accurate near zero)."""
    return (scipy_rotation(a).inv() * scipy_rotation(b)).magnitude()


def random_angles(rng: np.random.Generator, order: str, count: int) -> np.ndarray:
    return rng.uniform(-720.0, 720.0, size=(count, len(order)))


@settings(max_examples=40, deadline=None)
@given(seed=seeds, order=st.sampled_from(ALL_ORDERS))
def test_quat_from_euler_matches_scipy_intrinsic(seed, order):
    angles = random_angles(np.random.default_rng(seed), order, 50)
    ours = quat_from_euler(angles, order)
    reference = Rotation.from_euler(order, angles, degrees=True)  # upper case: intrinsic
    assert np.allclose(np.linalg.norm(ours, axis=-1), 1.0)
    assert rotation_distance(ours, reference.as_quat(scalar_first=True)).max() < 1e-12


def test_quat_from_euler_matches_bvh_matrix_product():
    """``ZXY`` means R = Rz · Rx · Ry (each a column-vector rotation matrix)."""

    def elementary(axis: str, degrees: float) -> np.ndarray:
        c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
        i = "XYZ".index(axis)
        j, k = (i + 1) % 3, (i + 2) % 3
        m = np.eye(3)
        m[j, j], m[j, k], m[k, j], m[k, k] = c, -s, s, c
        return m

    angles = np.array([33.0, -71.0, 128.0])
    expected = elementary("Z", 33.0) @ elementary("X", -71.0) @ elementary("Y", 128.0)
    assert np.allclose(quat_to_matrix(quat_from_euler(angles, "ZXY")), expected, atol=1e-14)


@settings(max_examples=40, deadline=None)
@given(seed=seeds, order=st.sampled_from(TAIT_BRYAN + PROPER_EULER))
def test_quat_to_euler_reproduces_the_rotation(seed, order):
    angles = random_angles(np.random.default_rng(seed), order, 30)
    q = quat_from_euler(angles, order)
    back = quat_to_euler(q, order)
    assert back.shape == angles.shape
    assert rotation_distance(quat_from_euler(back, order), q).max() < 1e-9


@settings(max_examples=30, deadline=None)
@given(seed=seeds, order=st.sampled_from(TWO_AXES + ONE_AXIS))
def test_fewer_axes_give_back_the_angles(seed, order):
    """A rotation a 1- or 2-axis order can express comes back as the same angles (modulo 360°)."""
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-180.0, 180.0, size=(40, len(order)))
    if len(order) == 2:
        angles[:, 1] = rng.uniform(-85.0, 85.0, size=40)  # away from the completed order's gimbal lock
    back = quat_to_euler(quat_from_euler(angles, order), order)
    assert np.abs((back - angles + 180.0) % 360.0 - 180.0).max() < 1e-9


def test_fewer_axes_project_what_they_cannot_express():
    q = quat_from_euler(np.array([[30.0, 20.0, 10.0]]), "ZXY")
    back = quat_to_euler(q, "ZX")
    assert back.shape == (1, 2)
    # The projection is nearer the rotation than the identity is.
    assert rotation_distance(quat_from_euler(back, "ZX"), q)[0] < rotation_distance(q, [1.0, 0, 0, 0])[0]


def smooth_path(rng: np.random.Generator, order: str, frames: int) -> np.ndarray:
    """A smooth random walk of Euler angles (steps of at most 3°), middle angle away from gimbal lock."""
    steps = rng.uniform(-3.0, 3.0, size=(frames, 3))
    angles = rng.uniform(-170.0, 170.0, size=3) + np.cumsum(steps, axis=0)
    if order[0] != order[2]:
        angles[:, 1] = 60.0 * np.sin(np.linspace(0, rng.uniform(1, 6), frames) + rng.uniform(0, 6))
    else:
        angles[:, 1] = 90.0 + 60.0 * np.sin(np.linspace(0, rng.uniform(1, 6), frames) + rng.uniform(0, 6))
    return angles


@settings(max_examples=40, deadline=None)
@given(seed=seeds, order=st.sampled_from(TAIT_BRYAN + PROPER_EULER))
def test_smooth_motion_comes_back_as_the_same_curve(seed, order):
    """Continuity: a smooth Euler curve (wandering over many turns) is recovered up to one constant shift."""
    rng = np.random.default_rng(seed)
    angles = smooth_path(rng, order, 300)
    back = quat_to_euler(quat_from_euler(angles, order), order)
    shift = back - angles
    assert np.abs(shift - shift[0]).max() < 1e-7
    assert np.abs(shift[0] - 360.0 * np.round(shift[0] / 360.0)).max() < 1e-7


def test_turn_of_two_full_circles_is_a_growing_angle():
    frames = 721
    angles = np.zeros((frames, 3))
    angles[:, 0] = np.linspace(0.0, 720.0, frames)  # yaw about Y, the first channel of a YXZ joint
    angles[:, 1] = 5.0 * np.sin(np.linspace(0.0, 20.0, frames))
    back = quat_to_euler(quat_from_euler(angles, "YXZ"), "YXZ")
    assert np.allclose(back, angles, atol=1e-8)
    assert np.abs(np.diff(back, axis=0)).max() < 1.5


@pytest.mark.parametrize("order", TAIT_BRYAN + PROPER_EULER)
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_passing_through_gimbal_lock_stays_continuous(order, direction):
    """The middle angle crosses the lock (±90°, or 0° for proper Euler) exactly on one frame."""
    t = np.linspace(0.0, 1.0, 201)
    lock = 90.0 * direction if order[0] != order[2] else 0.0
    angles = np.stack([30.0 + 50.0 * t, lock - 10.0 + 20.0 * t, 20.0 + 40.0 * t], axis=-1)
    q = quat_from_euler(angles, order)
    back = quat_to_euler(q, order)
    assert rotation_distance(quat_from_euler(back, order), q).max() < 1e-6
    input_step = np.abs(np.diff(angles, axis=0)).max()
    assert np.abs(np.diff(back, axis=0)).max() < 2.5 * input_step


def test_jump_in_the_data_takes_the_principal_solution():
    """After a discontinuity (CMU's zero first frame) the angles come back as written, not in the other family."""
    angles = np.array([[0.0, 0.0, 0.0], [154.4073, -36.8037, -111.3575], [154.3472, -36.8638, -111.3215]])
    back = quat_to_euler(quat_from_euler(angles, "ZYX"), "ZYX")
    assert np.allclose(back, angles, atol=1e-9)
    assert np.abs(np.diff(back, axis=0)).max() > np.degrees(EULER_JUMP)


def test_one_quaternion_and_extra_axes():
    angles = np.array([170.0, 10.0, -170.0])
    assert np.allclose(quat_to_euler(quat_from_euler(angles, "ZXY"), "ZXY"), angles)
    block = np.random.default_rng(1).uniform(-80, 80, size=(5, 4, 3))
    back = quat_to_euler(quat_from_euler(block, "XYZ"), "XYZ")
    assert back.shape == (5, 4, 3)
    assert np.allclose(back, block)


@pytest.mark.parametrize("bad", ["", "XX", "XYZX", "W", "XYY"])
def test_bad_orders_are_refused(bad):
    with pytest.raises(ValueError, match="Euler order"):
        check_order(bad)


def test_check_order_accepts_lower_case():
    assert check_order("zxy") == "ZXY"


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_products_and_vector_rotation_match_scipy(seed):
    rng = np.random.default_rng(seed)
    a = Rotation.random(20, random_state=rng)
    b = Rotation.random(20, random_state=rng)
    qa, qb = a.as_quat(scalar_first=True), b.as_quat(scalar_first=True)
    v = rng.normal(size=(20, 3))
    assert rotation_distance(quat_mul(qa, qb), (a * b).as_quat(scalar_first=True)).max() < 1e-12
    assert np.allclose(quat_rotate(qa, v), a.apply(v))
    assert np.allclose(quat_rotate(quat_mul(qa, qb), v), quat_rotate(qa, quat_rotate(qb, v)))
    assert rotation_distance(quat_mul(qa, quat_conj(qa)), np.tile([1.0, 0, 0, 0], (20, 1))).max() < 1e-12
    assert np.allclose(quat_to_matrix(qa), a.as_matrix())
    assert rotation_distance(quat_from_matrix(a.as_matrix()), qa).max() < 1e-12
    assert np.all(quat_from_matrix(a.as_matrix())[:, 0] >= 0)
    assert np.allclose(quat_to_rotvec(qa), a.as_rotvec())
    assert rotation_distance(quat_from_rotvec(a.as_rotvec()), qa).max() < 1e-12
    assert np.allclose(quat_angle(qa, qb), (a.inv() * b).magnitude(), atol=1e-7)


def test_log_and_exp_near_zero():
    tiny = np.array([1e-14, -2e-14, 3e-14])
    assert np.allclose(quat_from_rotvec(tiny), [1.0, *(tiny / 2)])
    assert np.allclose(quat_to_rotvec(quat_from_rotvec(tiny)), tiny, rtol=1e-6, atol=0)


@settings(max_examples=25, deadline=None)
@given(seed=seeds)
def test_slerp_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    ends = Rotation.random(2, random_state=rng)
    t = np.linspace(0.0, 1.0, 11)
    reference = Slerp([0.0, 1.0], ends)(t).as_quat(scalar_first=True)
    qa, qb = ends.as_quat(scalar_first=True)
    ours = quat_slerp(qa, qb, t)
    assert rotation_distance(ours, reference).max() < 1e-9
    assert np.array_equal(quat_slerp(qa, qb, 0.0), qa)


def test_slerp_of_nearly_equal_rotations_is_finite():
    a = np.array([1.0, 0.0, 0.0, 0.0])
    b = quat_from_rotvec(np.array([1e-12, 0.0, 0.0]))
    out = quat_slerp(a, b, 0.5)
    assert np.all(np.isfinite(out)) and np.isclose(np.linalg.norm(out), 1.0)


def test_quat_between_takes_directions_onto_each_other():
    rng = np.random.default_rng(3)
    u, v = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    q = quat_between(u, v)
    unit_v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    assert np.allclose(quat_rotate(q, u / np.linalg.norm(u, axis=-1, keepdims=True)), unit_v)
    opposite = quat_between(np.array([0.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]))
    assert np.allclose(quat_rotate(opposite, [0.0, 1.0, 0.0]), [0.0, -1.0, 0.0])


def test_unroll_puts_neighbours_in_one_hemisphere():
    q = Rotation.random(100, random_state=7).as_quat(scalar_first=True)
    q[::3] *= -1
    unrolled = quat_unroll(q)
    assert rotation_distance(unrolled, q).max() < 1e-12
    path = quat_from_euler(np.stack([np.linspace(0, 700, 100), np.zeros(100), np.zeros(100)], -1), "ZXY")
    signs = np.where(np.arange(100) % 2 == 0, 1.0, -1.0)[:, None]
    assert np.all(np.sum(quat_unroll(path * signs)[1:] * quat_unroll(path * signs)[:-1], axis=-1) >= 0)


def test_wrap_angle_lands_in_one_turn_and_keeps_the_direction():
    angles = np.random.default_rng(5).uniform(-40.0, 40.0, 1000)
    wrapped = wrap_angle(angles)
    assert wrapped.min() >= -np.pi and wrapped.max() < np.pi
    assert np.allclose(np.exp(1j * wrapped), np.exp(1j * angles))
    assert wrap_angle(np.pi) == -np.pi


def test_quat_mean_of_rotations_about_one_axis():
    axis = np.array([0.0, 0.0, 1.0])
    pair = quat_from_axis_angle(axis, np.array([0.4, 0.8]))
    # A symmetric pair averages to the rotation between them, whatever the sign of either quaternion.
    assert rotation_distance(quat_mean(pair * np.array([[1.0], [-1.0]])), quat_from_axis_angle(axis, 0.6)) < 1e-12
    # Weighted: the normalised blend (w1 q1 + w2 q2) / |…| of two rotations about one axis, computed by hand.
    halves = np.array([0.2, 0.4])
    weights = np.array([0.25, 0.75])
    expected = 2.0 * np.arctan2(weights @ np.sin(halves), weights @ np.cos(halves))
    assert rotation_distance(quat_mean(pair, weights), quat_from_axis_angle(axis, expected)) < 1e-12
    many = quat_from_axis_angle(axis, np.zeros((3, 5, 2)))
    assert quat_mean(many).shape == (5, 2, 4)


def test_quat_to_matrix_is_scipys_bit_for_bit():
    """On every joint rotation of bundled clips and on quaternions of any norm and sign, the matrices are
    scipy's ``Rotation.from_quat(q, scalar_first=True).as_matrix()`` to the last bit; a zero quaternion is
    refused as scipy refuses it."""
    from segue import read_bvh
    from segue.data import bundled_path

    rng = np.random.default_rng(15)
    arbitrary = rng.normal(size=(20000, 4)) * rng.uniform(1e-3, 1e3, size=(20000, 1))
    for q in (read_bvh(bundled_path("cmu-cgspeed__01_01")).rotations,
              read_bvh(bundled_path("games105__walk60")).rotations, arbitrary, arbitrary[0]):
        flat = q.reshape(-1, 4)
        expected = Rotation.from_quat(flat, scalar_first=True).as_matrix().reshape(q.shape[:-1] + (3, 3))
        assert np.array_equal(quat_to_matrix(q), expected)
    with pytest.raises(ValueError, match="zero norm"):
        quat_to_matrix(np.zeros((2, 4)))


@pytest.mark.parametrize("order", TAIT_BRYAN + PROPER_EULER + ["zxy", "xyz", "zyz", "yxy"])
def test_numpy_principal_euler_is_scipys_bit_for_bit(order):
    """The NumPy computation of Euler angles gives scipy's ``as_euler`` to the last bit: on every joint rotation
    of two bundled clips, on quaternions of any norm and sign, and at and next to gimbal lock (the middle angle
    at 0, ±90° or 180°, exactly and within 1e-7 rad), where scipy sets the third angle to zero; principal_euler
    (scipy's own here, where scipy.spatial is imported) gives the same."""
    import warnings

    from segue import read_bvh
    from segue.data import bundled_path

    rng = np.random.default_rng(21)
    angles = rng.uniform(-np.pi, np.pi, size=(3000, 3))
    angles[:1000, 1] = rng.choice([0.0, np.pi / 2, -np.pi / 2, np.pi], size=1000)
    angles[1000:2000, 1] = angles[:1000, 1] + rng.normal(size=1000) * 1e-7
    locked = Rotation.from_euler(order, angles).as_quat(scalar_first=True)
    arbitrary = rng.normal(size=(3000, 4)) * rng.uniform(1e-3, 1e3, size=(3000, 1))
    identities = np.vstack([np.eye(4), -np.eye(4)])
    clips = [read_bvh(bundled_path(name)).rotations.reshape(-1, 4) for name in ("cmu-cgspeed__01_01",
                                                                                 "games105__walk60")]
    for q in (locked, arbitrary, identities, *clips):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # scipy's "Gimbal lock detected"
            expected = Rotation.from_quat(q, scalar_first=True).as_euler(order)
        assert np.array_equal(numpy_principal_euler(q, order), expected)
        assert np.array_equal(principal_euler(q, order), expected)
    with pytest.raises(ValueError, match="zero norm"):
        numpy_principal_euler(np.zeros((2, 4)), order)


def test_principal_euler_spares_the_import_of_scipy_spatial_to_short_arrays():
    """In a fresh interpreter, writing Euler angles of a short clip leaves scipy unimported; of
    SCIPY_EULER_FROM quaternions or more, it imports scipy's loop."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    code = ("import sys, numpy as np\nfrom segue.model.rotation import SCIPY_EULER_FROM, quat_to_euler\n"
            "q = np.tile([0.6, 0.0, 0.8, 0.0], ({n}, 1))\nquat_to_euler(q, 'ZXY')\n"
            "print('scipy.spatial' in sys.modules)")
    answers = [subprocess.run([sys.executable, "-c", code.format(n=n)], capture_output=True, text=True,
                              check=True, env=env).stdout.strip() for n in (100, SCIPY_EULER_FROM)]
    assert answers == ["False", "True"]

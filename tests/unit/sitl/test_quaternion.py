"""Quaternion algebra (sitl.quaternion) against independent matrix algebra and identities."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from sitl import quaternion as Q

finite = st.floats(-10.0, 10.0, allow_nan=False)
vectors = st.tuples(finite, finite, finite)
raw_quats = st.tuples(finite, finite, finite, finite).filter(lambda q: sum(c * c for c in q) > 1e-3)
unit_quats = raw_quats.map(Q.normalize)


def matrix_of(q) -> np.ndarray:
    """Body->NED rotation matrix of a unit scalar-first quaternion, written out by hand."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@given(unit_quats, unit_quats)
def test_that_the_product_of_unit_quaternions_is_unit(p, q):
    assert math.isclose(Q.norm(Q.product(p, q)), 1.0, rel_tol=1e-12)


@given(raw_quats)
def test_that_normalize_gives_a_unit_quaternion_with_the_same_direction(q):
    n = Q.normalize(q)
    assert math.isclose(Q.norm(n), 1.0, rel_tol=1e-12)
    s = Q.norm(q)
    assert np.allclose(np.array(n) * s, q, atol=1e-12)


@given(unit_quats, vectors)
def test_that_rotate_then_rotate_inverse_is_the_identity(q, v):
    assert np.allclose(Q.rotate_inverse(q, Q.rotate(q, v)), v, atol=1e-9)
    assert np.allclose(Q.rotate(q, Q.rotate_inverse(q, v)), v, atol=1e-9)


@given(unit_quats, vectors)
def test_that_rotate_is_the_sandwich_product_and_the_rotation_matrix(q, v):
    sandwich = Q.product(Q.product(q, (0.0,) + tuple(v)), Q.conjugate(q))
    assert abs(sandwich[0]) < 1e-9
    assert np.allclose(Q.rotate(q, v), sandwich[1:], atol=1e-9)
    assert np.allclose(Q.rotate(q, v), matrix_of(q) @ np.array(v), atol=1e-9)


@given(unit_quats, vectors)
def test_that_rotation_keeps_length(q, v):
    assert math.isclose(np.linalg.norm(Q.rotate(q, v)), np.linalg.norm(v), rel_tol=1e-9, abs_tol=1e-9)


@given(unit_quats, unit_quats, vectors)
def test_that_composition_is_the_product(p, q, v):
    assert np.allclose(Q.rotate(Q.product(p, q), v), Q.rotate(p, Q.rotate(q, v)), atol=1e-8)


@given(unit_quats, vectors)
def test_that_the_kinematics_keep_the_norm_and_match_the_exponential_map(q, w):
    # d/dt |q|^2 = 2 q . q_dot must vanish (eq. 4 is tangent to the unit sphere)
    qd = Q.kinematics(q, w)
    assert abs(float(np.dot(q, qd))) < 1e-9
    # over a short step the body-rate rotation q ⊗ exp(ω h / 2) agrees to first order
    h = 1e-6
    n = np.linalg.norm(w)
    if n > 0:
        step = Q.from_axis_angle(w, n * h)
        ahead = Q.product(q, step)
        assert np.allclose((np.array(ahead) - q) / h, qd, atol=1e-4 * (1 + n * n))


def test_that_a_quarter_turn_about_down_maps_north_to_east():
    q = Q.from_axis_angle((0, 0, 1), math.pi / 2)
    assert np.allclose(Q.rotate(q, (1, 0, 0)), (0, 1, 0), atol=1e-15)
    # and the body frame of a vehicle yawed by +90 deg sees north on its left (-y)
    assert np.allclose(Q.rotate_inverse(q, (1, 0, 0)), (0, -1, 0), atol=1e-15)


@given(st.floats(-3.0, 3.0), st.floats(-1.5, 1.5), st.floats(-3.0, 3.0))
def test_that_euler_angles_round_trip(roll, pitch, yaw):
    r, p, y = Q.to_euler(Q.from_euler(roll, pitch, yaw))
    assert np.allclose((r, p, y), (roll, pitch, yaw), atol=1e-7)


def test_that_from_euler_is_yaw_then_pitch_then_roll():
    roll, pitch, yaw = 0.3, -0.2, 1.1
    def rz(a): return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    def ry(a): return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    def rx(a): return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    assert np.allclose(matrix_of(Q.from_euler(roll, pitch, yaw)), rz(yaw) @ ry(pitch) @ rx(roll), atol=1e-12)

"""The flight envelope's maths: a force inside is returned as it is (the paper's law flown as
published), one outside keeps its vertical part within [T_min, T_max] first and its horizontal
part within the tilt limit and the thrust left; the shifted reference makes each controller
produce exactly the limited force; an attitude set-point's tilt is clipped to the limit, turned back in its own tilt plane."""
from __future__ import annotations

import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from mavreact.control.attitude import body_z_ned
from mavreact.control.controllers import ControllerName, make_force
from mavreact.control.envelope import Envelope, limit_attitude, limit_force, limit_reference, tilt_rad
from mavreact.control.law import Reference
from sitl.quaternion import from_euler

ENV = Envelope(math.radians(45.0), 10.0, 85.0)
MASS = 4.34
forces = st.tuples(*(st.floats(-300.0, 300.0, allow_nan=False),) * 3)


def test_that_a_force_inside_is_returned_itself():
    f = (3.0, -4.0, 42.6)
    assert limit_force(f, ENV) is f
    assert ENV.contains(f)


@given(forces)
def test_that_the_limited_force_is_inside_the_envelope(f):
    fx, fy, fz = limit_force(f, ENV)
    h = math.hypot(fx, fy)
    assert ENV.thrust_min_n - 1e-9 <= fz <= ENV.thrust_max_n + 1e-9
    assert h <= fz * math.tan(ENV.tilt_max_rad) + 1e-6
    assert math.sqrt(h * h + fz * fz) <= ENV.thrust_max_n + 1e-6
    assert fz == min(max(f[2], ENV.thrust_min_n), ENV.thrust_max_n)  # vertical priority
    if h > 1e-9:  # the horizontal direction kept
        assert fx * f[1] - fy * f[0] == pytest.approx(0.0, abs=1e-6 * (1.0 + abs(f[0]) + abs(f[1])) ** 2)


def test_that_a_demand_to_fall_faster_than_gravity_is_flown_upright_at_the_least_thrust():
    assert limit_force((0.0, 0.0, -50.0), ENV) == (0.0, 0.0, ENV.thrust_min_n)


@pytest.mark.parametrize("name", list(ControllerName))
@given(pos=st.tuples(*(st.floats(-50, 50),) * 3), vel=st.tuples(*(st.floats(-15, 15),) * 3),
       acc=st.tuples(*(st.floats(-20, 20),) * 3))
def test_that_the_shifted_reference_makes_each_controller_produce_the_limited_force(name, pos, vel, acc):
    force = make_force(name)
    ref = Reference((0.0, 0.0, -10.0), (0.0, 0.0, 0.0), acc)
    f = force(pos, vel, ref, MASS)
    limited = limit_reference(ref, f, ENV, MASS)
    g = force(pos, vel, limited, MASS)
    want = limit_force(f, ENV)
    assert g == pytest.approx(want, abs=1e-6)
    assert (limited is ref) == (want is f)


@given(st.floats(0.0, math.pi), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
@example(math.pi, 0.0, 0.5)  # upside down: the arccos tilt was 1.5e-8 short there, the result 2e-8 over
def test_that_an_attitude_set_point_is_clipped_to_the_tilt_limit_in_its_own_tilt_plane(tilt, axis, yaw):
    q = from_euler(tilt * math.cos(axis), tilt * math.sin(axis), yaw)
    out = limit_attitude(q, ENV.tilt_max_rad)
    assert tilt_rad(out) <= ENV.tilt_max_rad + 1e-9
    assert sum(c * c for c in out) == pytest.approx(1.0)
    if tilt_rad(q) <= ENV.tilt_max_rad:
        assert out is q
    elif tilt_rad(q) < math.radians(170.0):
        # turned about the horizontal axis that tilts it: body z towards vertical in its own plane
        z0, z1 = body_z_ned(q), body_z_ned(out)
        assert z0[0] * z1[1] - z0[1] * z1[0] == pytest.approx(0.0, abs=1e-9)
        assert z0[0] * z1[0] + z0[1] * z1[1] >= 0.0  # towards vertical, not past it
        assert tilt_rad(out) == pytest.approx(ENV.tilt_max_rad, abs=1e-9)  # exactly at the limit

"""The plant (sitl.model, sitl.simulator): eqs. 5-13 checked against physics and the paper."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sitl import quaternion as Q
from sitl.airframe import load_airframe
from sitl.model import (
    PlantParams,
    hover_state,
    motors_derivative,
    rigid_body_derivative,
    rotor_speeds_squared,
    rotor_wrench,
)
from sitl.simulator import Simulator

AF = load_airframe()
P = PlantParams.from_airframe(AF)
MG = P.mass * P.g
unit = st.floats(-1.0, 1.0)


@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-500.0, -0.1), st.floats(-math.pi, math.pi))
def test_that_level_hover_at_any_position_and_yaw_is_an_equilibrium(px, py, pz, yaw):
    q = Q.from_euler(0.0, 0.0, yaw)
    x = (px, py, pz) + q + (0.0,) * 6
    assert np.allclose(rigid_body_derivative(x, MG, 0.0, 0.0, 0.0, P), 0.0, atol=1e-12)


def test_that_hover_with_spinning_rotors_is_an_equilibrium_of_the_motor_model():
    x = hover_state(-5.0, motors=True, p=P)
    u = x[13] / P.s_max
    assert np.allclose(motors_derivative(x, u, u, u, u, P), 0.0, atol=1e-9)
    sim = Simulator(AF, actuators="motors", state=x)
    sim.step((u, u, u, u), 1000)
    assert np.allclose(sim.x[:3], (0.0, 0.0, -5.0), atol=1e-9)


@given(st.tuples(*[unit] * 13), st.tuples(*[unit] * 4))
def test_that_the_model_matches_its_linearisation_near_hover(d, e):
    """Near level hover: v̇x = -2 g δq_y, v̇y = +2 g δq_x, v̇z = -δT/m, q̇_v = ω/2, ω̇ = τ/J."""
    eps = 1e-4
    x0 = hover_state(-10.0)
    x = tuple(a + eps * b for a, b in zip(x0, d))
    dT, tx, ty, tz = (eps * c for c in e)
    f = np.array(rigid_body_derivative(x, MG + dT, tx, ty, tz, P))
    dx = eps * np.array(d)
    lin = np.zeros(13)
    lin[0:3] = dx[7:10]
    lin[4:7] = 0.5 * dx[10:13]
    lin[7] = -2.0 * P.g * dx[5]
    lin[8] = 2.0 * P.g * dx[4]
    lin[9] = -dT / P.mass
    lin[10:13] = (tx / P.jx, ty / P.jy, tz / P.jz)
    assert np.max(np.abs(f - lin)) < 200 * eps * eps


def test_that_a_nose_up_pitch_tilts_thrust_backwards():
    q = Q.from_euler(0.0, 0.1, 0.0)
    f = rigid_body_derivative((0, 0, -10) + q + (0,) * 6, MG, 0, 0, 0, P)
    assert math.isclose(f[7], -P.g * math.sin(0.1), rel_tol=1e-12)
    assert f[8] == pytest.approx(0.0, abs=1e-15)


def test_that_free_fall_follows_gravity():
    sim = Simulator(AF, actuators="ideal", state=hover_state(-100.0), ground=False)
    sim.step((0.0, 0.0, 0.0, 0.0), 1000)
    assert sim.x[9] == pytest.approx(P.g, rel=1e-12)
    assert sim.x[2] == pytest.approx(-100.0 + 0.5 * P.g, rel=1e-12)


def test_that_torque_free_rotation_keeps_angular_momentum_and_energy():
    """Euler's equations (8): h = R J ω is constant in the inertial frame, ½ωᵀJω too."""
    J = np.diag([P.jx, P.jy, P.jz])
    w0 = np.array([1.0, 2.0, 0.5])
    sim = Simulator(AF, actuators="ideal", state=(0, 0, -100, 1, 0, 0, 0, 0, 0, 0) + tuple(w0), ground=False)

    def momentum(x):
        return np.array(Q.rotate(x[3:7], J @ np.array(x[10:13])))

    h0, e0 = momentum(sim.x), 0.5 * w0 @ J @ w0
    sim.step((0.0, 0.0, 0.0, 0.0), 3000)
    w = np.array(sim.x[10:13])
    assert np.allclose(momentum(sim.x), h0, atol=1e-9)
    assert 0.5 * w @ J @ w == pytest.approx(e0, rel=1e-9)
    assert not np.allclose(w, w0, atol=1e-2)  # it did tumble


@given(st.tuples(*[st.floats(0.0, 800.0)] * 4))
def test_that_the_rotor_map_and_its_inverse_agree(s):
    wrench = rotor_wrench(*s, P)
    assert np.allclose(rotor_speeds_squared(*wrench, P), [v * v for v in s], rtol=1e-9, atol=1e-6)


def test_that_the_rotor_layout_is_the_papers_plus():
    """Eq. (13): 1 front, 2 left, 3 back, 4 right; 1 and 3 give +c_Q yaw torque."""
    base = 400.0
    def wrench(i):
        s = [base] * 4
        s[i] += 10.0
        return rotor_wrench(*s, P)
    t1, t2, t3, t4 = (wrench(i) for i in range(4))
    assert t1[2] > 0 and t3[2] < 0 and t1[1] == t3[1] == 0      # front up: nose up (+τ_y)
    assert t2[1] > 0 and t4[1] < 0 and t2[2] == t4[2] == 0      # left up: roll right (+τ_x)
    assert t1[3] > 0 and t3[3] > 0 and t2[3] < 0 and t4[3] < 0  # 1, 3: +c_Q
    ds2 = (base + 10.0) ** 2 - base ** 2
    assert t1[2] == pytest.approx(P.arm * P.c_t * ds2)
    assert t1[3] == pytest.approx(P.c_q * ds2)


def test_that_the_motors_lag_with_their_time_constant_and_stop_at_their_limit():
    sim = Simulator(AF, actuators="motors", state=hover_state(-50.0, motors=False), ground=False)
    n = int(round(P.tau_m * 1000))
    sim.step((0.5, 0.5, 0.5, 0.5), n)
    assert sim.x[13] == pytest.approx(0.5 * P.s_max * (1 - math.exp(-1.0)), rel=1e-6)
    sim.step((2.0, 2.0, 2.0, 2.0), 1000)  # commands above 1 saturate at the top speed
    assert sim.x[13] == pytest.approx(P.s_max, rel=1e-9)
    assert max(sim.x[13:17]) <= P.s_max


def test_that_the_vehicle_rests_on_the_ground_when_thrust_is_below_weight():
    sim = Simulator(AF, actuators="motors")
    u = 0.3  # 4 c_T (0.3 s_max)^2 = 7.6 N < m g
    for _ in range(500):
        x = sim.step((u, u, u, u), 1)
        assert x[2] <= 0.0
    assert x[2] == 0.0 and x[7:13] == (0.0,) * 6

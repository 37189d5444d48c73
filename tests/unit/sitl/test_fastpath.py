"""sitl.fastpath: the flattened motors RK4 equals the generic model + integrator."""
from __future__ import annotations

import math
import random

from hypothesis import given, settings
from hypothesis import strategies as st

from sitl import quaternion as Q
from sitl.airframe import load_airframe
from sitl.fastpath import motors_steps
from sitl.integrator import ground_contact, renormalize_quaternion, rk4_step
from sitl.model import PlantParams, motors_derivative

AF = load_airframe()
P = PlantParams.from_airframe(AF)
DT = 1e-3


def generic_step(x, u):
    f = lambda _t, s: motors_derivative(s, u[0], u[1], u[2], u[3], P)  # noqa: E731
    return ground_contact(renormalize_quaternion(rk4_step(f, 0.0, x, DT)))


def random_state(rng: random.Random, airborne: bool = True) -> tuple:
    q = Q.normalize(tuple(rng.uniform(-1, 1) for _ in range(4)))
    pos = (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-30, -0.01) if airborne else 0.0)
    v = tuple(rng.uniform(-10, 10) for _ in range(3))
    w = tuple(rng.uniform(-6, 6) for _ in range(3))
    s = tuple(rng.uniform(0, P.s_max) for _ in range(4))
    return pos + q + v + w + s


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_that_one_fast_step_matches_the_generic_rk4_step_to_1e_12(seed, airborne):
    rng = random.Random(seed)
    x = random_state(rng, airborne)
    for _ in range(20):
        u = tuple(rng.uniform(-0.2, 1.2) for _ in range(4))  # out-of-range commands are clipped by both
        expected = generic_step(x, u)
        got = motors_steps(x, *u, P, DT, 1)
        assert max(abs(a - b) for a, b in zip(expected, got)) <= 1e-12
        x = expected


def test_that_n_steps_equal_n_single_steps_and_the_simulator():
    from sitl.simulator import Simulator

    rng = random.Random(7)
    x0 = random_state(rng)
    u = (0.8, 0.6, 0.75, 0.7)
    sim = Simulator(AF, actuators="motors", state=x0)
    sim.step(u, 4)
    x = x0
    for _ in range(4):
        x = motors_steps(x, *u, P, DT, 1)
    assert motors_steps(x0, *u, P, DT, 4) == x
    assert max(abs(a - b) for a, b in zip(sim.x, x)) <= 1e-12


def test_that_the_vehicle_rests_on_the_ground_with_idle_motors():
    x = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0) + (0.0,) * 10
    y = motors_steps(x, 0.0, 0.0, 0.0, 0.0, P, DT, 1000)
    assert y[2] == 0.0 and y[9] == 0.0
    assert math.isclose(sum(v * v for v in y[3:7]), 1.0, abs_tol=1e-15)


def generic_rigid_step(x, c):
    from sitl.model import rigid_body_derivative
    f = lambda _t, s: rigid_body_derivative(s, c[0], c[1], c[2], c[3], P)  # noqa: E731
    return ground_contact(renormalize_quaternion(rk4_step(f, 0.0, x, DT)))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_that_one_fast_rigid_step_is_bit_identical_to_the_generic_rk4_step(seed, airborne):
    from sitl.fastpath import rigid_steps
    rng = random.Random(seed)
    x = random_state(rng, airborne)[:13]
    for _ in range(20):
        c = (rng.uniform(0, 120), rng.uniform(-8, 8), rng.uniform(-8, 8), rng.uniform(-3, 3))
        expected = generic_rigid_step(x, c)
        assert rigid_steps(x, *c, P, DT, 1) == expected
        x = expected


def test_that_the_ideal_simulator_steps_as_the_generic_path_and_passes_nan_through():
    from sitl.simulator import Simulator
    rng = random.Random(11)
    x0 = random_state(rng)[:13]
    c = (50.0, 0.3, -0.2, 0.05)
    sim = Simulator(AF, actuators="ideal", state=x0)
    sim.step(c, 3)
    x = x0
    for _ in range(3):
        x = generic_rigid_step(x, c)
    assert sim.x == x and abs(sim.t_s - 3 * DT) < 1e-15
    sim.step((float("nan"), 0.0, 0.0, 0.0), 1)
    assert math.isnan(sim.x[7]) or math.isnan(sim.x[9])

"""sitl.sensors: the IMU, magnetometer and barometer readings against physics and the ISA."""
from __future__ import annotations

import math
import statistics

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl import quaternion as Q
from sitl.airframe import load_airframe
from sitl.model import PlantParams, rotor_wrench
from sitl.sensors import (
    MAG_FIELD_NED_GAUSS,
    ImuSample,
    SensorNoise,
    acceleration_ned,
    imu_sample,
    isa_altitude_m,
    isa_pressure_hpa,
    isa_temperature_c,
    magnetic_field_frd,
    specific_force_frd,
)
from sitl.simulator import Simulator

P = PlantParams.from_airframe(load_airframe())
angles = st.floats(-math.pi, math.pi)


def state(pos=(0.0, 0.0, 0.0), q=Q.IDENTITY, v=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), s=(0.0,) * 4):
    return tuple(pos) + tuple(q) + tuple(v) + tuple(w) + tuple(s)


def test_that_a_level_vehicle_at_rest_on_the_ground_reads_minus_g_and_home_altitude():
    imu = imu_sample(state(), 0.0, P.mass, P.g, 488.0)
    assert imu.acc_frd_m_s2 == pytest.approx((0.0, 0.0, -P.g), abs=1e-12)
    assert imu.gyro_frd_rad_s == (0.0, 0.0, 0.0)
    assert imu.pressure_alt_m == pytest.approx(488.0)
    assert isa_altitude_m(imu.abs_pressure_hpa) == pytest.approx(488.0, abs=1e-6)


@given(angles, st.floats(-1.2, 1.2), st.floats(-1.2, 1.2))
def test_that_at_rest_on_the_ground_the_accelerometer_reads_gravity_in_the_body_frame(yaw, pitch, roll):
    q = Q.from_euler(roll, pitch, yaw)
    f = specific_force_frd(q, acceleration_ned(state(q=q), 0.3 * P.mass * P.g, P.mass, P.g), P.g)
    expected = Q.rotate_inverse(q, (0.0, 0.0, -P.g))
    assert f == pytest.approx(expected, abs=1e-12)


@settings(max_examples=50)
@given(angles, angles, angles, st.floats(0.0, 80.0))
def test_that_in_the_air_the_accelerometer_reads_only_the_thrust_along_body_minus_z(yaw, pitch, roll, thrust):
    """No drag in the model: the specific force is -T/m e3 whatever the attitude (eq. 7)."""
    q = Q.from_euler(roll, pitch, yaw)
    f = specific_force_frd(q, acceleration_ned(state(pos=(0, 0, -10.0), q=q), thrust, P.mass, P.g), P.g)
    assert f == pytest.approx((0.0, 0.0, -thrust / P.mass), abs=1e-9)


def test_that_free_fall_reads_zero_and_liftoff_from_the_ground_reads_the_thrust():
    assert specific_force_frd(Q.IDENTITY, acceleration_ned(state(pos=(0, 0, -5.0)), 0.0, P.mass, P.g),
                              P.g) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    thrust = 1.5 * P.mass * P.g  # on the ground, but pushing up harder than gravity: airborne dynamics
    assert acceleration_ned(state(), thrust, P.mass, P.g) == pytest.approx((0.0, 0.0, -0.5 * P.g))


def test_that_the_acceleration_matches_a_finite_difference_of_the_simulated_velocity():
    q = Q.from_euler(0.2, -0.1, 0.7)
    s = (500.0, 520.0, 480.0, 510.0)
    sim = Simulator(actuators="motors", state=state(pos=(0, 0, -20.0), q=q, v=(1.0, -2.0, 0.5), w=(0.1, 0.2, -0.1), s=s))
    u = tuple(v / P.s_max for v in s)  # hold the rotor speeds
    h = 1e-3
    x0 = sim.x
    x1 = sim.step(u, 1)
    x2 = sim.step(u, 1)
    fd = tuple((b - a) / (2 * h) for a, b in zip(x0[7:10], x2[7:10]))
    thrust = rotor_wrench(*x1[13:17], P)[0]
    assert acceleration_ned(x1, thrust, P.mass, P.g) == pytest.approx(fd, abs=1e-5)


def test_that_the_magnetometer_sees_the_ned_field_rotated_into_the_body():
    bn, be, bd = MAG_FIELD_NED_GAUSS
    assert magnetic_field_frd(Q.IDENTITY) == pytest.approx((bn, be, bd))
    # yawed 90 deg east: body x points east, body y points south
    assert magnetic_field_frd(Q.from_euler(0.0, 0.0, math.pi / 2)) == pytest.approx((be, -bn, bd), abs=1e-12)
    # rolled 180 deg: body y west, body z up
    assert magnetic_field_frd(Q.from_euler(math.pi, 0.0, 0.0)) == pytest.approx((bn, -be, -bd), abs=1e-12)


@given(angles, angles, angles)
def test_that_the_field_magnitude_does_not_depend_on_attitude(yaw, pitch, roll):
    m = magnetic_field_frd(Q.from_euler(roll, pitch, yaw))
    assert math.hypot(*m) == pytest.approx(math.hypot(*MAG_FIELD_NED_GAUSS), rel=1e-12)


@pytest.mark.parametrize("alt_m, p_hpa, t_c", [
    (0.0, 1013.25, 15.0),
    (1000.0, 898.75, 8.5),      # ICAO standard atmosphere, geopotential altitude
    (5000.0, 540.20, -17.5),
    (11000.0, 226.32, -56.5),
])
def test_that_the_barometer_follows_the_standard_atmosphere(alt_m, p_hpa, t_c):
    assert isa_pressure_hpa(alt_m) == pytest.approx(p_hpa, abs=0.02)
    assert isa_temperature_c(alt_m) == pytest.approx(t_c, abs=1e-9)
    assert isa_altitude_m(isa_pressure_hpa(alt_m)) == pytest.approx(alt_m, abs=1e-6)


def test_that_noise_is_seeded_and_has_the_declared_spread():
    clean = ImuSample((0.0, 0.0, -9.81), (0.0, 0.0, 0.0), MAG_FIELD_NED_GAUSS, 955.0, 488.0, 11.8)
    a, b, c = SensorNoise(3), SensorNoise(3), SensorNoise(4)
    ra = [a.imu(clean) for _ in range(2000)]
    assert ra == [b.imu(clean) for _ in range(2000)]
    assert ra[0] != c.imu(clean)
    xs = [r.acc_frd_m_s2[0] for r in ra]
    assert statistics.fmean(xs) == pytest.approx(0.0, abs=4 * a.sigmas.acc_m_s2 / math.sqrt(len(xs)))
    assert statistics.stdev(xs) == pytest.approx(a.sigmas.acc_m_s2, rel=0.1)
    # the baro altitude stays consistent with the noisy pressure
    assert all(r.pressure_alt_m == pytest.approx(isa_altitude_m(r.abs_pressure_hpa)) for r in ra[:50])

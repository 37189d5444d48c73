"""Orbit mode (PX4's FlightTaskOrbit rules) flown in closed loop on the in-process plant:
radius sign = direction, the yaw behaviours, the radius held on the paper's circle, and the
DO_ORBIT parameters read as PX4 reads them."""
from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
from _autopilot_rig import Rig

from mavreact.estimation.state import LocalFrame
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.navigator.orbit import (
    Orbit,
    OrbitYaw,
    orbit_execution_status,
    orbit_from_command,
    start_orbit,
)
from sitl.geodesy import DEFAULT_HOME, Home
from sitl.quaternion import to_euler

CENTRE = (15.0, 0.0, -8.0)


def _flying_rig() -> Rig:
    rig = Rig()
    rig.run(0.05)
    rig.ap.arm(False, True)
    rig.ap.takeoff(5.0)
    assert rig.run(20, until=lambda r: r.ap.mode is FlightMode.HOLD)
    return rig


def _orbit(rig, radius_m, yaw=OrbitYaw.FRONT_TO_CENTRE, speed_m_s=2.0):
    assert start_orbit(rig.ap, Orbit(CENTRE, radius_m, speed_m_s, yaw))[0] is MavResult.ACCEPTED
    rig.run(rig.ap.plan.circle.t0_s + rig.ap.plan.circle.ramp_s + 3.0 - rig.ap.t_s)  # on the circle, cruising


def _bearing_from_centre(pos) -> float:
    return math.atan2(pos[1] - CENTRE[1], pos[0] - CENTRE[0])


@pytest.mark.parametrize("radius_m, clockwise", [(10.0, True), (-10.0, False)])
def test_that_the_radius_sign_is_the_direction_and_the_radius_is_held(radius_m, clockwise):
    rig = _flying_rig()
    _orbit(rig, radius_m)
    b0, radii = _bearing_from_centre(rig.pos), []
    rig.run(3, until=lambda r: radii.append(math.hypot(r.pos[0] - CENTRE[0], r.pos[1] - CENTRE[1])) and False)
    turned = (_bearing_from_centre(rig.pos) - b0 + math.pi) % (2 * math.pi) - math.pi
    assert (turned > 0) is clockwise  # bearing (from north, clockwise) grows going clockwise
    assert max(abs(r - 10.0) for r in radii) < 0.5
    assert math.hypot(rig.x[7], rig.x[8]) == pytest.approx(2.0, abs=0.15)
    assert rig.pos[2] == pytest.approx(CENTRE[2], abs=0.1)


def _yaw_error_to(rig, direction) -> float:
    yaw = to_euler(rig.x[3:7])[2]
    return abs((yaw - math.atan2(direction[1], direction[0]) + math.pi) % (2 * math.pi) - math.pi)


def test_that_front_to_centre_faces_the_centre():
    rig = _flying_rig()
    _orbit(rig, 10.0, OrbitYaw.FRONT_TO_CENTRE)
    assert _yaw_error_to(rig, (CENTRE[0] - rig.pos[0], CENTRE[1] - rig.pos[1])) < math.radians(5)


def test_that_front_tangent_faces_along_the_velocity():
    rig = _flying_rig()
    _orbit(rig, -10.0, OrbitYaw.FRONT_TANGENT)
    assert _yaw_error_to(rig, (rig.x[7], rig.x[8])) < math.radians(5)


def test_that_hold_initial_heading_keeps_the_heading_of_the_start():
    rig = _flying_rig()
    yaw0 = to_euler(rig.x[3:7])[2]
    _orbit(rig, 10.0, OrbitYaw.HOLD_INITIAL_HEADING)
    assert abs(to_euler(rig.x[3:7])[2] - yaw0) < math.radians(3)


def _vehicle(rig):
    home = Home(*DEFAULT_HOME)
    return SimpleNamespace(autopilot=rig.ap, estimator=SimpleNamespace(frame=LocalFrame(home)), origin=home,
                           rejected=0, state=rig.ap.state)


def test_that_do_orbit_parameters_are_read_as_px4_reads_them():
    rig = _flying_rig()
    v = _vehicle(rig)
    nan = math.nan
    orbit, _ = orbit_from_command(v, (nan, nan, nan, nan, nan, nan, nan))
    assert orbit.radius_m == 10.0 and orbit.yaw is OrbitYaw.FRONT_TO_CENTRE
    here = rig.ap.state.pos_ned_m
    assert orbit.centre_ned_m == pytest.approx((here[0] - 10.0, here[1], here[2]), abs=1e-9)  # on its north point
    lat, lon, _ = v.estimator.frame.to_geodetic((20.0, 5.0, 0.0))
    orbit, _ = orbit_from_command(v, (-7.0, 3.0, 3, nan, lat, lon, DEFAULT_HOME[2] + 12.0))
    assert orbit.radius_m == -7.0 and orbit.speed_m_s == 3.0 and orbit.yaw is OrbitYaw.FRONT_TANGENT
    assert orbit.centre_ned_m == pytest.approx((20.0, 5.0, -12.0), abs=1e-3)  # param7 AMSL
    assert orbit_from_command(v, (0.5, 1, 0, nan, nan, nan, nan))[0] is None  # below PX4's 1 m
    assert orbit_from_command(v, (10, 1, 9, nan, nan, nan, nan))[0] is None  # not a yaw behaviour


def test_that_orbit_is_refused_on_the_ground():
    rig = Rig()
    rig.run(0.05)
    assert start_orbit(rig.ap, Orbit(CENTRE, 10.0, 2.0, OrbitYaw.FRONT_TO_CENTRE))[0] is MavResult.DENIED


def test_that_orbit_execution_status_reports_the_signed_radius_and_centre_while_orbiting():
    rig = _flying_rig()
    v = _vehicle(rig)
    assert orbit_execution_status(v) is None
    start_orbit(rig.ap, Orbit(CENTRE, -10.0, 2.0, OrbitYaw.FRONT_TO_CENTRE))
    v.state = rig.ap.state
    msg = orbit_execution_status(v)
    lat, lon, alt = v.estimator.frame.to_geodetic(CENTRE)
    assert msg.radius == -10.0 and msg.frame == 0
    assert (msg.x, msg.y) == (round(lat * 1e7), round(lon * 1e7)) and msg.z == pytest.approx(alt, abs=1e-3)

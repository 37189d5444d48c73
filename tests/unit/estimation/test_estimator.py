"""The state the controller flies on: HIL_STATE_QUATERNION's integers back to SI NED, and
the float32 ODOMETRY refinement (accepted only when it is the same exchange and frame)."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from mavreact.estimation.state import Estimator, LocalFrame, refine_with_odometry, state_from_hil
from sitl.geodesy import DEFAULT_HOME, Home, geodetic_to_ned, ned_to_geodetic

HOME = Home(*DEFAULT_HOME)


def _hil(t_us, pos, vel, q=(1.0, 0.0, 0.0, 0.0), home=HOME):
    lat, lon, alt = ned_to_geodetic(*pos, home)
    return mavlink.MAVLink_hil_state_quaternion_message(
        t_us, list(q), 0.1, -0.2, 0.3, round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
        round(vel[0] * 100), round(vel[1] * 100), round(vel[2] * 100), 0, 0, 0, 0, 0)


def _odom(t_us, pos, vel, frame=1, child=1):
    return mavlink.MAVLink_odometry_message(t_us, frame, child, *pos, [1.0, 0.0, 0.0, 0.0], *vel, 0.1, -0.2, 0.3,
                                            [math.nan] * 21, [math.nan] * 21, 0, 0, 0)


def test_that_the_local_frame_matches_geodesy_exactly():
    f = LocalFrame(HOME)
    for pos in ((0.0, 0.0, 0.0), (123.4, -56.7, -10.0), (-2500.0, 3000.0, 5.0)):
        lat, lon, alt = ned_to_geodetic(*pos, HOME)
        assert max(abs(a - b) for a, b in zip(f.to_ned(lat, lon, alt), geodetic_to_ned(lat, lon, alt, HOME))) < 1e-9


def test_that_a_hil_state_comes_back_within_the_wire_resolution():
    s = state_from_hil(_hil(4000, (5.0, 5.0, -10.0), (0.5, -0.25, 1.0), (0.0, 0.0, 0.0, 2.0)), LocalFrame(HOME))
    assert s.time_usec == 4000 and s.t_s == 0.004
    assert max(abs(a - b) for a, b in zip(s.pos_ned_m, (5.0, 5.0, -10.0))) < 0.006  # half a degE7 ~ 5.6 mm
    assert s.vel_ned_m_s == (0.5, -0.25, 1.0)
    assert s.q == (0.0, 0.0, 0.0, 1.0)  # renormalised
    assert max(abs(a - b) for a, b in zip(s.omega_b_rad_s, (0.1, -0.2, 0.3))) < 1e-7


def test_that_odometry_of_the_same_exchange_refines_position_and_velocity():
    e = Estimator(HOME)
    pos, vel = (5.001234, 4.998765, -9.999876), (0.01234, -0.00567, 0.0)
    s = e.update(_hil(8000, pos, vel), _odom(8000, pos, vel))
    assert max(abs(a - b) for a, b in zip(s.pos_ned_m, pos)) < 1e-6
    assert max(abs(a - b) for a, b in zip(s.vel_ned_m_s, vel)) < 1e-7


def test_that_odometry_of_another_time_frame_or_origin_is_ignored():
    frame = LocalFrame(HOME)
    pos, vel = (1.0, 2.0, -3.0), (0.0, 0.0, 0.0)
    s = state_from_hil(_hil(8000, pos, vel), frame)
    assert refine_with_odometry(s, _odom(4000, pos, vel)) is None
    assert refine_with_odometry(s, _odom(8000, pos, vel, child=12)) is None  # body-frame velocity
    assert refine_with_odometry(s, _odom(8000, (pos[0] + 3.0, pos[1], pos[2]), vel)) is None  # other origin

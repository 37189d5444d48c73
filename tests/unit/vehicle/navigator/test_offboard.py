"""Offboard mode against PX4's rules: the set-point acceptance (one set-point younger than
COM_OF_LOSS_T, as MAVSDK's start sequence needs), the frames, the PX4 caps on a 50 m step, and
attitude / body-rate / acceleration set-points flown in closed loop on the in-process plant."""
from __future__ import annotations

import math
import random

import pytest
from _autopilot_rig import Rig
from pymavlink.dialects.v20 import common as mavlink

from mavreact.control.attitude import AttitudeTarget, max_thrust_n
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.navigator.offboard import accepts, to_local
from mavreact.vehicle.navigator.shaper import MotionCaps, ReferenceShaper
from sitl.quaternion import from_euler, to_euler


def test_that_one_recent_set_point_is_accepted_and_an_old_one_is_not():
    assert accepts(10.0, 10.0, 1.0) and accepts(10.0, 10.999, 1.0)
    assert not accepts(10.0, 11.0, 1.0) and not accepts(None, 10.0, 1.0)


def test_that_mavsdks_start_sequence_is_accepted_20_times_of_20():
    """MAVSDK's ``offboard.start()``: one set-point, the mode switch 0-10 ms later, then 20 Hz."""
    rng = random.Random(15)
    rig = Rig()
    rig.run(0.05)
    results = []
    for n in range(20):
        wall = 1000.0 + 10.0 * n
        rig.ap.set_mode(FlightMode.HOLD, wall)
        rig.ap.offboard_setpoint((0.0, 0.0, 0.0), None, None, 0.0, wall)
        results.append(rig.ap.set_mode(FlightMode.OFFBOARD, wall + rng.uniform(0.0, 0.010))[0])
    assert results == [MavResult.ACCEPTED] * 20


def test_that_the_stream_keeps_offboard_and_its_loss_falls_back_to_hold():
    rig = Rig()
    rig.run(0.05)
    loss = rig.params["COM_OF_LOSS_T"]
    for k in range(10):
        rig.ap.offboard_setpoint(None, (0.0, 0.0, 0.0), None, None, 0.05 * k)
    assert rig.ap.set_mode(FlightMode.OFFBOARD, 0.45)[0] is MavResult.ACCEPTED
    rig.ap.tick_wall(0.45 + loss - 0.01)
    assert rig.ap.mode is FlightMode.OFFBOARD
    rig.ap.tick_wall(0.45 + loss + 0.01)
    assert rig.ap.mode is FlightMode.HOLD


@pytest.mark.parametrize("frame, pos, vel, want_pos, want_vel", [
    (mavlink.MAV_FRAME_LOCAL_NED, (1, 2, -3), (1, 0, 0), (1, 2, -3), (1, 0, 0)),
    (mavlink.MAV_FRAME_LOCAL_OFFSET_NED, (1, 2, -3), (1, 0, 0), (11, 22, -8), (1, 0, 0)),
    (mavlink.MAV_FRAME_BODY_NED, (1, 2, -3), (1, 0, 0.5), None, (0, 1, 0.5)),  # position ignored (PX4)
    (mavlink.MAV_FRAME_BODY_FRD, None, (0, 1, 0), None, (-1, 0, 0)),
    (mavlink.MAV_FRAME_BODY_OFFSET_NED, (2, 0, -1), (1, 0, 0), (10, 22, -6), (0, 1, 0)),
])
def test_that_set_points_in_each_frame_become_local_ned(frame, pos, vel, want_pos, want_vel):
    p, v, _ = to_local(frame, pos, vel, None, (10.0, 20.0, -5.0), math.pi / 2)  # facing east
    if want_pos is None:
        assert p is None
    else:
        assert p == pytest.approx(want_pos, abs=1e-9)
    assert v == pytest.approx(want_vel, abs=1e-9)


def test_that_a_global_frame_is_refused():
    with pytest.raises(ValueError, match="frame"):
        to_local(mavlink.MAV_FRAME_GLOBAL_INT, (1, 2, 3), None, None, (0, 0, 0), 0.0)


@pytest.mark.parametrize("step_m", [50.0, 150.0])
def test_that_the_shaped_reference_of_a_step_keeps_px4s_caps_and_stops_on_the_point(step_m):
    caps = MotionCaps()
    s = ReferenceShaper()
    s.reset((0.0, 0.0, -10.0), t_s=0.0)
    peak_v = peak_a = peak_n = 0.0
    for k in range(1, 8000):
        p, v, a = s.step(k * 0.005, caps, (step_m, 0.0, -10.0))
        peak_v, peak_a, peak_n = max(peak_v, math.hypot(v[0], v[1])), max(peak_a, math.hypot(a[0], a[1])), max(peak_n, p[0])
    assert peak_v <= caps.v_xy_m_s + 1e-9
    if step_m > 100.0:
        assert peak_v == pytest.approx(caps.v_xy_m_s, abs=1e-6)  # a long step cruises at MPC_XY_VEL_MAX
    assert peak_a <= caps.a_xy_m_s2 + 1e-6 and peak_n <= step_m + 1e-3
    assert p == pytest.approx((step_m, 0.0, -10.0), abs=1e-3)


def _climb_to(rig, z_m: float, wall0: float = 0.0) -> float:
    rig.run(0.05)
    rig.ap.offboard_setpoint((0.0, 0.0, z_m), None, None, None, wall0)
    assert rig.ap.set_mode(FlightMode.OFFBOARD, wall0)[0] is MavResult.ACCEPTED
    rig.ap.arm(False, True)
    rig.run(15)
    assert rig.pos[2] == pytest.approx(z_m, abs=0.1)
    return wall0


def test_that_a_50_m_offboard_step_flies_within_the_caps_without_overshoot_or_altitude_swing():
    rig = Rig()
    _climb_to(rig, -10.0)
    rig.ap.offboard_setpoint((50.0, 0.0, -10.0), None, None, None, 1.0)
    peak_v, peak_n, z_lo, z_hi = 0.0, 0.0, math.inf, -math.inf

    def watch(r):
        nonlocal peak_v, peak_n, z_lo, z_hi
        peak_v = max(peak_v, math.hypot(r.x[7], r.x[8]))
        peak_n = max(peak_n, r.pos[0])
        z_lo, z_hi = min(z_lo, r.pos[2]), max(z_hi, r.pos[2])
        return False

    rig.run(20, until=watch)
    assert peak_v <= rig.params["MPC_XY_VEL_MAX"] + 0.3
    assert peak_n - 50.0 < 0.3 and abs(rig.pos[0] - 50.0) < 0.1
    assert z_hi - z_lo < 0.5


def test_that_a_position_set_point_with_velocity_feed_forward_settles_as_px4s_p_law_does():
    """v_sp = MPC_XY_P e + v_ff: it rests where the P term cancels the feed-forward."""
    rig = Rig()
    _climb_to(rig, -10.0)
    rig.ap.offboard_setpoint((20.0, 0.0, -10.0), (1.0, 0.0, 0.0), None, None, 1.0)
    rig.run(20)
    assert rig.pos[0] == pytest.approx(20.0 + 1.0 / rig.params["MPC_XY_P"], abs=0.1)


def test_that_a_body_frame_velocity_with_yaw_rate_turns_and_flies_forward():
    rig = Rig()
    _climb_to(rig, -5.0)
    rig.ap.offboard_setpoint(None, (0.0, 0.0, 0.0), None, None, 1.0, yaw_rate_rad_s=math.radians(30))
    rig.run(3)  # 90 degrees at 30 deg/s
    yaw = to_euler(rig.x[3:7])[2]
    assert abs(rig.x[12] - math.radians(30)) < 0.05 or abs(yaw - math.pi / 2) < 0.2
    rig.ap.offboard_setpoint(None, (0.0, 0.0, 0.0), None, None, 4.0, yaw_rate_rad_s=0.0)
    rig.run(2)
    yaw = to_euler(rig.x[3:7])[2]
    _, vel, _ = to_local(mavlink.MAV_FRAME_BODY_NED, None, (2.0, 0.0, 0.0), None, rig.pos, yaw)
    rig.ap.offboard_setpoint(None, vel, None, None, 6.0, yaw_rate_rad_s=0.0)
    rig.run(4)
    speed = math.hypot(rig.x[7], rig.x[8])
    assert speed == pytest.approx(2.0, abs=0.1)
    assert math.atan2(rig.x[8], rig.x[7]) == pytest.approx(yaw, abs=0.1)  # along the nose


def test_that_an_attitude_set_point_with_hover_thrust_tilts_to_the_asked_roll():
    rig = Rig()
    _climb_to(rig, -10.0)
    hover = rig.params.mass_kg * 9.81
    q_d = from_euler(math.radians(15), 0.0, 0.0)
    rig.ap.offboard_attitude(AttitudeTarget(q_d, None, hover / math.cos(math.radians(15))), 1.0)
    rig.run(2)
    roll, pitch, _ = to_euler(rig.x[3:7])
    assert roll == pytest.approx(math.radians(15), abs=math.radians(1.5)) and abs(pitch) < math.radians(1.5)
    assert rig.x[8] > 0.5  # rolled right: accelerating east


def test_that_normalised_thrust_maps_to_the_rotors_full_thrust():
    rig = Rig()
    assert max_thrust_n(rig.params.mixer_geometry) == pytest.approx(4 * 3.3e-5 * 800.0 ** 2)


def test_that_a_body_rate_set_point_is_tracked():
    rig = Rig()
    _climb_to(rig, -10.0)
    rig.ap.offboard_attitude(AttitudeTarget(None, (0.0, 0.0, 0.8), rig.params.mass_kg * 9.81), 1.0)
    rig.run(2)
    assert rig.x[12] == pytest.approx(0.8, abs=0.05)


def test_that_an_acceleration_set_point_accelerates_the_vehicle():
    rig = Rig()
    _climb_to(rig, -10.0)
    rig.ap.offboard_setpoint(None, None, (1.0, 0.0, 0.0), None, 1.0)
    rig.run(1)
    v0 = rig.x[7]
    rig.run(2)
    assert (rig.x[7] - v0) / 2.0 == pytest.approx(1.0, abs=0.15)

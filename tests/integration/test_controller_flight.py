"""End to end: arm, take off to 10 m, hold, land, auto-disarm, through the real sitl and
controller processes at --speed max, driven by a pymavlink ground station."""
from __future__ import annotations

import math

import pytest
from conftest import allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, euler_of, start_pair

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_that_a_vehicle_takes_off_holds_lands_and_disarms(processes):
    i = allocate_instance()
    start_pair(processes, i)
    c = Client(i)
    try:
        hb = c.connect()
        # HEARTBEAT as PX4 sends it
        assert (hb.type, hb.autopilot, hb.get_srcSystem(), hb.get_srcComponent()) == (
            M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 1 + i % 255, 1)
        assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        c.wait_type("HEARTBEAT", 10, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert c.mode() == "LOITER"

        home = c.wait_type("HOME_POSITION", 10)
        home_alt_m = home.altitude / 1000.0
        # PX4's NAV_TAKEOFF: param7 is AMSL
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, home_alt_m + 10.0) == M.MAV_RESULT_ACCEPTED
        c.wait_type("HEARTBEAT", 5, lambda m: mavutil.mode_string_v10(m) == "TAKEOFF")
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        c.wait_type("HEARTBEAT", 5, lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and m.system_status == M.MAV_STATE_ACTIVE)

        # climbs to 10 m, then holds (PX4 switches takeoff -> hold/loiter)
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -9.8)
        c.wait_type("HEARTBEAT", 30, lambda m: mavutil.mode_string_v10(m) == "LOITER")
        c.wait_type("EXTENDED_SYS_STATE", 5, lambda m: m.landed_state == M.MAV_LANDED_STATE_IN_AIR)
        start = c.wait_type("LOCAL_POSITION_NED", 5)
        hold = []
        while True:
            m = c.wait_type("LOCAL_POSITION_NED", 10)
            hold.append(m)
            if m.time_boot_ms - start.time_boot_ms > 5000:  # 5 s of sim time
                break
        assert all(abs(m.z + 10.0) < 0.1 and math.hypot(m.x, m.y) < 0.1 for m in hold)
        assert all(math.sqrt(m.vx ** 2 + m.vy ** 2 + m.vz ** 2) < 0.1 for m in hold)

        # the other position streams agree with LOCAL_POSITION_NED
        g = c.wait_type("GLOBAL_POSITION_INT", 5)
        assert abs(g.relative_alt / 1000.0 - 10.0) < 0.1
        assert abs(g.alt / 1000.0 - (home_alt_m + 10.0)) < 0.1
        assert abs(g.lat - home.latitude) < 20 and abs(g.lon - home.longitude) < 20  # < 2 m
        att = c.wait_type("ATTITUDE", 5)
        aq = c.wait_type("ATTITUDE_QUATERNION", 5, lambda m: m.time_boot_ms == att.time_boot_ms)
        for got, want in zip((att.roll, att.pitch, att.yaw), euler_of((aq.q1, aq.q2, aq.q3, aq.q4))):
            assert abs(got - want) < 1e-5
        assert abs(att.roll) < 0.02 and abs(att.pitch) < 0.02
        servo = c.wait_type("SERVO_OUTPUT_RAW", 5)
        outs = [servo.servo1_raw, servo.servo2_raw, servo.servo3_raw, servo.servo4_raw]
        # hover: 4 c_T σ² = m g with the paper quad's rotor data -> u = σ/σ_max
        u_hover = math.sqrt(4.34 * 9.81 / (4 * 3.3e-5)) / 800.0
        assert all(abs((pwm - 1000) / 1000.0 - u_hover) < 0.01 for pwm in outs)

        # land, touchdown, auto-disarm
        assert c.command(M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
        c.wait_type("HEARTBEAT", 5, lambda m: mavutil.mode_string_v10(m) == "LAND")
        c.wait_type("EXTENDED_SYS_STATE", 60, lambda m: m.landed_state == M.MAV_LANDED_STATE_ON_GROUND)
        c.wait_type("HEARTBEAT", 30, lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        final = c.wait_type("LOCAL_POSITION_NED", 5)
        assert abs(final.z) < 0.05 and math.hypot(final.x, final.y) < 0.1
        descents = [m.vz for m in c.log if m.get_type() == "LOCAL_POSITION_NED" and m.vz > 0.05]
        assert descents and max(descents) < 0.7 * 1.2  # MPC_LAND_SPEED with a little overshoot
        texts = [m.text for m in c.log if m.get_type() == "STATUSTEXT"]
        assert "landed" in texts and any(t.startswith("disarmed") for t in texts)
    finally:
        c.close()

"""Failsafes through the real processes: ground-station heartbeat loss during a mission starts
a return after COM_DL_LOSS_T wall seconds (0 disables it); a dead simulator is reported
(CRITICAL, STATUSTEXT) and a restarted one recovers. (Offboard set-point loss -> hold is in
test_controller_ground.py.)"""
from __future__ import annotations

import math
import signal
import time

import pytest
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

from mavreact.mission.items import NAV_LOITER_TIME, NAV_TAKEOFF, MissionItem
from mavreact.mission.wire import item_to_message

M = mavutil.mavlink
HOME_E7 = (473977420, 85455940)
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _upload(c: Client, items) -> int:
    c.drain()
    c.mav.mission_count_send(c.sysid, 1, len(items), 0)
    while True:
        m = c.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 10, "upload")
        if m.get_type() == "MISSION_ACK":
            return m.type
        c.mav.send(item_to_message(items[m.seq], c.sysid, 1))


def _silent(c: Client, seconds: float, pred=None):
    """Read for ``seconds`` without sending a heartbeat; returns the first message matching
    ``pred`` (then stops), else None."""
    c._next_hb = math.inf
    try:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            m = c.pump()
            if m is not None and pred is not None and pred(m):
                return m
        return None
    finally:
        c._next_hb = 0.0


def _autopilot_heartbeat(m) -> bool:
    """The autopilot's HEARTBEAT (compid 1); the camera component (compid 100) beats too."""
    return m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1


def _mode_is(name):
    return lambda m: _autopilot_heartbeat(m) and mavutil.mode_string_v10(m) == name


def test_that_heartbeat_loss_in_a_mission_returns_and_zero_disables_it(processes, instance):
    start_pair(processes, instance)
    c = Client(instance)
    try:
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=HOME_E7[0], y=HOME_E7[1], z=5.0),
                 MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_LOITER_TIME, param1=3600.0,
                             x=HOME_E7[0], y=HOME_E7[1], z=5.0)]
        assert _upload(c, items) == M.MAV_MISSION_ACCEPTED
        assert c.set_param("COM_DL_LOSS_T", 1.0).param_value == 1.0
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 100_000) == 0  # 10 Hz
        assert c.set_mode("MISSION") == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        c.wait_type("LOCAL_POSITION_NED", 30, lambda m: m.z < -4.0)
        c.wait(_mode_is("MISSION"), 5, "MISSION mode in the air")

        # COM_DL_LOSS_T = 0: two silent seconds change nothing
        assert c.set_param("COM_DL_LOSS_T", 0.0).param_value == 0.0
        assert _silent(c, 2.0, lambda m: _autopilot_heartbeat(m) and mavutil.mode_string_v10(m) != "MISSION") is None

        # COM_DL_LOSS_T = 1 s: the return starts after one silent second, not before
        assert c.set_param("COM_DL_LOSS_T", 1.0).param_value == 1.0
        t0 = time.monotonic()
        lost = _silent(c, 5.0, lambda m: m.get_type() == "STATUSTEXT" and "data link lost" in m.text)
        assert lost is not None and lost.severity <= M.MAV_SEVERITY_CRITICAL
        assert 0.9 < time.monotonic() - t0 < 2.0
        rtl = _silent(c, 3.0, _mode_is("RTL"))
        assert rtl is not None and rtl.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        # the heartbeat again: regained, and the vehicle keeps returning (as PX4)
        start = len(c.log)
        c.since(start, "STATUSTEXT", 5, lambda m: "data link regained" in m.text)
        assert mavutil.mode_string_v10(c.wait_type("HEARTBEAT", 2)) == "RTL"
    finally:
        c.close()


def test_that_a_dead_simulator_is_critical_and_a_restarted_one_recovers(processes, instance):
    sim, _ = start_pair(processes, instance)
    c = Client(instance)
    try:
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 100_000) == 0
        start = len(c.log)
        sim.send_signal(signal.SIGKILL)
        sim.wait(timeout=5)
        c.since(start, "STATUSTEXT", 5, lambda m: "no vehicle state" in m.text and m.severity <= 2)
        c.wait_type("HEARTBEAT", 5, lambda m: m.system_status == M.MAV_STATE_CRITICAL)
        status = c.wait_type("SYS_STATUS", 5)
        # nothing healthy without the sim, but the geofence bit: no state is no breach (MAVProxy
        # announces "fence breach" whenever that bit is low)
        assert status.onboard_control_sensors_health & ~M.MAV_SYS_STATUS_GEOFENCE == 0
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_TEMPORARILY_REJECTED  # no sim: cannot move
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == M.MAV_RESULT_TEMPORARILY_REJECTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED  # disarming is always possible
        quiet = len(c.log)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            c.pump(0.05)
        stale = {m.get_type() for m in c.log[quiet:]} & {"LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT"}
        assert not stale, f"a stale state reported as fresh: {stale}"
        processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
        start = len(c.log)
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        c.since(start, "STATUSTEXT", 5, lambda m: "regained" in m.text)
        assert c.wait_type("SYS_STATUS", 5).onboard_control_sensors_health != 0
        pos = c.wait_type("LOCAL_POSITION_NED", 5)
        assert abs(pos.z) < 0.1  # the new simulator's vehicle, at rest on the ground
    finally:
        c.close()

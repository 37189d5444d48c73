"""The controller's ground link: commands and their result codes, parameters, telemetry
rates, AUTOPILOT_VERSION, offboard, and bad input (one sitl + controller pair for the module)."""
from __future__ import annotations

import math
import os
import socket
import time

import pytest
from pymavlink import mavutil
from vehicle_helpers import standby_vehicle

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    yield from standby_vehicle(tmp_path_factory, "ground")


def test_that_an_unknown_command_is_unsupported(vehicle):
    assert vehicle.command(31999) == M.MAV_RESULT_UNSUPPORTED
    assert vehicle.command_int(31999, M.MAV_FRAME_GLOBAL) == M.MAV_RESULT_UNSUPPORTED


def test_that_modes_needing_rc_are_denied_and_px4_auto_modes_accepted(vehicle):
    assert vehicle.set_mode("POSCTL") == M.MAV_RESULT_DENIED
    assert vehicle.set_mode("MISSION") == M.MAV_RESULT_ACCEPTED
    vehicle.wait_type("HEARTBEAT", 5, lambda m: mavutil.mode_string_v10(m) == "MISSION")
    assert vehicle.set_mode("LOITER") == M.MAV_RESULT_ACCEPTED
    vehicle.wait_type("HEARTBEAT", 5, lambda m: mavutil.mode_string_v10(m) == "LOITER")


def test_that_autopilot_version_reports_the_capabilities(vehicle):
    start = len(vehicle.log)
    assert vehicle.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == M.MAV_RESULT_ACCEPTED
    av = vehicle.since(start, "AUTOPILOT_VERSION")
    for bit in (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT, M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT, M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
                M.MAV_PROTOCOL_CAPABILITY_MAVLINK2, M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
                M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE, M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
                M.MAV_PROTOCOL_CAPABILITY_FTP):
        assert av.capabilities & bit, bit  # as PX4 announces them (integers byte-wise, fence and rally missions, FTP)
    start = len(vehicle.log)
    assert vehicle.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION) == M.MAV_RESULT_ACCEPTED
    vehicle.since(start, "HOME_POSITION")


def _rate(c, name: str, seconds: float) -> float:
    c.conn.recv_match(blocking=False)
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < seconds:
        m = c.pump()
        if m is not None and m.get_type() == name:
            n += 1
    return n / seconds


def test_that_message_intervals_are_honoured_and_changeable(vehicle):
    assert 35 < _rate(vehicle, "ATTITUDE", 1.0) < 60  # default 50 Hz
    assert vehicle.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 200_000) == M.MAV_RESULT_ACCEPTED
    assert 3 < _rate(vehicle, "ATTITUDE", 1.5) < 6.5
    assert vehicle.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1) == M.MAV_RESULT_ACCEPTED
    time.sleep(0.1)
    assert _rate(vehicle, "ATTITUDE", 0.5) == 0
    assert vehicle.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0) == M.MAV_RESULT_ACCEPTED
    assert _rate(vehicle, "ATTITUDE", 1.0) > 35
    assert vehicle.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 99999, 1000) == M.MAV_RESULT_UNSUPPORTED


def test_that_parameters_list_read_set_and_refuse_out_of_range(vehicle):
    c = vehicle
    c.mav.param_request_list_send(c.sysid, 1)
    seen = {}
    while True:
        m = c.wait_type("PARAM_VALUE", 5)
        seen[m.param_index] = m
        if len(seen) == m.param_count:
            break
    names = {m.param_id for m in seen.values()}
    assert {"RCT_KP", "RCT_KD", "RCT_KW", "RCT_ALPHA", "RCT_DELTA", "RCT_KF", "RCT_THR_LAW", "RCT_SAT",
            "MPC_XY_CRUISE", "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "COM_OF_LOSS_T"} <= names
    by_name = {m.param_id: m for m in seen.values()}
    assert by_name["RCT_KP"].param_value == 2.0 and by_name["RCT_ALPHA"].param_value == 5.0
    assert c.set_param("RCT_KP", 2.5).param_value == 2.5
    start = len(c.log)
    refused = c.set_param("RCT_KP", -1.0)
    assert refused.param_value == 2.5  # the old value
    c.since(start, "STATUSTEXT", 5, lambda m: "RCT_KP" in m.text)
    c.mav.param_request_read_send(c.sysid, 1, b"RCT_KP", -1)
    assert c.wait_type("PARAM_VALUE", 5, lambda m: m.param_id == "RCT_KP").param_value == 2.5
    assert c.set_param("RCT_KP", 2.0).param_value == 2.0


def test_that_arming_without_offboard_stream_cannot_enter_offboard_and_a_stream_flies_it(vehicle):
    c = vehicle
    assert c.set_mode("OFFBOARD") == M.MAV_RESULT_DENIED
    mask = 0b110111111000  # position only
    t_end = time.monotonic() + 0.4
    while time.monotonic() < t_end:
        c.mav.set_position_target_local_ned_send(0, c.sysid, 1, M.MAV_FRAME_LOCAL_NED, mask, 0, 0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)
        c.pump(0.05)
    assert c.set_mode("OFFBOARD") == M.MAV_RESULT_ACCEPTED
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + 30
    reached = False
    while time.monotonic() < deadline and not reached:
        c.mav.set_position_target_local_ned_send(0, c.sysid, 1, M.MAV_FRAME_LOCAL_NED, mask, 0, 0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)
        end = time.monotonic() + 0.05
        while time.monotonic() < end:
            m = c.pump(0.01)
            if m is not None and m.get_type() == "LOCAL_POSITION_NED" and abs(m.z + 2.0) < 0.05:
                reached = True
    assert reached
    # NaN set-point: refused, the vehicle keeps the last good one
    c.mav.set_position_target_local_ned_send(0, c.sysid, 1, M.MAV_FRAME_LOCAL_NED, mask, math.nan, 0, -50, 0, 0, 0, 0, 0, 0, 0, 0)
    # the stream stops: back to hold (COM_OF_LOSS_T = 0.5 s of wall time)
    c.wait_type("HEARTBEAT", 5, lambda m: mavutil.mode_string_v10(m) == "LOITER")
    pos = c.wait_type("LOCAL_POSITION_NED", 5)
    assert abs(pos.z + 2.0) < 0.2 and math.isfinite(pos.x)
    assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_DENIED  # in the air
    assert c.command(M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
    c.wait_type("HEARTBEAT", 60, lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def test_that_garbage_on_the_ground_port_is_counted_and_changes_nothing(vehicle):
    c = vehicle
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        before = c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == "RX_BAD").value
        dropped = c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == "RX_DROP").value
        start = len(c.log)
        rnd = os.urandom(2000)
        for k in range(50):
            s.sendto(rnd[k * 40:(k + 1) * 40], ("127.0.0.1", 18570 + c.instance))
        good = c.mav.command_long_encode(c.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(c.mav)
        corrupt = bytearray(good)
        corrupt[-1] ^= 0xFF
        s.sendto(bytes(corrupt), ("127.0.0.1", 18570 + c.instance))
        s.sendto(good[:10], ("127.0.0.1", 18570 + c.instance))
        time.sleep(0.3)
        after = c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == "RX_BAD" and m.value > before)
        dropped_after = c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == "RX_DROP").value
        # every garbage datagram counted, as bad or as dropped over a loop turn's budget
        assert (after.value - before) + (dropped_after - dropped) >= 50
        assert c.since(start, "SYS_STATUS", 5, lambda m: m.errors_comm > 0).errors_comm <= 100  # a rate per second
        hb = c.wait_type("HEARTBEAT", 5)
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # the corrupted arm did nothing
        assert c.command(31999) == M.MAV_RESULT_UNSUPPORTED  # still answering
    finally:
        s.close()

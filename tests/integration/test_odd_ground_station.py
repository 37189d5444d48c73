"""A ground station nobody on the team wrote: odd but legal requests (or plausibly buggy ones)
against one real sitl + controller pair, each answered as PX4's mavlink module answers it
(mavlink_receiver.cpp, mavlink_mission.cpp) or, where PX4 is silent or worse, with an answer
that keeps every other ground station working."""
from __future__ import annotations

import math
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2
from vehicle_helpers import Client, standby_vehicle, start_pair

M = mavutil.mavlink
pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    yield from standby_vehicle(tmp_path_factory, "odd_gcs")


def _beats(c: Client, seconds: float) -> int:
    c.drain()
    n, end = 0, time.monotonic() + seconds
    while time.monotonic() < end:
        m = c.pump()
        n += m is not None and m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
    return n


def test_that_the_heartbeat_cannot_be_stopped_or_slowed_by_set_message_interval(vehicle):
    c = vehicle
    # PX4 refuses any HEARTBEAT interval (FAILED); before, -1 was ACCEPTED and the autopilot went
    # silent on every link, so every ground station declared the vehicle lost
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, -1) == M.MAV_RESULT_FAILED
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 10_000_000) == M.MAV_RESULT_FAILED
    assert _beats(c, 2.5) >= 2
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 0) == M.MAV_RESULT_ACCEPTED


def test_that_a_huge_interval_is_reported_by_get_message_interval(vehicle):
    c = vehicle
    # 1e12 us does not fit MESSAGE_INTERVAL's int32: before, the answer was dropped unsent
    # after an ACCEPTED ack; now the interval is capped at the longest MESSAGE_INTERVAL carries
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, 1e12) == M.MAV_RESULT_ACCEPTED
    try:
        start = len(c.log)
        assert c.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD) == M.MAV_RESULT_ACCEPTED
        got = c.since(start, "MESSAGE_INTERVAL", 3.0, lambda m: m.message_id == M.MAVLINK_MSG_ID_VFR_HUD)
        assert got.interval_us == 2**31 - 1
    finally:
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_VFR_HUD, 0) == M.MAV_RESULT_ACCEPTED



def test_that_get_message_interval_reports_a_payload_stream_set_message_interval_set(vehicle):
    c = vehicle
    status = mavlink2.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS  # the gimbal's stream
    assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, status, 500_000) == M.MAV_RESULT_ACCEPTED
    try:
        start = len(c.log)
        # before: UNSUPPORTED, for a stream whose interval had just been ACCEPTED
        assert c.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, status) == M.MAV_RESULT_ACCEPTED
        assert c.since(start, "MESSAGE_INTERVAL", 3.0, lambda m: m.message_id == status).interval_us == 500_000
    finally:
        assert c.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, status, 0) == M.MAV_RESULT_ACCEPTED


def _upload_requests(c: Client, count: int) -> None:
    c.drain()
    c.mav.mission_count_send(c.sysid, 1, count, 0)


def _answer(c: Client, pred, timeout: float = 5.0):
    me = c.conn.mav.srcSystem
    return c.wait(lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
                  and m.target_system == me and pred(m), timeout, "a mission answer")


def _legacy_item(c: Client, seq: int):
    c.mav.mission_item_send(c.sysid, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_CMD_NAV_WAYPOINT, 0, 1,
                            0, 0, 0, 0, 47.397742 + 1e-4 * seq, 8.545594, 10.0, 0)


def test_that_a_second_ground_station_cannot_take_over_an_upload(vehicle):
    first, second = vehicle, Client(vehicle.instance, source_system=244)
    try:
        second.connect()
        _upload_requests(first, 2)
        assert _answer(first, lambda m: True).get_type() == "MISSION_REQUEST_INT"
        _legacy_item(first, 0)
        _answer(first, lambda m: m.get_type() != "MISSION_ACK" and m.seq == 1)
        _upload_requests(second, 3)  # before, it silently took the transfer over and the first hung
        ack = _answer(second, lambda m: m.get_type() == "MISSION_ACK")
        assert ack.type == M.MAV_MISSION_ERROR
        _legacy_item(first, 1)
        ack = _answer(first, lambda m: m.get_type() == "MISSION_ACK")
        assert ack.type == M.MAV_MISSION_ACCEPTED
    finally:
        second.close()


def test_that_a_client_without_mission_request_int_uploads_with_mission_request(vehicle):
    c = vehicle
    _upload_requests(c, 2)
    assert _answer(c, lambda m: True).get_type() == "MISSION_REQUEST_INT"
    # "I do not speak MISSION_REQUEST_INT": before, this cancelled the upload; PX4 asks again
    c.mav.mission_ack_send(c.sysid, 1, M.MAV_MISSION_UNSUPPORTED, 0)
    for seq in (0, 1):
        req = _answer(c, lambda m, s=seq: m.get_type() == "MISSION_ACK" or (m.get_type() == "MISSION_REQUEST"
                                                                            and m.seq == s))
        assert (req.get_type(), req.seq) == ("MISSION_REQUEST", seq)
        _legacy_item(c, seq)
    assert _answer(c, lambda m: m.get_type() == "MISSION_ACK").type == M.MAV_MISSION_ACCEPTED


def test_that_a_broadcast_command_is_refused_but_the_capabilities_question_answered(vehicle):
    c = vehicle
    c.drain()
    # target_system 0: before, it armed the vehicle (and would arm every vehicle behind a router)
    c.mav.command_long_send(0, 0, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = c.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM)
    assert ack.result == M.MAV_RESULT_FAILED
    c.mav.command_int_send(0, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 10)
    assert c.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_FAILED
    time.sleep(0.3)
    c.wait_type("HEARTBEAT", 3)
    assert not c.armed() and c.mode() != "TAKEOFF"
    # as PX4's evaluate_target_ok: the capabilities may be asked by broadcast, of any component
    for ts, tc in ((0, 0), (c.sysid, 42)):
        start = len(c.log)
        c.mav.command_long_send(ts, tc, M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = c.since(start, "COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        c.since(start, "AUTOPILOT_VERSION", 5)


def test_that_a_command_int_without_a_position_keeps_the_current_one(processes, instance):
    start_pair(processes, instance)
    c = Client(instance)
    try:
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0) == M.MAV_RESULT_ACCEPTED
        c.wait_type("HEARTBEAT", 30, lambda m: mavutil.mode_string_v10(m) == "LOITER")  # up: Hold
        here = c.wait_type("LOCAL_POSITION_NED", 5)
        home_amsl = c.wait_type("HOME_POSITION", 5).altitude / 1000.0
        # x = y = INT32_MAX: "no position" (QGroundControl's change of altitude): before, read as
        # 214.7 deg and DENIED "target out of range"; PX4 reads NaN, the current position
        none = 2**31 - 1
        assert c.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL, -1, 1, 0, math.nan, none, none,
                             home_amsl + 9.0) == M.MAV_RESULT_ACCEPTED
        there = c.wait_type("LOCAL_POSITION_NED", 30, lambda m: m.z < -8.5)
        assert math.hypot(there.x - here.x, there.y - here.y) < 1.0
        # NaN's bits sent as integers (0x7ff80000) are no position either: DENIED, as PX4
        nan_bits = 0x7FF80000
        assert c.command_int(M.MAV_CMD_DO_REPOSITION, M.MAV_FRAME_GLOBAL, -1, 1, 0, math.nan, nan_bits, nan_bits,
                             home_amsl + 9.0) == M.MAV_RESULT_DENIED
    finally:
        c.close()


def test_that_a_timesync_request_is_answered_with_the_vehicle_time(vehicle):
    c = vehicle
    c.drain()
    # MAVSDK and MAVROS estimate the clock offset so; PX4 (mavlink_timesync.cpp) answers, the
    # vehicle used to stay silent
    c.mav.timesync_send(0, 123_456_789)
    got = c.wait_type("TIMESYNC", 5, lambda m: m.ts1 == 123_456_789)
    boot_ms = c.wait_type("ATTITUDE", 5).time_boot_ms
    assert got.tc1 > 0 and abs(got.tc1 / 1e6 - boot_ms) < 2000  # ns of the time the telemetry is stamped with
    c.drain()
    c.mav.timesync_send(5, 42)  # an answer to a request the vehicle never sent: ignored
    with pytest.raises(AssertionError):
        c.wait_type("TIMESYNC", 1, lambda m: m.ts1 == 42)


def test_that_unsigned_heartbeats_do_not_hold_off_the_data_link_failsafe(processes, instance, tmp_path):
    from mavreact.ground.connection import setup_signing
    from mavreact.protocol.signing import passphrase_to_key
    key_file = tmp_path / "key.txt"
    key_file.write_text("odd ground station\n")
    start_pair(processes, instance, controller_args=("--signing-key", str(key_file)))
    signed, plain = Client(instance, source_system=246), Client(instance, source_system=245)
    try:
        setup_signing(signed.conn, passphrase_to_key("odd ground station"))
        signed.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert signed.set_param("COM_DL_LOSS_T", 1.0).param_value == 1.0
        signed._next_hb = math.inf  # the real (signed) ground station is gone...
        end = time.monotonic() + 4.0
        lost = None
        while time.monotonic() < end and lost is None:
            plain.pump(0.01)  # ...and someone else's unsigned GCS heartbeats go on (PX4 drops them)
            m = signed.pump(0.01)
            if m is not None and m.get_type() == "STATUSTEXT" and "data link lost" in m.text:
                lost = m
        assert lost is not None, "unsigned heartbeats kept the data link 'alive'"
    finally:
        signed.close()
        plain.close()

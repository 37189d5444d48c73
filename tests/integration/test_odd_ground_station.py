"""A ground station nobody on the team wrote: odd but legal requests (or plausibly buggy ones)
against one real sitl + controller pair, each answered as PX4's mavlink module answers it
(mavlink_receiver.cpp, mavlink_mission.cpp) or, where PX4 is silent or worse, with an answer
that keeps every other ground station working."""
from __future__ import annotations

import time

import pytest
from conftest import Processes, allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

M = mavutil.mavlink
pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    procs = Processes(tmp_path_factory.mktemp("odd_gcs"))
    i = allocate_instance()
    start_pair(procs, i)
    c = Client(i)
    try:
        c.connect()
        c.wait_type("HEARTBEAT", 10, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        yield c
    finally:
        c.close()
        procs.stop_all()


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

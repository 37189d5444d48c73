"""Unsupported but legal requests are answered and counted, never reported as bad input: the
requests MAVSDK's camera and tune plugins make (a video stream's information asked of the
autopilot and of the camera, UNSUPPORTED), a command the vehicle does not know, a message of a
newer dialect (an id no dialect here knows, as MAVSDK's PLAY_TUNE_V2) and PLAY_TUNE. No
"ground input: N bad or refused frames" STATUSTEXT follows (it is said at most every 5 s), and
RX_BAD does not move; a frame with a bad CRC still is bad input."""
from __future__ import annotations

import time

import pytest
from pymavlink import mavutil
from vehicle_helpers import standby_vehicle

pytestmark = [pytest.mark.integration, pytest.mark.slow]
M = mavutil.mavlink
REPORT_S = 5.0  # vehicle.BAD_INPUT_REPORT_S


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    yield from standby_vehicle(tmp_path_factory, "unsupported")


def _rx_bad(c) -> int:
    return c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == "RX_BAD").value


def _unknown_id_frame() -> bytes:
    """A well-formed MAVLink 2 frame (a heartbeat's) with a message id no dialect here knows."""
    from pymavlink.dialects.v20 import common as v2
    buf = bytearray(v2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(v2.MAVLink(None, 245, 190)))
    buf[7] = 0xEE  # the id's low byte (MAVLink 2 header: magic, len, flags x2, seq, sys, comp, id x3)
    return bytes(buf)


def test_that_unsupported_requests_are_answered_and_not_reported_as_bad_input(vehicle):
    c = vehicle
    before = _rx_bad(c)
    start = len(c.log)
    video = 269  # VIDEO_STREAM_INFORMATION
    assert c.command(M.MAV_CMD_REQUEST_MESSAGE, video) == M.MAV_RESULT_UNSUPPORTED
    c.mav.command_long_send(c.sysid, M.MAV_COMP_ID_CAMERA, M.MAV_CMD_REQUEST_MESSAGE, 0, video, 0, 0, 0, 0, 0, 0)
    c.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_REQUEST_MESSAGE)
    assert c.command(31999) == M.MAV_RESULT_UNSUPPORTED
    c.mav.play_tune_send(c.sysid, 1, b"MFT240L8 O4aO5dc", b"")
    c.conn.write(_unknown_id_frame())
    deadline = time.monotonic() + REPORT_S + 1.5
    while time.monotonic() < deadline:
        c.pump()
    texts = [m.text for m in c.log[start:] if m.get_type() == "STATUSTEXT"]
    assert not [t for t in texts if "bad or refused" in t], texts
    assert _rx_bad(c) == before


def test_that_a_bad_crc_is_still_bad_input(vehicle):
    c = vehicle
    before = _rx_bad(c)
    frame = bytearray(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(c.mav))
    frame[-1] ^= 0xFF
    c.conn.write(bytes(frame))
    c.wait_type("STATUSTEXT", REPORT_S + 3, lambda m: "bad or refused" in m.text)
    assert _rx_bad(c) > before

"""A real controller whose GCS default peer is a closed port: the port answers ICMP port
unreachable, the link says so once and sends there only the heartbeat, once a second; a listener
that binds the port later gets that heartbeat first, then the full streams at their normal
rates, whether it never sends (a passive logger, QGroundControl before its first heartbeat) or
answers with its own heartbeat (then it is admitted at once, as today)."""
from __future__ import annotations

import socket
import sys
import time

import pytest
from bus_helpers import wait_for_log, wait_until
from conftest import free_udp_port
from pymavlink.dialects.v20 import common as mavlink

pytestmark = pytest.mark.integration

HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
PAUSED = "nobody listens at 127.0.0.1:{port} (port unreachable); telemetry paused, heartbeat each second"
RESUMED = "telemetry resumed"


def _listen(port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(0.05)
    return s


def _next_id(sock: socket.socket, timeout_s: float) -> int | None:
    """The message id of the next datagram (one frame each), or None within ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            data = sock.recv(2048)
        except TimeoutError:
            continue
        return int.from_bytes(data[7:10], "little")
    return None


def _probe_then_streams(sock: socket.socket, answer=None) -> None:
    """The first datagram is the heartbeat probe; then (after its verdict, or at once when
    ``answer`` sends the listener's own heartbeat) ATTITUDE at its normal 50 Hz."""
    assert _next_id(sock, 3.0) == HEARTBEAT
    if answer is not None:
        answer()
    else:
        end = time.monotonic() + 0.15  # the probe's verdict takes CONFIRM_S: nothing else comes before
        while (mid := _next_id(sock, end - time.monotonic())) is not None:
            assert mid == HEARTBEAT
    assert wait_until(lambda: _next_id(sock, 0.1) == ATTITUDE, 3.0)
    count, end = 0, time.monotonic() + 2.0
    while time.monotonic() < end:
        count += _next_id(sock, end - time.monotonic()) == ATTITUDE
    assert count >= 60, f"{count} ATTITUDE in 2 s"


def test_that_a_closed_gcs_port_gets_the_heartbeat_only_and_a_late_listener_the_full_streams(processes, instance):
    closed = free_udp_port()
    listen = 18570 + instance
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "1")
    ctl = processes.start(sys.executable, "-m", "mavreact", "-v", "controller", "--instance", str(instance),
                          "--gcs", f"127.0.0.1:{listen},127.0.0.1:{closed}", "--api", "none", name="controller")
    wait_for_log(processes, ctl, PAUSED.format(port=closed), timeout_s=30.0)

    passive = _listen(closed)  # binds, never sends
    try:
        _probe_then_streams(passive)
        wait_for_log(processes, ctl, f"127.0.0.1:{closed} listens again; {RESUMED}")
    finally:
        passive.close()
    assert wait_until(lambda: processes.log(ctl).count(PAUSED.format(port=closed)) == 2, 5.0), processes.log(ctl)

    gcs = _listen(closed)
    hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)
    try:
        _probe_then_streams(gcs, answer=lambda: gcs.sendto(hb.pack(mavlink.MAVLink(None, 255, 190)),
                                                            ("127.0.0.1", listen)))
        assert processes.log(ctl).count(RESUMED) == 2
    finally:
        gcs.close()

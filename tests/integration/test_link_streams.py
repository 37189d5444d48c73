"""Telemetry per link, as PX4 keeps it per mavlink instance: a real controller with a GCS link
(UDP, the "normal" profile) and the bus link (the "fleet" profile by default). The bus carries a
few messages at a few Hz while the GCS link carries the full set; SET_MESSAGE_INTERVAL over the
bus sets the rate there and only there (GET_MESSAGE_INTERVAL on each link says so), and a
stream the fleet profile leaves off comes when asked for, at the rate asked."""
from __future__ import annotations

import socket
import time

import pytest
from bus_helpers import start_router, wait_for_log, wait_until
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus.ground_link import GroundLink

pytestmark = pytest.mark.integration

ATTITUDE = mavlink2.MAVLINK_MSG_ID_ATTITUDE
VFR_HUD = mavlink2.MAVLINK_MSG_ID_VFR_HUD


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _drain(link) -> None:
    """Read what waits (seconds of a 290-message-a-second link while another was read)."""
    end = time.monotonic() + 3.0
    while link.recv_msg() is not None and time.monotonic() < end:
        pass


def _rates(link, seconds: float) -> dict[str, float]:
    """Messages per second of each type the vehicle sent on ``link`` over ``seconds``."""
    _drain(link)
    counts: dict[str, int] = {}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        m = link.recv_match(blocking=True, timeout=0.05)
        if m is not None and m.get_srcSystem() != 255:
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    return {k: n / seconds for k, n in counts.items()}


def _interval_us(link, sysid: int, msg_id: int) -> int:
    _drain(link)
    link.mav.command_long_send(sysid, 1, mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL, 0, msg_id, 0, 0, 0, 0, 0, 0)
    m = link.recv_match(type="MESSAGE_INTERVAL", blocking=True, timeout=5,
                        condition=f"MESSAGE_INTERVAL.message_id == {msg_id}")
    assert m is not None, "no MESSAGE_INTERVAL"
    return m.interval_us


def _set_interval(link, sysid: int, msg_id: int, interval_us: float) -> int:
    _drain(link)
    link.mav.command_long_send(sysid, 1, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, interval_us,
                               0, 0, 0, 0, 0)
    ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=5,
                          condition=f"COMMAND_ACK.command == {mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL}")
    assert ack is not None, "no COMMAND_ACK"
    return ack.result


def test_that_each_link_has_its_own_streams_and_a_request_sets_the_rate_on_its_link(processes, instance):
    router, _ = start_router(processes)
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "1")
    gcs_port = _free_udp_port()
    ctl = processes.mavreact("controller", "--instance", str(instance), "--gcs", f"127.0.0.1:{gcs_port}",
                             "--api", "none", "--zenoh", router)
    sysid = 1 + instance % 255
    wait_for_log(processes, ctl, f"controller instance {instance} sysid {sysid}")
    udp = mavutil.mavlink_connection(f"udpout:127.0.0.1:{gcs_port}", source_system=255, source_component=190)
    try:
        with GroundLink.connect(sysid=sysid, endpoint=router) as bus:
            for link in (udp, bus):  # each a ground station its link hears
                link.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4)
            assert wait_until(lambda: bus.recv_match(type="ATTITUDE", blocking=True, timeout=0.2), timeout_s=15)
            udp.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 4)
            assert wait_until(lambda: udp.recv_match(type="ATTITUDE", blocking=True, timeout=0.2), timeout_s=15)

            bus_rates = _rates(bus, 3.0)
            assert bus_rates.get("ATTITUDE", 0) < 4  # the fleet profile: 2 Hz
            assert "ATTITUDE_QUATERNION" not in bus_rates and "VFR_HUD" not in bus_rates
            assert sum(bus_rates.values()) < 40  # a few messages at a few Hz, not ~290 a second
            assert _interval_us(bus, sysid, ATTITUDE) == 500_000
            assert _interval_us(udp, sysid, ATTITUDE) == 20_000  # the GCS link: 50 Hz, as before

            # a ground tool on the bus asks for what it needs, as QGroundControl does
            assert _set_interval(bus, sysid, ATTITUDE, 50_000) == mavlink2.MAV_RESULT_ACCEPTED
            assert _set_interval(bus, sysid, VFR_HUD, 200_000) == mavlink2.MAV_RESULT_ACCEPTED
            assert _interval_us(bus, sysid, ATTITUDE) == 50_000
            assert _interval_us(udp, sysid, ATTITUDE) == 20_000  # the other link keeps its own
            bus_rates = _rates(bus, 3.0)
            assert bus_rates["ATTITUDE"] == pytest.approx(20, rel=0.35)
            assert bus_rates["VFR_HUD"] == pytest.approx(5, rel=0.4)

            # and over UDP: a stream stopped there goes on over the bus
            assert _set_interval(udp, sysid, ATTITUDE, -1) == mavlink2.MAV_RESULT_ACCEPTED
            udp_rates = _rates(udp, 2.0)
            assert "ATTITUDE" not in udp_rates and udp_rates.get("ATTITUDE_QUATERNION", 0) > 20
            assert _rates(bus, 2.0)["ATTITUDE"] == pytest.approx(20, rel=0.35)
    finally:
        udp.close()

"""A client that closes its UDP port and opens it again gets every answer of the flow it then asks
for, against a real sitl + controller pair. MAVSDK does this between two sessions on the API
link's default peer (14540+i): its closed port answers ICMP port unreachable, the link pauses the
telemetry there (``vehicle.link.default_peer``), and the next session's first frames are requests
(MAVSDK's first heartbeat comes up to a second later). A calibration answers its command over many
steps, in STATUSTEXTs sent after the handler returned: they must reach the client that asked,
whether it is the default peer that just spoke or a sender never admitted (no heartbeat at all).
The calibration here is the gyro's: 2 s of sim time, a few tens of milliseconds of wall time at
--speed max, so all of it falls inside the quarter second after which a refused peer whose port
takes datagrams again counts as present (``CONFIRM_S``)."""
from __future__ import annotations

import socket
import sys
import time

import pytest
from bus_helpers import wait_for_log, wait_until
from conftest import free_udp_port
from pymavlink.dialects.v20 import common as mavlink

pytestmark = pytest.mark.integration

PAUSED = "API link: nobody listens at 127.0.0.1:{port} (port unreachable)"
GYRO_TEXTS = ["[cal] calibration started: 2 gyro", *(f"[cal] progress <{p}>" for p in range(0, 101, 10)),
              "[cal] calibration done: gyro"]


@pytest.fixture
def vehicle(processes, instance):
    """(instance, the controller's process) of a vehicle at rest, --speed max, its GCS link's
    default peer a closed port (as test_mavsdk_services' vehicle)."""
    processes.mavreact("sitl", "--instance", str(instance), "--speed", "max")
    ctl = processes.start(sys.executable, "-m", "mavreact", "-v", "controller", "--instance", str(instance),
                          "--gcs", f"127.0.0.1:{18570 + instance},127.0.0.1:{free_udp_port()}", name="controller")
    return instance, ctl


class Client:
    """A ground tool on its own UDP port, speaking to the vehicle's API link (14580+i)."""

    def __init__(self, port: int, instance: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.vehicle = ("127.0.0.1", 14580 + instance)
        self.sysid = 1 + instance
        self.mav = mavlink.MAVLink(None, 255, 190)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.vehicle)

    def heartbeat(self) -> None:
        self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3))

    def messages(self, timeout_s: float):
        """Each message received until ``timeout_s`` has passed (the generator's caller stops it)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                data = self.sock.recv(65535)
            except TimeoutError:
                continue
            yield from self.parser.parse_buffer(data) or ()

    def first(self, name: str, timeout_s: float):
        return next((m for m in self.messages(timeout_s) if m.get_type() == name), None)

    def calibrate_gyro(self, timeout_s: float = 30.0) -> tuple[list[int], list[str]]:
        """MAV_CMD_PREFLIGHT_CALIBRATION (gyro): (the COMMAND_ACK results, the [cal] texts up to
        the calibration's end)."""
        self.send(mavlink.MAVLink_command_long_message(self.sysid, 1, mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 0,
                                                       1, 0, 0, 0, 0, 0, 0))
        acks, texts = [], []
        for m in self.messages(timeout_s):
            if m.get_type() == "COMMAND_ACK" and m.command == mavlink.MAV_CMD_PREFLIGHT_CALIBRATION:
                acks.append(m.result)
                if m.result != mavlink.MAV_RESULT_ACCEPTED:
                    break
            elif m.get_type() == "STATUSTEXT" and m.text.startswith("[cal]"):
                texts.append(m.text)
                if "calibration done" in m.text or "calibration failed" in m.text:
                    break
        return acks, texts

    def close(self) -> None:
        self.sock.close()


def test_that_a_default_peer_that_reconnects_and_asks_before_its_heartbeat_gets_the_whole_calibration(
        vehicle, processes):
    instance, ctl = vehicle
    port = 14540 + instance
    first = Client(port, instance)
    try:
        assert first.first("HEARTBEAT", 30.0) is not None  # the controller is up (its probe, or the streams)
        first.heartbeat()
        assert first.first("ATTITUDE", 10.0) is not None  # admitted: the full streams
        paused = processes.log(ctl).count(PAUSED.format(port=port))
    finally:
        first.close()  # MAVSDK's session ends: the port refuses from now on
    assert wait_until(lambda: processes.log(ctl).count(PAUSED.format(port=port)) > paused, 10.0)

    again = Client(port, instance)  # the next session, on the same port
    try:
        assert again.first("HEARTBEAT", 5.0) is not None  # the probe: the vehicle is found
        acks, texts = again.calibrate_gyro()  # at once, without a heartbeat of its own
    finally:
        again.close()
    assert acks == [mavlink.MAV_RESULT_ACCEPTED]
    assert texts == GYRO_TEXTS
    wait_for_log(processes, ctl, f"127.0.0.1:{port} spoke; telemetry resumed")


def test_that_a_client_never_admitted_gets_every_text_of_the_calibration_it_asked_for(vehicle, processes):
    """A client on another port that sends no heartbeat (a script: not in the telemetry list)
    is answered in full: the calibration's texts go to it as its command's ACK does."""
    instance, ctl = vehicle
    wait_for_log(processes, ctl, PAUSED.format(port=14540 + instance), timeout_s=30.0)
    client = Client(free_udp_port(), instance)
    try:
        acks, texts = [], []
        for _ in range(60):  # until the controller has sensor data (TEMPORARILY_REJECTED before)
            acks, texts = client.calibrate_gyro()
            if acks != [mavlink.MAV_RESULT_TEMPORARILY_REJECTED]:
                break
            time.sleep(0.5)
    finally:
        client.close()
    assert acks == [mavlink.MAV_RESULT_ACCEPTED]
    assert texts == GYRO_TEXTS

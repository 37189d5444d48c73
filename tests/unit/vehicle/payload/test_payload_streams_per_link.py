"""The payload's streams (camera and gimbal status, ``payload.service.STREAMS``) per link: on a
link of the normal profile, not on one of the fleet profile (PX4's minimal mode has none)
unless a tool on it asks with SET_MESSAGE_INTERVAL."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.build import build
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.link.commands import Command, dispatch
from mavreact.vehicle.link.transport import Link


class Wire(Link):
    def __init__(self, name: str, profile: str) -> None:
        super().__init__(name, 1)
        self.profile = profile
        self.sent: list[str] = []

    def send(self, frame: bytes, msg_name: str) -> None:
        self.sent.append(msg_name)


@pytest.fixture
def vehicle():
    v = build(VehicleConfig(sim=("127.0.0.1", 9)), extra_links=(Wire("gcs", "normal"), Wire("zenoh", "fleet"),
                                                               Wire("api", "normal")))
    yield v
    v.close()


def _tick(v, seconds: float) -> None:
    t = 1000.0
    while t < 1000.0 + seconds:
        v.payload.tick(t)
        t += 0.02


def test_that_the_payload_streams_go_on_normal_links_only(vehicle):
    gcs, bus, api = vehicle.links
    _tick(vehicle, 2.0)
    for link in (gcs, api):
        assert link.sent.count("GIMBAL_DEVICE_ATTITUDE_STATUS") == pytest.approx(20, abs=2)  # 10 Hz
        assert link.sent.count("CAMERA_CAPTURE_STATUS") == pytest.approx(2, abs=1)  # 1 Hz
    assert bus.sent == []


def test_that_a_tool_on_the_fleet_link_that_asks_gets_them(vehicle):
    gcs, bus, _ = vehicle.links
    cmd = Command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                  (mavlink.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, 50_000, 0, 0, 0, 0, 0), 0, False)
    result, _ = dispatch(vehicle.ctx, cmd, bus)
    assert int(result) == mavlink.MAV_RESULT_ACCEPTED
    _tick(vehicle, 2.0)
    assert bus.sent.count("GIMBAL_DEVICE_ATTITUDE_STATUS") == pytest.approx(40, abs=3)  # the 20 Hz it asked for

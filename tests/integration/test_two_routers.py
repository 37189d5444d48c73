"""Many machines, on one: two ``mavreact router`` processes on two loopback ports, the
second connected to the first; vehicles behind one, the ground side behind the other."""
from __future__ import annotations

import pytest
from bus_helpers import answered_list, encoder, heartbeat_frame, parse_frames, start_router, wait_until
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus.discovery import FleetWatcher, VehicleEvent
from mavreact.bus.ground_link import GroundLink
from mavreact.bus.vehicle_bus import VehicleBus

pytestmark = pytest.mark.integration


@pytest.fixture
def two_routers(processes):
    vehicles_side, _ = start_router(processes)
    ground_side, _ = start_router(processes, "--connect", vehicles_side)
    return vehicles_side, ground_side


def test_that_frames_and_liveliness_cross_two_routers(two_routers):
    vehicles_side, ground_side = two_routers
    with GroundLink.connect(sysid=1, endpoint=ground_side) as link, FleetWatcher(link.session) as watcher:
        with VehicleBus.connect(sysid=1, endpoint=vehicles_side) as bus1, \
                VehicleBus.connect(sysid=2, endpoint=vehicles_side) as bus2:
            events = []
            wait_until(lambda: events.extend(watcher.poll()) or len(events) >= 2,
                       what=lambda: f"both vehicles alive across the routers (events seen: {events})")
            assert sorted(events) == [VehicleEvent(1, True), VehicleEvent(2, True)]
            assert answered_list(link.session) == [1, 2]

            def heartbeat():
                bus1.send(heartbeat_frame(encoder(1, 1)), "HEARTBEAT")
                return link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
            assert wait_until(heartbeat, what="a vehicle's HEARTBEAT at the ground side").get_srcSystem() == 1

            link.mav.command_long_send(1, 1, mavlink2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 10)
            got = parse_frames(wait_until(bus1.drain, what="the ground's COMMAND_LONG at vehicle 1"))
            assert len(got) == 1, got
            (cmd,) = got
            assert (cmd.command, cmd.param7, cmd.get_srcSystem()) == (mavlink2.MAV_CMD_NAV_TAKEOFF, 10.0, 255)
            assert bus2.drain() == []
        events = []
        wait_until(lambda: events.extend(watcher.poll()) or len(events) >= 2,
                   what=lambda: f"both vehicles gone across the routers (events seen: {events})")
        assert sorted(events) == [VehicleEvent(1, False), VehicleEvent(2, False)]

"""Several vehicles in one controller process: their telemetry timers take turns over the
second, so one wake-up never carries every vehicle's 1 Hz burst."""
from __future__ import annotations

import pytest

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.build import build
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.group import STAGGER_S, VehicleGroup
from mavreact.vehicle.link.transport import Link


def test_that_a_groups_vehicles_start_their_timers_staggered_over_the_second():
    now = [100.0]
    vehicles = [build(VehicleConfig(200 + k, ("127.0.0.1", 9)), clock=lambda: now[0]) for k in range(4)]
    group = VehicleGroup(vehicles)
    try:
        waits = [v.select_lists(2.0)[2] for v in vehicles]  # how long each may sleep before its timers
        assert waits == pytest.approx([k * STAGGER_S / 4 for k in range(4)])
        assert min(waits) == 0.0  # the first one's timers are due now
    finally:
        group.close()


def test_that_each_vehicles_one_hertz_telemetry_keeps_its_own_phase_of_the_second():
    import socket

    from mavreact.vehicle.config import LinkConfig
    now = [100.0]
    ground = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ground.bind(("127.0.0.1", 0))
    vehicles = [build(VehicleConfig(205 + k, ("127.0.0.1", 9),
                                    links=(LinkConfig("gcs", ("127.0.0.1", 0), ground.getsockname()),)),
                      clock=lambda: now[0]) for k in range(4)]
    group = VehicleGroup(vehicles)
    try:
        beats = []
        for tick in range(400):  # two seconds of wake-ups, every 5 ms
            now[0] = 100.0 + tick * 0.005
            before = [v.links[0].streams.next_s["HEARTBEAT"] for v in vehicles]
            group.run_once(0.0)
            beats += [(k, now[0]) for k, v in enumerate(vehicles) if v.links[0].streams.next_s["HEARTBEAT"] != before[k]]
        # each vehicle beat twice, a quarter of a second after the one before it
        assert sorted(beats, key=lambda b: b[1]) == [(k % 4, pytest.approx(100.0 + k * 0.25)) for k in range(8)]
    finally:
        group.close()
        ground.close()


def test_that_a_stopped_vehicle_leaves_the_group_and_the_others_run_on():
    now = [100.0]
    vehicles = [build(VehicleConfig(210 + k, ("127.0.0.1", 9)), clock=lambda: now[0]) for k in range(2)]
    group = VehicleGroup(vehicles)
    try:
        vehicles[0].stop()
        group.run_once(0.0)
        assert group.running == [vehicles[1]]
        group.stop()
        group.run_once(0.0)
        assert group.running == []
    finally:
        group.close()


class Recorder(Link):
    """A ground link that keeps the names of what the vehicle's autopilot component sends
    (the camera component, compid 100, has its own heartbeat)."""

    def __init__(self, sysid: int) -> None:
        super().__init__("rec", sysid)
        self.sent: list[str] = []

    def send(self, frame: bytes, msg_name: str) -> None:
        if frame[6] == 1:  # MAVLink 2 header: STX, len, incompat, compat, seq, sysid, compid
            self.sent.append(msg_name)


def test_that_a_mode_change_sends_a_heartbeat_at_the_next_timer_tick_not_a_second_later():
    now = [100.0]
    link = Recorder(221)
    v = build(VehicleConfig(220, ("127.0.0.1", 9)), clock=lambda: now[0], extra_links=(link,))
    try:
        v.serve_ground(set())  # the first tick: every stream, one heartbeat
        assert link.sent.count("HEARTBEAT") == 1
        now[0] += 0.3
        v.serve_ground(set())
        assert link.sent.count("HEARTBEAT") == 1  # nothing changed: the 1 Hz beat is not due
        v.autopilot.set_mode(FlightMode.MISSION, now[0])
        now[0] += 0.02
        v.serve_ground(set())
        assert link.sent.count("HEARTBEAT") == 2  # the new mode goes out at once
    finally:
        v.close()


def test_that_the_fleet_simulators_schedules_share_one_phase():
    from sitl.fleet_server import FleetServer
    server = FleetServer([], clock=lambda: 10.0)
    assert server._aligned(10.0, 0.004) == pytest.approx(10.0)
    assert server._aligned(10.0061, 0.004) == pytest.approx(10.008)  # the next slot of the common grid
    assert server._aligned(10.0061, 0.0) == 10.0061  # --speed max: no schedule


def test_that_a_group_serves_ground_input_at_once_and_skips_vehicles_with_no_ground_work():
    """A wake-up serves the ground links of the vehicle whose socket is readable (its request is
    answered in that wake-up, its timers not due), and leaves the others, with nothing to read
    and no timer due, alone."""
    import socket

    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.vehicle.config import LinkConfig

    now = [100.0]
    ground = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ground.bind(("127.0.0.1", 0))
    ground.settimeout(2.0)
    vehicles = [build(VehicleConfig(230 + k, ("127.0.0.1", 9),
                                    links=(LinkConfig("gcs", ("127.0.0.1", 0), ground.getsockname()),)),
                      clock=lambda: now[0]) for k in range(3)]
    group = VehicleGroup(vehicles)
    served = {v: 0 for v in vehicles}
    for v in vehicles:
        def counted(readable, v=v, serve=v.serve_ground):
            served[v] += 1
            serve(readable)
        v.serve_ground = counted
    try:
        for v in vehicles:  # every vehicle's first tick (they are staggered over the timer period)
            v._next_timer = now[0]
        group.run_once(0.0)
        ground.settimeout(0.2)
        try:
            while ground.recv(65536):  # the first ticks' telemetry
                pass
        except TimeoutError:
            pass
        ground.settimeout(2.0)
        before = dict(served)
        target = vehicles[1]
        gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        frame = gcs.param_request_read_encode(target.sysid, 1, b"MPC_XY_VEL_MAX", -1).pack(gcs)
        ground.sendto(frame, target.links[0].sock.getsockname())
        assert all(now[0] < v._next_timer for v in vehicles)  # no timer due: only the input is work
        group.run_once(1.0)
        assert served[target] == before[target] + 1
        assert served[vehicles[0]] == before[vehicles[0]] and served[vehicles[2]] == before[vehicles[2]]
        reader = mavlink.MAVLink(None)
        answer = None
        while answer is None:
            for msg in reader.parse_buffer(ground.recv(65536)) or []:
                if msg.get_type() == "PARAM_VALUE":
                    answer = msg
        assert answer.get_srcSystem() == target.sysid and answer.param_id == "MPC_XY_VEL_MAX"
    finally:
        group.close()
        ground.close()

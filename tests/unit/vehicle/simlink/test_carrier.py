"""The sim link carrier rule, controller side (``simlink.carrier``, ``vehicle.group``): a
connection's frames demultiplexed by sysid, and a group's controls of one wake-up in one
``sendall`` on the carrier connection, against a simulator of the rule on real sockets."""
from __future__ import annotations

import select
import socket
import time

from mavreact.vehicle.build import build
from mavreact.vehicle.config import VehicleConfig
from mavreact.vehicle.group import VehicleGroup, simulator_carries
from mavreact.vehicle.simlink.carrier import Demux
from sitl.wire import ControlsReader, Encoder, StateReader

HOME = (47.397742, 8.545594, 488.0)


def _state(sysid: int, t_us: int) -> bytes:
    return Encoder(sysid, 1).hil_state_quaternion(t_us, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), *HOME,
                                                  (0.0, 0.0, 0.0), (0.0, 0.0, -9.81))


def test_that_the_demux_splits_frames_by_sysid_keeps_a_cut_frame_and_gives_junk_to_the_owner():
    a1, a2, b1 = _state(5, 4000), _state(5, 8000), _state(6, 4000)
    d = Demux(owner=5)
    assert d.split(a1 + a2 + b1) == [(5, a1 + a2), (6, b1)]  # consecutive frames of one sysid: one run
    assert d.split(b1[:7]) == [] and d.buf == b1[:7]  # a frame cut by the read waits for the rest
    assert d.split(b1[7:] + a1) == [(6, b1), (5, a1)]
    assert d.split(b"junk" + b1) == [(5, b"junk"), (6, b1)]  # not a frame: the connection's own vehicle's
    signed = bytearray(a1)
    signed[2] |= 1  # a signed frame is 13 bytes longer
    assert d.split(bytes(signed) + bytes(13) + b1) == [(5, bytes(signed) + bytes(13)), (6, b1)]


class RuleSimulator:
    """Two vehicles' simulator that follows the carrier rule: vehicle k's frames go on the
    connection on which its most recent frame arrived (its own before any; a frame of any
    message counts)."""

    def __init__(self, sysids) -> None:
        self.sysids = sysids
        self.listeners = []
        for _ in sysids:
            s = socket.socket()
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(("127.0.0.1", 0))
            s.listen(1)
            self.listeners.append(s)
        self.ports = [s.getsockname()[1] for s in self.listeners]
        self.conns: list[socket.socket | None] = [None] * len(sysids)
        self.readers = [ControlsReader() for _ in sysids]
        self.route = list(range(len(sysids)))  # vehicle k's frames go on connection route[k]
        self.reads: list[tuple[int, list]] = []  # (connection, [(sysid, time_usec) of controls]) per recv

    def accept(self, group: VehicleGroup) -> None:
        deadline = time.monotonic() + 5
        while None in self.conns and time.monotonic() < deadline:
            group.run_once(0.01)
            for k, s in enumerate(self.listeners):
                if self.conns[k] is None and select.select([s], [], [], 0.0)[0]:
                    self.conns[k] = s.accept()[0]
        assert None not in self.conns

    def send_states(self, t_us: int, only=None) -> None:
        out = [b""] * len(self.conns)
        for k, sysid in enumerate(self.sysids):
            if only is None or k in only:
                out[self.route[k]] += _state(sysid, t_us)
        for c, frames in zip(self.conns, out):
            if frames:
                c.sendall(frames)

    def serve(self, group: VehicleGroup, until) -> None:
        """Run the group and read its frames (routing by the rule) until ``until()``."""
        deadline = time.monotonic() + 5
        while not until() and time.monotonic() < deadline:
            group.run_once(0.005)
            for c in select.select([c for c in self.conns if c is not None], [], [], 0.0)[0]:
                j = self.conns.index(c)
                data = c.recv(65536)
                got = []
                i = 0
                while i < len(data):  # the sysid of every frame, controls or not
                    end = i + 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
                    self.route[self.sysids.index(data[i + 5])] = j
                    i = end
                for m in self.readers[j].feed(data):
                    if hasattr(m, "time_usec"):  # controls, not a COMMAND_LONG
                        got.append(m.time_usec)
                self.reads.append((j, got, data))
        assert until()


def _group(sim: RuleSimulator, carrier: str) -> VehicleGroup:
    now = [100.0]
    vehicles = [build(VehicleConfig(sysid - 1, ("127.0.0.1", sim.ports[k]), estimator="truth"), clock=lambda: now[0])
                for k, sysid in enumerate(sim.sysids)]  # sysid = 1 + instance
    group = VehicleGroup(vehicles, carrier=carrier, clock=lambda: now[0])
    group.now = now
    return group


def _controls_sysids(data: bytes) -> list[int]:
    out, i = [], 0
    while i < len(data):
        if data[i + 7] == 93:  # HIL_ACTUATOR_CONTROLS
            out.append(data[i + 5])
        i += 12 + data[i + 1]
    return out


def test_that_a_carrying_group_answers_both_vehicles_in_one_sendall_on_the_first_connection():
    sim = RuleSimulator((231, 232))
    group = _group(sim, "on")
    try:
        sim.accept(group)
        sim.send_states(4000)  # each on its own connection: no frame of theirs has arrived yet
        sim.serve(group, lambda: len(sim.reads) >= 1)
        j, times, data = sim.reads[0]
        assert j == 0 and times == [4000, 4000] and _controls_sysids(data) == [231, 232]  # one read, one sendall
        assert sim.route == [0, 0]
        for t in (8000, 12000):
            sim.send_states(t)  # both on connection 0 now: demultiplexed by sysid
            n = len(sim.reads)
            sim.serve(group, lambda n=n: len(sim.reads) > n)
            j, times, data = sim.reads[-1]
            assert j == 0 and times == [t, t] and _controls_sysids(data) == [231, 232]
        assert [v.sim.last_rx_wall is not None for v in group.vehicles] == [True, True]
        assert all(v.state.t_s == 0.012 for v in group.vehicles)  # each flew its own states
    finally:
        group.close()


def test_that_auto_carries_exactly_when_this_installations_simulator_does():
    sim = RuleSimulator((233, 234))
    group = _group(sim, "auto")
    try:
        assert group.carrying == simulator_carries() == hasattr(StateReader, "feed_routed")
    finally:
        group.close()


def test_that_off_keeps_one_connection_per_vehicle():
    sim = RuleSimulator((235, 236))
    group = _group(sim, "off")
    try:
        sim.accept(group)
        group.now[0] += 2.0
        sim.send_states(4000)
        sim.serve(group, lambda: sum(len(t) for _, t, _ in sim.reads) >= 2)
        group.now[0] += 2.0
        group.run_once(0.05)
        assert sorted((j, _controls_sysids(d)) for j, t, d in sim.reads if t) == [(0, [235]), (1, [236])]
        assert not group.carrying
    finally:
        group.close()


def test_that_when_the_carrier_closes_the_next_vehicles_connection_carries_and_the_first_comes_back():
    sim = RuleSimulator((237, 238))
    group = _group(sim, "on")
    first, second = group.vehicles
    try:
        sim.accept(group)
        sim.send_states(4000)
        sim.serve(group, lambda: len(sim.reads) >= 1)
        assert sim.route == [0, 0]
        sim.conns[0].close()  # the carrier closes: 237 lost its link (frozen), 238 back on its own
        sim.conns[0] = None
        sim.route = [0, 1]
        deadline = time.monotonic() + 5
        while first.sim.connected and time.monotonic() < deadline:
            group.run_once(0.005)
        assert not first.sim.connected and group.carrier() is second
        sim.send_states(8000, only=(1,))
        n = len(sim.reads)
        sim.serve(group, lambda: len(sim.reads) > n)
        assert [(j, t, _controls_sysids(d)) for j, t, d in sim.reads[n:]] == [(1, [8000], [238])]
        group.now[0] += 1.0  # 237 connects again (RETRY_S)
        sim.accept(group)
        sim.route = [0, 1]  # its own, before any frame of it
        sim.send_states(12000)
        n = len(sim.reads)
        sim.serve(group, lambda: len(sim.reads) > n)
        j, times, data = sim.reads[n]
        assert j == 0 and times == [12000, 12000] and _controls_sysids(data) == [237, 238]  # its carrier again
        assert first.sim.connects == 2
    finally:
        group.close()

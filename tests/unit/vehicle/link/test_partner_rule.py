"""A UDP link's unheard partner (``UdpLink.partner_heard``, ``streams.Scheduler.only``): a
vehicle flying on an in-process simulator, its GCS link sending to a default peer that is a
real loopback socket of this test. While the peer has not spoken it gets heartbeats only;
once it sends a heartbeat, as QGroundControl, MAVProxy and MAVSDK do on hearing a vehicle,
every stream comes at its rate at once; a peer silent for ``PEER_TTL_S`` is unheard again."""
from __future__ import annotations

import socket
import time
from collections import Counter

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.stream_rates import NORMAL_RATES
from mavreact.vehicle.build import build
from mavreact.vehicle.config import LinkConfig, VehicleConfig
from mavreact.vehicle.link import transport
from sitl.exchange import Exchange, SitlConfig
from sitl.wire import Controls, StateReader

TICK_S = 0.02


class Flight:
    """One vehicle on an in-process simulator; its GCS link's default peer is ``self.gcs``."""

    def __init__(self) -> None:
        self.gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs.bind(("127.0.0.1", 0))
        self.gcs.setblocking(False)
        links = (LinkConfig("gcs", ("127.0.0.1", 0), ("localhost", self.gcs.getsockname()[1])),)
        self.v = v = build(VehicleConfig(instance=7, sim=("127.0.0.1", 1), links=links, fly_setpoint=(0.0, 0.0, -2.0)))
        self.ex = Exchange(SitlConfig(sensors="ideal", seed=1, speed=None))
        v.sim.parser = StateReader()
        self.controls: list = []
        v.sim.send_controls = lambda t, motors, armed, aux=None: self.controls.append(
            Controls(t, tuple(motors) + (0.0,) * 12, 129 if armed else 0, 1))
        v.sim.__class__ = type("InProcess", (type(v.sim),), {"connected": property(lambda s: True, lambda s, x: None)})
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.link = v.links[0]
        self.vehicle_port = self.link.sock.getsockname()[1]

    def fly(self, seconds: float) -> Counter:
        """Fly ``seconds`` of wall time (5 exchanges per 20 ms tick, the timers each tick, the
        link's inbound handled as the vehicle's loop does); what the peer got, by name."""
        got: Counter = Counter()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            start = time.monotonic()
            for _ in range(5):
                self.v._on_sim_readable(self.ex.frames)
                self.ex.answer(self.controls.pop())
            self.v.sim.last_rx_wall = self.v.wall()
            for msg, address in self.link.received():
                self.v.handle(msg, self.link, address)
            self.v._timers(time.monotonic())
            while True:
                try:
                    data = self.gcs.recv(65536)
                except BlockingIOError:
                    break
                for m in self.parser.parse_buffer(data) or ():
                    got[m.get_type()] += 1
            time.sleep(max(0.0, TICK_S - (time.monotonic() - start)))
        return got

    def heartbeat(self) -> None:
        hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mavlink.MAVLink(None, 255, 190))
        self.gcs.sendto(hb, ("127.0.0.1", self.vehicle_port))

    def close(self) -> None:
        self.v.close()
        self.gcs.close()


@pytest.fixture
def flight():
    f = Flight()
    yield f
    f.close()


def test_that_an_unheard_default_peer_gets_heartbeats_only(flight):
    flight.fly(0.5)  # the vehicle takes off to its set-point: every stream has something to say
    sent = flight.link.stats.tx_frames
    got = flight.fly(2.0)
    assert set(got) == {"HEARTBEAT"}, got
    assert 1 <= got["HEARTBEAT"] <= 4  # 1 Hz (and at once on the mode and arming changes)
    assert flight.link.stats.tx_frames - sent == sum(got.values())  # nothing else was sent anywhere


def test_that_a_peer_that_sends_a_heartbeat_gets_every_stream_at_its_rate_at_once(flight):
    flight.fly(0.5)
    flight.heartbeat()
    first = flight.fly(0.1)  # the next tick: every stream of the profile that has something to say
    assert {"ATTITUDE", "LOCAL_POSITION_NED", "SYS_STATUS", "GLOBAL_POSITION_INT", "BATTERY_STATUS",
            "HOME_POSITION"} <= set(first), first
    seconds = 3.0
    got = flight.fly(seconds)
    for name in ("ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "SYS_STATUS", "HIGHRES_IMU"):
        rate = NORMAL_RATES[name]
        assert got[name] == pytest.approx(rate * seconds, rel=0.25), (name, got[name], rate)


def test_that_a_peer_silent_for_the_ttl_is_unheard_again(flight, monkeypatch):
    monkeypatch.setattr(transport, "PEER_TTL_S", 0.6)
    flight.fly(0.3)
    flight.heartbeat()
    assert "ATTITUDE" in flight.fly(0.4)
    flight.fly(0.6)  # silent past the TTL
    assert set(flight.fly(1.5)) <= {"HEARTBEAT"}
    flight.heartbeat()
    assert "ATTITUDE" in flight.fly(0.2)

"""A UDP link's default peer whose port is closed (ICMP port unreachable) gets only the heartbeat,
and the full streams again as soon as a socket is bound there, even one that never sends; real
loopback sockets, the link driven as the vehicle's telemetry timer drives it."""
from __future__ import annotations

import select
import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.link.transport import UdpLink

_ENC = mavlink.MAVLink(None, 1, 1)
HEARTBEAT = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3).pack(_ENC)
ATTITUDE = mavlink.MAVLink_attitude_message(0, 0.1, 0.2, 0.3, 0, 0, 0).pack(_ENC)


def _closed_port() -> tuple[str, int]:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    addr = s.getsockname()
    s.close()
    return addr


def _bound(addr=("127.0.0.1", 0)) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(addr)
    s.setblocking(False)
    return s


class Driver:
    """The vehicle's loop in small: read the link when select says so, and send each due stream
    the link says someone receives (``Vehicle._timers``); ``built`` counts what it built."""

    def __init__(self, link: UdpLink) -> None:
        self.link = link
        self.built: dict[str, int] = {}

    def run(self, seconds: float, until=lambda: False) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            readable, _, _ = select.select(self.link.waitables(), [], [], 0.002)
            if self.link.ready_in(readable):
                self.link.received()
            for name in self.link.receivable(self.link.streams.due(time.monotonic())):
                self.built[name] = self.built.get(name, 0) + 1
                self.link.send(HEARTBEAT if name == "HEARTBEAT" else ATTITUDE, name)
            if until():
                return True
        return False


def _types(sock: socket.socket) -> list[int]:
    """Message ids of the frames waiting on ``sock`` (one frame per datagram)."""
    out = []
    while True:
        try:
            data = sock.recv(2048)
        except BlockingIOError:
            return out
        out.append(int.from_bytes(data[7:10], "little"))


def test_that_a_closed_default_port_gets_only_the_heartbeat_until_a_passive_listener_binds_it():
    closed = _closed_port()
    link = UdpLink("gcs", 1, ("127.0.0.1", 0), closed)
    drive = Driver(link)
    try:
        assert drive.run(2.0, until=link.default_absent), "the refusal was not seen"
        assert link.stats.tx_refused >= 1
        sent, drive.built = link.stats.tx_frames, {}
        drive.run(2.0)
        assert set(drive.built) == {"HEARTBEAT"}  # nothing else is even built
        assert 1 <= drive.built["HEARTBEAT"] <= 3
        assert link.stats.tx_frames - sent == drive.built["HEARTBEAT"]
        listener = _bound(closed)  # binds, never sends
        try:
            got: list[int] = []

            def streams_came() -> bool:
                got.extend(_types(listener))
                return mavlink.MAVLINK_MSG_ID_ATTITUDE in got

            start = time.monotonic()
            assert drive.run(3.0, until=streams_came)
            assert time.monotonic() - start < 1.75  # the next probe (<= 1 s) and its verdict
            assert got[0] == mavlink.MAVLINK_MSG_ID_HEARTBEAT  # the probe came first
            assert not link.default_absent()
            drive.run(1.0)
            assert len(_types(listener)) > 100  # the full streams (the driver's profile: ~290 a second)
        finally:
            listener.close()
    finally:
        link.close()


def test_that_a_passive_listener_bound_from_the_start_gets_the_full_streams_throughout():
    listener = _bound()
    link = UdpLink("gcs", 1, ("127.0.0.1", 0), listener.getsockname())
    drive = Driver(link)
    try:
        for _ in range(5):
            drive.run(0.5)
            assert len(_types(listener)) > 50
        assert not link.default_absent()
        assert link.stats.tx_refused == 0
    finally:
        listener.close()
        link.close()


def test_that_answers_go_to_a_requester_while_the_default_peer_is_absent():
    link = UdpLink("gcs", 1, ("127.0.0.1", 0), _closed_port())
    drive = Driver(link)
    requester = _bound()
    try:
        assert drive.run(2.0, until=link.default_absent)
        addr = requester.getsockname()
        link.answer(mavlink.MAVLink_command_ack_message(520, 0), addr)
        link.send_message(mavlink.MAVLink_autopilot_version_message(0, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                                    0, 0, 0), to=addr)
        time.sleep(0.05)
        assert _types(requester) == [mavlink.MAVLINK_MSG_ID_COMMAND_ACK, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION]
        assert link.default_absent()
    finally:
        requester.close()
        link.close()


def test_that_a_refusal_does_not_leave_the_socket_readable_nor_cost_a_live_peer_a_frame():
    """With IP_RECVERR a refusal is queued on the socket (select: readable) and fails the next
    sendto whatever its destination: the link reads it, and the live peer loses nothing."""
    link = UdpLink("gcs", 1, ("127.0.0.1", 0), _closed_port())
    friend = _bound()
    try:
        link.admit(friend.getsockname())
        for _ in range(50):
            link.send(ATTITUDE, "ATTITUDE")
        time.sleep(0.05)
        assert len(_types(friend)) == 50
        assert link.default_absent()
        readable, _, _ = select.select(link.waitables(), [], [], 0.0)
        if link.ready_in(readable):
            assert link.received() == []
        readable, _, _ = select.select(link.waitables(), [], [], 0.1)
        assert not link.ready_in(readable)  # nothing left to wake the loop
    finally:
        friend.close()
        link.close()


def test_that_an_admitted_peer_whose_port_closes_is_forgotten_at_once():
    link = UdpLink("gcs", 1, ("127.0.0.1", 0), None)
    peer = _bound()
    addr = peer.getsockname()
    drive = Driver(link)
    try:
        link.admit(addr)
        drive.run(0.2)
        assert _types(peer)
        peer.close()
        assert drive.run(1.0, until=lambda: not link.is_peer(addr))  # not streamed to for 10 s more
        assert not link.has_receivers()
    finally:
        link.close()


COMMAND = mavlink.MAVLink_command_long_message(1, 1, 241, 0, 1, 0, 0, 0, 0, 0, 0).pack(mavlink.MAVLink(None, 255, 190))


def test_that_an_absent_default_peer_that_speaks_is_present_at_once():
    """MAVSDK's next session binds the port and asks before its first heartbeat: what its request
    sets going (a calibration's texts, sent over the steps after) must reach it at once, not after
    the probe's quarter second (as PX4 takes its partner from the first datagram)."""
    closed = _closed_port()
    link = UdpLink("api", 1, ("127.0.0.1", 0), closed)
    drive = Driver(link)
    try:
        assert drive.run(2.0, until=link.default_absent)
        client = _bound(closed)
        try:
            client.sendto(COMMAND, link.sock.getsockname())
            select.select([link], [], [], 1.0)
            assert [m.get_type() for m, _ in link.received()] == ["COMMAND_LONG"]
            assert not link.default_absent() and link.destinations() == [closed]  # no heartbeat needed
            assert not link.is_peer(closed)  # not admitted by it: that takes a heartbeat
            link.send(ATTITUDE, "ATTITUDE")
            time.sleep(0.05)
            assert mavlink.MAVLINK_MSG_ID_ATTITUDE in _types(client)
        finally:
            client.close()
    finally:
        link.close()


def test_that_an_admitted_peer_that_closes_and_opens_its_port_again_before_the_read_is_kept():
    """The refusal of what went to the closed port is reported before the datagrams queued on the
    peer's socket: one that follows it comes from a peer that listens again, which stays admitted
    and gets its datagram read (MAVSDK between two quick sessions)."""
    link = UdpLink("api", 1, ("127.0.0.1", 0), None)
    peer = _bound()
    addr = peer.getsockname()
    try:
        link.admit(addr)
        peer.close()
        link.send(ATTITUDE, "ATTITUDE")  # refused: the peer's socket holds the error
        time.sleep(0.02)
        again = _bound(addr)
        try:
            again.sendto(COMMAND, link.sock.getsockname())
            time.sleep(0.02)
            assert [m.get_type() for m, _ in link.received()] == ["COMMAND_LONG"]
            assert link.is_peer(addr)
            assert link.stats.tx_refused == 0
        finally:
            again.close()
    finally:
        link.close()

"""The UDP ground link's peers and budget on real loopback sockets (no vehicle process)."""
from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from mavreact.vehicle.link import transport as links
from mavreact.vehicle.link.transport import MAX_PEERS, UdpLink


def _link():
    return UdpLink("gcs", 1, ("127.0.0.1", 0), None)


def _sock():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    return s


def _receive(link, want: int = 1, timeout_s: float = 2.0) -> list:
    out, end = [], time.monotonic() + timeout_s
    while len(out) < want and time.monotonic() < end:
        out += link.received()
        time.sleep(0.001)
    return out


def test_that_sending_bytes_does_not_make_a_peer_and_admission_is_capped_by_age():
    link = _link()
    port = link.sock.getsockname()[1]
    socks = [_sock() for _ in range(MAX_PEERS + 4)]
    try:
        hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mavlink.MAVLink(None, 255, 190))
        socks[0].sendto(hb, ("127.0.0.1", port))
        msgs = _receive(link)
        assert msgs and msgs[0][1] == socks[0].getsockname()
        assert link.destinations() == []  # a frame alone admits nobody: the vehicle's rule does
        for _k, s in enumerate(socks):
            link.admit(s.getsockname())
            time.sleep(0.001)
        dests = link.destinations()
        assert len(dests) == MAX_PEERS
        assert set(dests) == {s.getsockname() for s in socks[-MAX_PEERS:]}  # the oldest were evicted
        assert socks[0].getsockname() not in dests
        socks[0].settimeout(2.0)
        link.send_message(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3), to=socks[0].getsockname())
        assert socks[0].recv(512)  # a request is answered to its sender, admitted or not
    finally:
        for s in socks:
            s.close()
        link.close()


class _Ticks:
    """The link's receive clock (``UdpLink.rx_clock``), held by the test: each reading advances it by
    ``tick_s`` (0: time stands still), so the turn's wall-time budgets do not depend on the machine."""

    def __init__(self, tick_s: float) -> None:
        self.now, self.tick_s = 1000.0, tick_s

    def __call__(self) -> float:
        self.now += self.tick_s
        return self.now


def _queue(port: int, stranger, friend, strangers: int) -> bytes:
    """An oversize datagram and ``strangers`` heartbeats from the stranger, then one from the friend."""
    hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mavlink.MAVLink(None, 255, 190))
    stranger.sendto(b"\xfd" * 60000, ("127.0.0.1", port))  # oversize: never parsed
    for _ in range(strangers):
        stranger.sendto(hb, ("127.0.0.1", port))
    friend.sendto(hb, ("127.0.0.1", port))
    time.sleep(0.05)
    return hb


def test_that_oversize_and_over_budget_datagrams_are_dropped_and_admitted_peers_are_always_parsed():
    """Time standing still (the clock the test holds): the byte budget alone decides, to the datagram."""
    link = _link()
    link.rx_clock = _Ticks(0.0)
    port = link.sock.getsockname()[1]
    stranger, friend = _sock(), _sock()
    try:
        link.admit(friend.getsockname())
        hb_len = len(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mavlink.MAVLink(None, 255, 190)))
        fit = links.RX_TURN_BYTES // hb_len
        _queue(port, stranger, friend, fit + 20)
        senders = [addr for _, addr in link.received()]
        assert friend.getsockname() in senders
        assert senders.count(stranger.getsockname()) == fit  # the byte budget, filled and not passed
        assert link.stats.rx_dropped == 21  # the oversize one and the 20 over the byte budget
        assert link.received() == [] and link.stats.rx_dropped == 21  # all of it read in the one turn
    finally:
        stranger.close()
        friend.close()
        link.close()


def test_that_the_wall_time_budgets_stop_parsing_strangers_and_then_reading_and_admitted_peers_are_parsed():
    """Each clock reading a quarter of ``RX_TURN_S``: strangers are parsed for ``RX_TURN_S`` only
    (well inside their byte budget), then dropped unparsed, and the turn stops reading at
    ``RX_DRAIN_S``, leaving the rest queued for the next turn; the admitted peer is parsed all the same."""
    link = _link()
    link.rx_clock = _Ticks(links.RX_TURN_S / 4)
    port = link.sock.getsockname()[1]
    stranger, friend = _sock(), _sock()
    try:
        link.admit(friend.getsockname())
        hb = _queue(port, stranger, friend, 100)
        assert 100 * len(hb) < 2 * links.RX_TURN_BYTES and links.RX_DRAIN_S > 4 * links.RX_TURN_S
        senders = [addr for _, addr in link.received()]
        assert friend.getsockname() in senders
        parsed = senders.count(stranger.getsockname())
        assert 1 <= parsed < links.RX_TURN_BYTES // len(hb)  # the time budget ended it, not the bytes
        first_turn = parsed + link.stats.rx_dropped
        assert parsed < link.stats.rx_dropped - 1  # strangers read past RX_TURN_S: dropped unparsed
        assert first_turn < 101  # the drain deadline: the turn stopped reading with datagrams queued
        later = []
        for _ in range(100):
            later += link.received()
        assert parsed + len(later) + link.stats.rx_dropped == 101  # every stranger datagram read once, in later turns
        assert all(addr == stranger.getsockname() for _, addr in later)
    finally:
        stranger.close()
        friend.close()
        link.close()


def test_that_an_admitted_peer_is_heard_at_once_through_a_flood_on_its_own_socket():
    """10,000 stranger datagrams queued on the listening socket: the admitted peer's heartbeat,
    sent after them, comes out of the first receive (its own connected socket, read first), the
    flooded listening socket is read for FLOOD_TURN_DATAGRAMS only, and what the kernel dropped
    for the full buffer is counted. Another socket binding the port without SO_REUSEADDR is still
    refused (two vehicles on one port stay an error)."""
    link = _link()
    port = link.sock.getsockname()[1]
    gcs, flood = _sock(), _sock()
    flood.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
    try:
        intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            intruder.bind(("127.0.0.1", port))
            raise AssertionError("a second plain bind on the link's port succeeded")
        except OSError:
            pass
        finally:
            intruder.close()
        link.admit(gcs.getsockname())
        for _ in range(10000):  # more than the 4 MB buffer (2 MB asked, doubled) holds of these
            try:
                flood.sendto(b"\xfd" + bytes(40), ("127.0.0.1", port))
            except BlockingIOError:
                time.sleep(0.0005)
        link._flooded_until = time.perf_counter() + 10.0  # as _count_strangers marks it
        hb = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mavlink.MAVLink(None, 255, 190))
        gcs.sendto(hb, ("127.0.0.1", port))
        time.sleep(0.05)
        dropped_before = link.stats.rx_dropped
        msgs = link.received()
        assert [m.get_type() for m, addr in msgs if addr == gcs.getsockname()] == ["HEARTBEAT"]
        assert link.stats.rx_bad < 5 * links.FLOOD_TURN_DATAGRAMS  # the flood: a few reads, not thousands
        assert link.stats.rx_dropped > dropped_before  # the kernel's drops for the full buffer, counted
    finally:
        gcs.close()
        flood.close()
        link.close()


def test_that_each_component_numbers_its_own_frames():
    """The autopilot (1) and the camera (100) interleaved on one link: each component's sequence
    counts up by one (pymavlink and QGroundControl count loss per system and component, so one
    shared counter would show the autopilot losing a frame at every camera frame)."""
    sent = []

    class Capture(links.Link):
        def send(self, frame, msg_name):
            sent.append(bytes(frame))

    link = Capture("capture", 7)
    for k in range(300):
        link.send_message(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))
        if k % 3 == 0:
            link.send_message(mavlink.MAVLink_heartbeat_message(30, 8, 0, 0, 4, 3), compid=100)
    parser = mavlink.MAVLink(None)
    seqs: dict = {}
    for frame in sent:
        m = parser.decode(bytearray(frame))
        seqs.setdefault(m.get_srcComponent(), []).append(m.get_seq())
    assert set(seqs) == {1, 100}
    for comp, got in seqs.items():
        assert got == [k % 256 for k in range(len(got))], comp

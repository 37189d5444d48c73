"""Ground links: where MAVLink frames to and from ground stations travel.

A link has a name, its own MAVLink encoder (so each link has its own packet sequence, as
MAVLink expects) and its own parser (a frame split over two datagrams of one link never mixes
with another's). Transports implement ``send(frame: bytes, msg_name: str)``; inbound bytes go
through ``feed(data) -> messages``; ``feed`` takes whole datagrams (or bus samples): a frame
never spans two of them, so bytes left over at the end of one are a truncated frame, counted
and dropped, and can never swallow the next sender's frame. The UDP link is PX4's: it listens on a port, sends to a
default peer and to every address heard from in the last ``PEER_TTL_S`` seconds. Any other
transport (the zenoh bus) subclasses ``Link`` and is added to the vehicle's link list.
"""
from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import common as mavlink

PEER_TTL_S = 10.0
MAX_DATAGRAM = 65535


class LinkStats:
    __slots__ = ("rx_frames", "rx_bad", "tx_frames", "tx_errors")

    def __init__(self) -> None:
        self.rx_frames = self.rx_bad = self.tx_frames = self.tx_errors = 0


class Link:
    """A ground link: per-link encoder and parser; subclasses implement ``send``."""

    def __init__(self, name: str, sysid: int, compid: int = 1) -> None:
        self.name = name
        self.encoder = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.stats = LinkStats()

    def send(self, frame: bytes, msg_name: str) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def sign_outgoing(self, key: bytes, link_id: int) -> None:
        """Sign every frame this link sends (MAVLink 2 signing, ``link_id`` in the signature)."""
        from mavreact.signing import sign_outgoing
        sign_outgoing(self.encoder, key, link_id)

    def send_message(self, msg, compid: int | None = None) -> None:
        """Pack ``msg`` with this link's sequence and send it; ``compid``: from another
        component of this vehicle (the camera, 100) than the autopilot's."""
        enc = self.encoder
        own = enc.srcComponent
        try:
            if compid is not None and compid != own:
                enc.srcComponent = compid
                try:
                    frame = msg.pack(enc)
                finally:
                    enc.srcComponent = own
            else:
                frame = msg.pack(enc)
        except Exception:  # a value the wire cannot carry: drop it, count it, never crash
            self.stats.tx_errors += 1
            return
        self.encoder.seq = (self.encoder.seq + 1) % 256  # pack() does not advance it; send() would
        self.send(frame, msg.get_type())

    def feed(self, data: bytes) -> list:
        """Parse one datagram; bad and truncated frames are counted and dropped."""
        out = []
        parser = self.parser
        try:
            msgs = parser.parse_buffer(data) or []
        except Exception:
            msgs = None
        if msgs is None or parser.buf_len() > 0:  # a parser error, or a frame cut short
            self.stats.rx_bad += 1
            parser.buf = bytearray()
            parser.buf_index = 0
            parser.expected_length = mavlink.HEADER_LEN_V1 + 2
            if msgs is None:
                return out
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.stats.rx_bad += 1
            else:
                self.stats.rx_frames += 1
                out.append(m)
        return out

    def fileno(self) -> int | None:
        """A file descriptor the loop select()s on (a socket, or a self-pipe written when frames
        arrive), or None: then ``receive`` is polled every loop turn (at least 50 Hz)."""
        return None

    def receive(self) -> list:
        """Inbound messages waiting now (never blocks)."""
        return []

    def close(self) -> None:
        pass


def parse_endpoint(text: str, what: str) -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port); raises ValueError naming ``what``."""
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{what}: expected HOST:PORT, got {text!r}")
    return host or "0.0.0.0", int(port)


class UdpLink(Link):
    """Listens on ``bind``; sends to ``default_peer`` (if any) and to recent peers."""

    def __init__(self, name: str, sysid: int, bind: tuple[str, int], default_peer: tuple[str, int] | None,
                 clock=time.monotonic) -> None:
        super().__init__(name, sysid)
        self.clock = clock
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(bind)
        except OSError as exc:
            self.sock.close()
            raise OSError(exc.errno, f"{name} link cannot listen on {bind[0]}:{bind[1]}: {exc.strerror}") from None
        self.sock.setblocking(False)
        self.bind = bind
        self.default_peer = default_peer
        self.peers: dict[tuple[str, int], float] = {}

    def fileno(self) -> int:
        return self.sock.fileno()

    def destinations(self) -> list[tuple[str, int]]:
        now = self.clock()
        stale = [a for a, t in self.peers.items() if now - t > PEER_TTL_S]
        for a in stale:
            del self.peers[a]
        dests = list(self.peers)
        if self.default_peer is not None and self.default_peer not in self.peers:
            dests.append(self.default_peer)
        return dests

    def send(self, frame: bytes, msg_name: str) -> None:
        for addr in self.destinations():
            try:
                self.sock.sendto(frame, addr)
                self.stats.tx_frames += 1
            except OSError:  # nobody listening (ICMP refused), buffer full: telemetry is best effort
                self.stats.tx_errors += 1

    def receive(self) -> list:
        """Drain the socket; returns the parsed messages."""
        out = []
        for _ in range(256):
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # ECONNREFUSED from an earlier send to a closed port
                continue
            self.peers[addr] = self.clock()
            out.extend(self.feed(data))
        return out

    def close(self) -> None:
        self.sock.close()

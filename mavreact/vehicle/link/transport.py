"""Ground links: where MAVLink frames to and from ground stations travel.

A link has a name, its own MAVLink encoder (so each link has its own packet sequence, as
MAVLink expects) and its own parser. Transports implement ``send(frame: bytes, msg_name: str)``;
inbound bytes go through ``feed(data) -> messages``; ``feed`` takes whole datagrams (or bus
samples): a frame never spans two of them, so parsing stops at the first byte that cannot
start a frame (``frames.split_frames``), counted as one bad frame, and can never swallow the
next sender's frame.

The UDP link is PX4's: it listens on a port, sends to a default peer and to the peers it has
admitted (at most ``MAX_PEERS``, each heard in the last ``PEER_TTL_S`` seconds; a new one
evicts the one heard least recently). A sender is admitted by the vehicle's rule
(``Vehicle.admits``: a valid HEARTBEAT, or with signing on a validly signed frame), not by
sending bytes, and kept by every valid frame it sends; a request from a sender not admitted is still answered: the
frames sent in answer also go to its address (``send_message(..., to=address)``, ``answer``).

The control loop comes first: each loop turn a UDP link reads for at most ``RX_DRAIN_S`` of
wall time and ``RX_TURN_DATAGRAMS`` datagrams, and parses from senders it has not admitted at
most ``RX_TURN_BYTES`` in at most ``RX_TURN_S``; a datagram beyond that, or longer than
``MAX_DATAGRAM_BYTES`` (before any parsing), is dropped and counted (``LinkStats.rx_dropped``).
Reading on without parsing keeps the socket drained, so the kernel does not drop an admitted
peer's datagram for a full buffer. Datagrams from admitted peers are always parsed, so a real
ground station's heartbeats still get through a flood. A link that gets more than ``FLOOD_DATAGRAMS`` per ``FLOOD_WINDOW_S`` from senders it
has not admitted is *flooded* (``flooded``): the vehicle then stops waking for it and polls it
once per control period instead, so the flood costs one batch read per step rather than a
wake-up per datagram. Each admitted peer has a connected socket of its own (``peer_sockets``),
read first and in full, so while flooded the listening socket is read for at most
``FLOOD_TURN_DATAGRAMS`` per turn and the kernel drops the rest (counted in ``rx_dropped``
through ``SO_MEMINFO``): the flood costs a few reads per turn, and a ground station already
admitted is never queued behind it. Any other transport (the zenoh bus) subclasses ``Link``.

Nobody listening: a default peer whose port is closed answers ICMP port unreachable, and then
gets only the heartbeat, once a second, until a datagram to it is not refused or it sends a
valid frame (``default_peer``: this is where we differ from PX4, which streams to its default
remote regardless); the streams of a link that has no other receiver are not built. A default
peer that speaks is present at once, whatever it sends (MAVSDK's first request comes before its
first heartbeat): a calibration's progress, which follows the command over many steps, reaches
it. An admitted peer whose port refuses is forgotten at once rather than streamed to for the rest
of ``PEER_TTL_S``, unless it speaks again in the same read. Answers always go.
"""
from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol.frames import split_frames
from mavreact.vehicle.link.default_peer import PROBE, DefaultPeer, numeric, read_refusals, report_refusals
from mavreact.vehicle.link.peer_sockets import PeerSockets, allow_peer_sockets, kernel_drops

PEER_TTL_S = 10.0
MAX_PEERS = 16  # per link
MAX_DATAGRAM_BYTES = 4096  # PX4 packs frames into datagrams up to its MTU of 1500; 64 kB is not a ground station
RX_TURN_S = 0.0003  # wall seconds one link may spend parsing senders not admitted per loop turn
RX_TURN_BYTES = 4096  # bytes parsed per loop turn from senders not admitted
RX_DRAIN_S = 0.002  # wall seconds one link may read per loop turn (reading unparsed costs ~2 µs a datagram)
RX_TURN_DATAGRAMS = 1024
FLOOD_WINDOW_S = 0.1
FLOOD_DATAGRAMS = 50  # datagrams from senders not admitted per FLOOD_WINDOW_S beyond which the link is flooded
FLOOD_HOLD_S = 1.0  # a flooded link is polled (not waited on) for this long after the last busy window
FLOOD_TURN_DATAGRAMS = 16  # datagrams read from the listening socket per turn while flooded (the kernel drops the rest)
RCVBUF_BYTES = 2 * 1024 * 1024  # the kernel keeps a burst while the loop flies


class LinkStats:
    """Running totals (never saturated): frames parsed and bad, datagrams dropped unparsed
    (over the turn's budget or too long), frames sent and failed, datagrams the kernel reports
    refused (ICMP port unreachable: nobody listens at that port)."""
    __slots__ = ("rx_frames", "rx_bad", "rx_unknown", "rx_dropped", "tx_frames", "tx_errors", "tx_refused")

    def __init__(self) -> None:
        self.rx_frames = self.rx_bad = self.rx_unknown = self.rx_dropped = self.tx_frames = self.tx_errors = 0
        self.tx_refused = 0


class Link:
    """A ground link: per-link encoder and parser, and its own telemetry schedule (``streams``,
    a ``streams.Scheduler`` of the link's ``profile``, as each PX4 mavlink instance has its
    streams and its mode); subclasses implement ``send``. The vehicle's telemetry timer wraps
    one tick's frames in ``hold()`` ... ``flush()``: a link that can send them together (the
    bus: one publication) does."""

    profile = "normal"  # streams.PROFILES
    _streams = None

    def __init__(self, name: str, sysid: int, compid: int = 1) -> None:
        self.name = name
        self.encoder = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink.MAVLink(None)
        self.parser.robust_parsing = True
        self.stats = LinkStats()
        self._component_seq: dict[int, int] = {}  # the next sequence number of each other component
        self.next_stranger_answer_s = 0.0  # wall time from which a sender not admitted may be answered again

    def send(self, frame: bytes, msg_name: str) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    @property
    def streams(self):
        """This link's telemetry schedule (``streams.Scheduler`` of ``profile``), made on first use."""
        if self._streams is None:
            from mavreact.vehicle.link.streams import Scheduler
            self._streams = Scheduler.for_profile(self.profile)
        return self._streams

    def has_receivers(self) -> bool:
        """Does anyone receive what this link sends now? The telemetry timer builds and packs
        nothing for a link nobody listens on (PX4's UDP instance sends nothing until it knows a
        partner); answers go regardless."""
        return True

    def receivable(self, due: list[str]) -> list[str]:
        """The streams of ``due`` (names) that someone on this link receives: all of them, or none
        (``has_receivers``); a UDP link whose default peer is absent keeps the heartbeat for it."""
        return due if due and self.has_receivers() else []

    def hold(self) -> None:
        """Frames sent from now to ``flush()`` may go together (default: each goes at once)."""

    def flush(self) -> None:
        """Send what ``hold()`` kept."""

    def sign_outgoing(self, key: bytes, link_id: int) -> None:
        """Sign every frame this link sends (MAVLink 2 signing, ``link_id`` in the signature)."""
        from mavreact.protocol.signing import sign_outgoing
        sign_outgoing(self.encoder, key, link_id)

    def send_message(self, msg, compid: int | None = None, to=None) -> None:
        """Pack ``msg`` with this link's sequence and send it; ``compid``: from another
        component of this vehicle (the camera, 100) than the autopilot's; ``to``: the address
        of the sender being answered, which gets it too (UDP links; admitted or not). Each component
        numbers its own frames (a receiver counts loss per system and component, as pymavlink
        and QGroundControl do): one counter shared by all would read as lost frames."""
        enc = self.encoder
        own = enc.srcComponent
        other = compid is not None and compid != own
        if other:
            own_seq = enc.seq
            enc.srcComponent, enc.seq = compid, self._component_seq.get(compid, 0)
        try:
            frame = msg.pack(enc)
        except Exception:  # a value the wire cannot carry: drop it, count it, never crash
            self.stats.tx_errors += 1
            return
        finally:
            if other:
                enc.srcComponent, enc.seq = own, own_seq
        if other:
            self._component_seq[compid] = (self._component_seq.get(compid, 0) + 1) % 256
        else:
            enc.seq = (enc.seq + 1) % 256  # pack() does not advance it; send() would
        if to is None:
            self.send(frame, msg.get_type())
        else:
            self.send_answer(frame, msg.get_type(), to)

    def send_answer(self, frame: bytes, msg_name: str, to) -> None:
        """``send``, and to the address ``to`` as well (only UDP links tell senders apart)."""
        self.send(frame, msg_name)

    def feed(self, data: bytes) -> list:
        """Parse one datagram; bad, unknown and truncated frames are counted and dropped."""
        frames, bad = split_frames(data)
        out = []
        unknown = 0
        decode = self.parser.decode
        for frame in frames:
            try:
                m = decode(bytearray(frame))
            except Exception:  # bad CRC, bad length, a payload that does not unpack
                bad += 1
                continue
            if isinstance(m, mavlink.MAVLink_unknown):
                # a message of another dialect or a newer one (MAVSDK's PLAY_TUNE_V2): legal, not
                # understood, ignored as PX4 ignores it; counted apart from bad input
                unknown += 1
                continue
            out.append(m)
        self.stats.rx_frames += len(out)
        self.stats.rx_bad += bad
        self.stats.rx_unknown += unknown
        return out

    def received(self) -> list:
        """``receive`` with each message's sender address: [(msg, address or None)] (only UDP
        links tell senders apart)."""
        return [(m, None) for m in self.receive()]

    def admit(self, addr) -> None:
        """The sender of a frame the vehicle's rule admits (only UDP links keep peers)."""

    def is_peer(self, addr) -> bool:
        return True

    def waitables(self) -> list:
        """What the loop select()s on for this link (UDP: its peers' sockets too)."""
        return [self]

    def ready_in(self, readable) -> bool:
        """Did ``select`` find this link readable?"""
        return self in readable

    def answer(self, msg, address) -> None:
        """Send ``msg`` to the sender at ``address`` only (UDP; other links have one peer)."""
        self.send_message(msg)

    def flooded(self, now_s: float) -> bool:
        """Is this link flooded by senders it has not admitted (see the module doc)?"""
        return False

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

    rx_clock = staticmethod(time.perf_counter)  # wall seconds of a receive turn's budgets (a test sets its own)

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
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        except OSError:
            pass
        allow_peer_sockets(self.sock)
        self.peer_socks = PeerSockets(self.sock.getsockname())
        self._kernel_drops = kernel_drops(self.sock) or 0
        self.bind = bind
        self.default_peer = default_peer
        self._default = None if default_peer is None else DefaultPeer(numeric(default_peer),
                                                                      f"vehicle {sysid} {name.upper()} link")
        self._refusals = default_peer is not None and report_refusals(self.sock)  # else it is never absent
        self.peers: dict[tuple[str, int], float] = {}  # admitted peer -> wall time last admitted
        self._buf = bytearray(MAX_DATAGRAM_BYTES + 1)
        self._view = memoryview(self._buf)
        self._window_s = 0.0  # perf_counter start of the current flood window
        self._window_count = 0  # datagrams from senders not admitted in it
        self._flooded_until = 0.0

    def flooded(self, now_s: float) -> bool:
        return now_s < self._flooded_until

    def fileno(self) -> int:
        return self.sock.fileno()

    def destinations(self) -> list[tuple[str, int]]:
        """Where telemetry goes now: the peers heard from lately, and the default peer unless it
        is absent (``default_peer``: then it gets only the heartbeat, see ``send``)."""
        now = self.clock()
        stale = [a for a, t in self.peers.items() if now - t > PEER_TTL_S]
        for a in stale:
            self._forget(a)
        dests = list(self.peers)
        dp = self._default
        if dp is not None and dp.addr not in self.peers and not self._default_absent(now):
            dests.append(dp.addr)
        return dests

    def default_absent(self) -> bool:
        """Did the default peer refuse (ICMP port unreachable) and nothing sent it since get through?"""
        return self._default_absent(self.clock())

    def _default_absent(self, now: float) -> bool:
        dp = self._default
        if dp is None or not dp.absent:
            return False
        if dp.confirm_due(now):
            self._read_refusals()
            dp.confirm()
        return dp.absent

    def is_peer(self, addr) -> bool:
        return addr in self.peers

    def has_receivers(self) -> bool:
        """A peer that takes the streams: one heard from lately, or the default one unless it is
        absent (it gets only the heartbeat: ``receivable``)."""
        return bool(self.destinations())

    def receivable(self, due: list[str]) -> list[str]:
        if not due or self.has_receivers():
            return due
        return [PROBE] if self._default is not None and PROBE in due else []  # the absent default peer's probe

    def answer(self, msg, address) -> None:
        addr = address
        if addr is None:
            return
        try:
            frame = msg.pack(self.encoder)
        except Exception:
            self.stats.tx_errors += 1
            return
        self.encoder.seq = (self.encoder.seq + 1) % 256
        self._send_to(frame, (addr,))
        self._sent_to_default(addr)

    def admit(self, addr, heard_s: float | None = None) -> None:
        """``addr`` joins (or stays in) the telemetry list, last heard at ``heard_s`` (on this
        link's clock; default now); a new peer beyond ``MAX_PEERS`` evicts the one heard least
        recently. A new peer gets its own connected socket (``peer_sockets``)."""
        peers = self.peers
        if addr not in peers:
            if len(peers) >= MAX_PEERS:
                self._forget(min(peers, key=peers.get))
            self.peer_socks.open(addr)
            if self._default is not None and addr == self._default.addr:
                self._default.present("sent a heartbeat")
        peers[addr] = self.clock() if heard_s is None else heard_s

    def _forget(self, addr) -> None:
        del self.peers[addr]
        self.peer_socks.close(addr)

    def waitables(self) -> list:
        """What the loop select()s on for this link: it and its peers' sockets."""
        return [self, *self.peer_socks.sockets()]

    def ready_in(self, readable) -> bool:
        if self in readable:
            return True
        socks = self.peer_socks.by_addr
        return bool(socks) and any(s in readable for s in socks.values())

    def send(self, frame: bytes, msg_name: str) -> None:
        dp = self._default
        if msg_name == PROBE and dp is not None and dp.absent:
            self.send_answer(frame, msg_name, dp.addr)  # the probe: a ground station that starts later sees us
        else:
            self._send_to(frame, self.destinations())

    def send_answer(self, frame: bytes, msg_name: str, to) -> None:
        dests = self.destinations()
        if to not in dests:
            dests.append(to)
        self._send_to(frame, dests)
        self._sent_to_default(to)

    def _sent_to_default(self, addr) -> None:
        dp = self._default
        if dp is not None and dp.absent and addr == dp.addr:
            dp.sent(self.clock())  # an answer to it is a probe too

    def _send_to(self, frame: bytes, dests) -> None:
        sendto, stats = self.sock.sendto, self.stats
        for addr in dests:
            try:
                sendto(frame, addr)
                stats.tx_frames += 1
            except OSError as exc:
                # an earlier datagram was refused (IP_RECVERR): the kernel says so on this call,
                # whatever its destination; read the refusals, and send this one again
                if self._refusals and not isinstance(exc, BlockingIOError) and self._read_refusals():
                    try:
                        sendto(frame, addr)
                        stats.tx_frames += 1
                        continue
                    except OSError:
                        pass
                stats.tx_errors += 1  # buffer full, no route: telemetry is best effort

    def _read_refusals(self) -> int:
        """Read the socket's error queue (``default_peer``); how many errors it held."""
        count, refused = read_refusals(self.sock)
        for addr in refused:
            self._refused(addr)
        return count

    def _refused(self, addr) -> None:
        """The kernel reports a datagram to ``addr`` refused: nobody listens at that port."""
        self.stats.tx_refused += 1
        if addr in self.peers:
            self._forget(addr)  # gone: not streamed to for the rest of PEER_TTL_S
        dp = self._default
        if dp is not None and addr == dp.addr:
            dp.refused(self.clock())

    def receive(self) -> list:
        return [m for m, _ in self.received()]

    def received(self) -> list:
        """One loop turn's share of the socket (see the module doc): [(parsed message, its
        sender's address)]."""
        out = []
        recv = self.sock.recvfrom_into
        buf, view, peers, stats = self._buf, self._view, self.peers, self.stats
        limit = len(buf)
        clock = self.rx_clock
        start = clock()
        deadline = start + RX_DRAIN_S
        parse_until = start + RX_TURN_S
        budget = RX_TURN_BYTES
        strangers = 0

        def take(n: int, addr) -> None:
            if n >= limit:
                stats.rx_dropped += 1
            else:
                self._parsed(bytes(view[:n]), addr, out)

        got = self.peer_socks.read(buf, limit, take, RX_TURN_DATAGRAMS, self._refused) if self.peer_socks.by_addr else 0
        flooded = self.flooded(start)
        if flooded:
            self._count_kernel_drops()
        turn = FLOOD_TURN_DATAGRAMS if flooded else RX_TURN_DATAGRAMS - got
        empty = True
        for _ in range(turn):
            try:
                n, addr = recv(buf, limit)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # an earlier send refused (ECONNREFUSED: ``default_peer``)
                if self._refusals:
                    self._read_refusals()
                continue
            empty = False
            if n >= limit:  # longer than MAX_DATAGRAM_BYTES (the kernel cut it): never parsed
                stats.rx_dropped += 1
                strangers += 1
            elif addr in peers:
                self._parsed(bytes(view[:n]), addr, out)
            elif n <= budget and clock() < parse_until:
                budget -= n
                strangers += 1
                self._parsed(bytes(view[:n]), addr, out)
            else:
                strangers += 1
                stats.rx_dropped += 1
            if clock() > deadline:
                break
        if strangers:
            self._count_strangers(start, strangers)
        if empty and self._refusals:
            self._read_refusals()  # woken with nothing to read: an error queued (else select would spin)
        return out

    def _count_kernel_drops(self) -> None:
        drops = kernel_drops(self.sock)
        if drops is not None and drops > self._kernel_drops:
            self.stats.rx_dropped += drops - self._kernel_drops
            self._kernel_drops = drops

    def _count_strangers(self, now_s: float, count: int) -> None:
        if now_s - self._window_s > FLOOD_WINDOW_S:
            self._window_s, self._window_count = now_s, 0
        self._window_count += count
        if self._window_count > FLOOD_DATAGRAMS:
            self._flooded_until = now_s + FLOOD_HOLD_S

    def _parsed(self, data: bytes, addr, out: list) -> None:
        msgs = self.feed(data)
        if msgs:
            dp = self._default
            if dp is not None and dp.absent and addr == dp.addr:
                dp.present("spoke")  # its port is open: what follows its request reaches it (PX4: the first sender)
            for m in msgs:
                out.append((m, addr))

    def close(self) -> None:
        self.peer_socks.close_all()
        self.sock.close()

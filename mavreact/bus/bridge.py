"""``mavreact bridge``: one vehicle of the bus as a plain MAVLink UDP endpoint.

QGroundControl or MAVProxy on a machine without zenoh flies the vehicle through it:

- ``--udp udpout:HOST:PORT`` sends the vehicle's frames to HOST:PORT (QGC listens on 14550)
  and takes the replies that come back to the bridge's socket;
- ``--udp udpin:HOST:PORT`` (or ``udp:``) listens on HOST:PORT and sends to every address
  heard from in the last 10 s, as the vehicle's own GCS port does.

Frames pass byte for byte in both directions, so MAVLink signing holds end to end: the bridge
neither signs nor checks.

A vehicle's bus link streams the fleet profile (a few messages at a few Hz), which is not what
a ground station on UDP expects from a PX4 GCS link. With ``streams="normal"`` (``mavreact
bridge``'s default, ``--streams``) the bridge asks the vehicle, on its bus link, for the normal
profile's rates (``MAV_CMD_SET_MESSAGE_INTERVAL`` per stream, from component 240, the UDP
bridge's), as QGroundControl would ask, and gives the defaults back (interval 0) when it stops.
The rates are the bus link's, so every subscriber of that vehicle on the bus gets them meanwhile.
"""
from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mavreact.contract import GCS_SYSID
from mavreact.errors import UserError

from .discovery import DiscoveryIncomplete, list_vehicles
from .frames import split_frames
from .inbox import Inbox
from .keys import DEFAULT_FLEET, FRAME_ENCODING, batch_selector, check_sysid, in_key
from .session import Mode, close_quietly, open_session
from .signals import install_stop_signals, restore_signals

PEER_TIMEOUT_S = 10.0
BRIDGE_COMPID = 240  # MAV_COMP_ID_UDP_BRIDGE
UDP_MAX = 65535


@dataclass(frozen=True)
class UdpUrl:
    """A parsed ``udpin:HOST:PORT`` / ``udpout:HOST:PORT`` URL (``udp:`` means ``udpin:``)."""

    listen: bool
    host: str
    port: int

    def __str__(self) -> str:
        return f"{'udpin' if self.listen else 'udpout'}:{self.host}:{self.port}"


def parse_udp_url(url: str) -> UdpUrl:
    """``'udpin:0.0.0.0:14560'`` -> ``UdpUrl(True, '0.0.0.0', 14560)``; UserError if malformed."""
    scheme, _, rest = str(url).partition(":")
    host, _, port_text = rest.rpartition(":")
    if scheme not in ("udp", "udpin", "udpout") or not host or not port_text.isdigit():
        raise UserError(f"--udp {url!r} must look like udpin:HOST:PORT or udpout:HOST:PORT")
    port = int(port_text)
    if not 1 <= port <= 65535 and not (port == 0 and scheme != "udpout"):
        raise UserError(f"--udp {url!r}: port {port} is not in 1..65535")
    return UdpUrl(scheme != "udpout", host, port)


def choose_vehicle(session, fleet: str, sysid: int | None, wait_s: float) -> int:
    """``sysid`` if given, else the only vehicle alive on the bus (waiting up to ``wait_s``)."""
    if sysid is not None:
        try:
            return check_sysid(sysid)
        except ValueError as exc:
            raise UserError(f"--sysid: {exc}") from None
    deadline = time.monotonic() + wait_s
    while True:
        try:
            alive = list_vehicles(session, fleet, timeout_s=0.5)
            unanswered = None
        except DiscoveryIncomplete as exc:  # a partial list must not pick "the only vehicle"
            alive, unanswered = [], exc
        if len(alive) == 1:
            return alive[0]
        if len(alive) > 1:
            raise UserError(f"several vehicles on fleet {fleet!r} ({', '.join(map(str, alive))}): pick one with --sysid")
        if time.monotonic() >= deadline:
            if unanswered is not None:
                raise UserError(f"{unanswered} on fleet {fleet!r} for {wait_s:g} s (is the router overloaded?)")
            raise UserError(f"no vehicle alive on fleet {fleet!r} after {wait_s:g} s (is one running?)")
        time.sleep(0.2)


class Bridge:
    """Forwards frames between vehicle ``sysid``'s bus keys and a UDP socket (``step`` pumps once)."""

    def __init__(self, session, *, fleet: str, sysid: int, udp: UdpUrl, streams: str = "fleet") -> None:
        import zenoh

        self.sysid = sysid
        self.udp = udp
        self.to_udp = 0
        self.to_bus = 0
        self._peers: dict[tuple[str, int], float] = {}
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._inbox: Inbox[bytes] = Inbox(8192)
        self._subscriber = None
        try:
            if udp.listen:
                self._sock.bind((udp.host, udp.port))
                self.destination = None
            else:
                self.destination = (socket.gethostbyname(udp.host), udp.port)
            self._sock.setblocking(False)
            self._publisher = session.declare_publisher(
                in_key(fleet, sysid), encoding=zenoh.Encoding(FRAME_ENCODING),
                congestion_control=zenoh.CongestionControl.BLOCK)
            inbox = self._inbox
            self._subscriber = session.declare_subscriber(  # the batched key, cut into frames
                batch_selector(fleet, sysid), lambda sample: inbox.put_many(split_frames(sample.payload.to_bytes())))
        except OSError as exc:
            self.close()
            raise UserError(f"--udp {udp}: {exc.strerror or exc}") from None
        except Exception:
            self.close()
            raise

        self._asked: list[tuple[int, float]] = []
        if streams == "normal":
            self.ask_streams(normal_rates_over_fleet())

    def ask_streams(self, rates: dict[int, float]) -> None:
        """``MAV_CMD_SET_MESSAGE_INTERVAL`` to the vehicle's bus link for each message id and rate
        (Hz) of ``rates``; ``close`` gives the defaults back."""
        from pymavlink.dialects.v20 import common as mavlink2
        enc = mavlink2.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=BRIDGE_COMPID)
        for msg_id, rate in rates.items():
            self._command(enc, msg_id, 1e6 / rate)
            self._asked.append((msg_id, rate))

    def _command(self, enc, msg_id: int, interval_us: float) -> None:
        from pymavlink.dialects.v20 import common as mavlink2
        msg = mavlink2.MAVLink_command_long_message(self.sysid, 1, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                    msg_id, interval_us, 0, 0, 0, 0, 0)
        frame = msg.pack(enc)
        enc.seq = (enc.seq + 1) % 256
        try:
            self._publisher.put(frame)
        except Exception:  # noqa: BLE001 - best effort: the bridge forwards whatever the vehicle streams
            pass

    @property
    def local_address(self) -> tuple[str, int]:
        return self._sock.getsockname()

    def step(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for traffic on either side and forward it."""
        readable, _, _ = select.select([self._sock, self._inbox.fileno()], [], [], timeout_s)
        if self._sock in readable:
            self._from_udp()
        frames = self._inbox.drain()
        if frames:
            self._to_udp(frames)

    def _from_udp(self) -> None:
        now = time.monotonic()
        while True:
            try:
                data, addr = self._sock.recvfrom(UDP_MAX)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. ICMP port unreachable reported on a udpout socket
                return
            self._peers[addr] = now
            for frame in split_frames(data):
                self._publisher.put(frame)
                self.to_bus += 1

    def _to_udp(self, frames: list[bytes]) -> None:
        if self.destination is not None:
            targets = [self.destination]
        else:
            now = time.monotonic()
            self._peers = {a: t for a, t in self._peers.items() if now - t <= PEER_TIMEOUT_S}
            targets = list(self._peers)
        for frame in frames:
            for addr in targets:
                try:
                    self._sock.sendto(frame, addr)
                    self.to_udp += 1
                except OSError:
                    pass

    def close(self) -> None:
        if getattr(self, "_asked", None) and getattr(self, "_publisher", None) is not None:
            from pymavlink.dialects.v20 import common as mavlink2
            enc = mavlink2.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=BRIDGE_COMPID)
            for msg_id, _ in self._asked:
                self._command(enc, msg_id, 0)  # the link's default again
            self._asked = []
        for entity in (self._subscriber, getattr(self, "_publisher", None)):
            if entity is not None:
                try:
                    entity.undeclare()
                except Exception:  # noqa: BLE001
                    pass
        self._subscriber = None
        self._publisher = None
        self._sock.close()
        self._inbox.close()


def normal_rates_over_fleet() -> dict[int, float]:
    """{message id: rate Hz} of the normal profile's streams whose rate the fleet profile lowers
    or leaves off (what a ground station on UDP expects and the bus link does not send)."""
    from mavreact.protocol.stream_rates import FLEET_RATES, NORMAL_RATES, STREAM_MSG_ID
    return {STREAM_MSG_ID[name]: rate for name, rate in NORMAL_RATES.items()
            if rate > 0 and FLEET_RATES.get(name, 0.0) < rate}


def run_bridge(*, udp: str, endpoint: str | None = None, config_file: str | Path | None = None,
               fleet: str = DEFAULT_FLEET, sysid: int | None = None, wait_s: float = 10.0, streams: str = "fleet",
               stop: threading.Event | None = None, say: Callable[[str], None] | None = None) -> int:
    """Run the bridge until ``stop`` is set or SIGINT/SIGTERM; returns the exit status."""
    say = say or (lambda line: print(line, flush=True))
    url = parse_udp_url(udp)
    stop = stop or threading.Event()
    previous = install_stop_signals(stop)
    session = None
    bridge = None
    try:
        session = open_session(Mode.CLIENT, connect=[endpoint] if endpoint else [], config_file=config_file)
        vid = choose_vehicle(session, fleet, sysid, wait_s)
        bridge = Bridge(session, fleet=fleet, sysid=vid, udp=url, streams=streams)
        host, port = bridge.local_address
        where = f"listening on udp {host}:{port}" if url.listen else f"sending to udp {url.host}:{url.port}"
        say(f"bridge: vehicle {vid} of fleet {fleet} over zenoh {endpoint or config_file or 'default'}, {where}")
        while not stop.is_set():
            bridge.step(0.2)
        return 0
    finally:
        if bridge is not None:
            bridge.close()
        close_quietly(session)
        restore_signals(previous)

"""A ground-side MAVLink connection over the zenoh bus that quacks like ``mavutil``.

:class:`GroundLink` is a ``pymavlink.mavutil.mavfile``: ``.mav`` is a MAVLink 2 encoder whose
``*_send`` methods publish on ``<fleet>/<sysid>/mav/in``; ``recv_match(type=, blocking=,
timeout=, condition=)``, ``recv_msg()``, ``wait_heartbeat()``, ``messages``,
``target_system``, ``setup_signing()``, ``close()`` behave as on a UDP connection, reading the
frames the vehicle publishes batched on ``<fleet>/<sysid>/mav/out`` (each batch cut into its
frames here, so ``recv()`` still gives one frame). So a ground tool written for
``mavutil.mavlink_connection("udpout:127.0.0.1:18570")`` runs over the bus unchanged::

    with GroundLink.connect(sysid=1, endpoint="tcp/127.0.0.1:7447") as link:
        link.wait_heartbeat(timeout=5)
        link.mav.command_long_send(link.target_system, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)

``sysid=None`` watches the whole fleet (``<fleet>/*/mav/out``); writes then go to the
vehicle ``link.target_system`` points at (the first heartbeat's, or set it yourself).
Fleet discovery through liveliness lives in :mod:`mavreact.bus.discovery`, re-exported here.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.contract import GCS_COMPID, GCS_SYSID
from mavreact.errors import UserError

from .discovery import FleetWatcher, VehicleEvent, list_vehicles  # noqa: F401 - re-exported
from .frames import split_frames
from .inbox import Inbox
from .keys import DEFAULT_FLEET, FRAME_ENCODING, batch_selector, check_fleet, check_sysid, in_key
from .session import Mode, close_quietly, open_session, undeclare_quietly

if TYPE_CHECKING:  # pragma: no cover
    import zenoh

VEHICLE_COMPID = 1


class GroundLink(mavutil.mavfile):
    """mavutil-compatible connection to vehicle ``sysid`` (or the whole fleet) over ``session``.

    :param session: an open zenoh client session (closed by :meth:`close` if ``owns_session``).
    :param sysid: vehicle to talk to, or ``None`` for every vehicle of the fleet.
    :param fleet: first key chunk, default ``mavreact``.
    :param source_system: MAVLink sysid of this ground tool (default 255).
    :param source_component: MAVLink compid of this ground tool (default 190, mission planner).
    :param capacity: received frames kept at most before the oldest are dropped.
    """

    def __init__(self, session: zenoh.Session, *, sysid: int | None, fleet: str = DEFAULT_FLEET,
                 source_system: int = GCS_SYSID, source_component: int = GCS_COMPID,
                 owns_session: bool = False, capacity: int = 8192) -> None:
        import zenoh

        self.fleet = check_fleet(fleet)
        self._zenoh = zenoh
        self._session = session
        self._owns_session = owns_session
        self._inbox: Inbox[bytes] = Inbox(capacity)
        self._publishers: dict[int, zenoh.Publisher] = {}
        self._encoding = zenoh.Encoding(FRAME_ENCODING)
        self._closed = False
        self._subscriber = None
        watched = None if sysid is None else check_sysid(sysid)
        address = f"zenoh:{self.fleet}/{watched if watched is not None else '*'}"
        super().__init__(self._inbox.fileno(), address, source_system=source_system,
                         source_component=source_component, input=False)
        # MAVLink 2 whatever MAVLINK20/MAVLINK_DIALECT say, as every mavreact link speaks.
        self.mav = mavlink2.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True
        self.WIRE_PROTOCOL_VERSION = "2.0"
        self.first_byte = False  # no dialect auto-switching on the first byte
        if watched is not None:
            self.target_system = watched
            self.target_component = VEHICLE_COMPID
        inbox = self._inbox
        try:
            # The callback only cuts the batch into frames for the inbox: no blocking, no zenoh call.
            self._subscriber = session.declare_subscriber(
                batch_selector(self.fleet, watched), lambda sample: inbox.put_many(split_frames(sample.payload.to_bytes())))
        except Exception:
            self.close()
            raise

    @classmethod
    def connect(cls, *, sysid: int | None, fleet: str = DEFAULT_FLEET,
                endpoint: str | Sequence[str] | None = None, config_file: str | Path | None = None,
                source_system: int = GCS_SYSID, source_component: int = GCS_COMPID) -> GroundLink:
        """Open a client session to the router at ``endpoint`` (and/or ``config_file``) and
        return a link that closes it on :meth:`close`. Raises ``UserError`` if unreachable."""
        connect = [endpoint] if isinstance(endpoint, str) else list(endpoint or [])
        session = open_session(Mode.CLIENT, connect=connect, config_file=config_file)
        try:
            return cls(session, sysid=sysid, fleet=fleet, source_system=source_system,
                       source_component=source_component, owns_session=True)
        except Exception:
            close_quietly(session)
            raise

    @property
    def session(self) -> zenoh.Session:
        """The zenoh session this link uses (e.g. to open a :class:`FleetWatcher` on it)."""
        return self._session

    # --- the mavfile transport interface --------------------------------------------------

    def recv(self, n=None) -> bytes:
        """One received frame, or ``b""`` if none is waiting (the wake-up pipe is then cleared,
        so a ``select()`` on ``fd`` sleeps until the next frame instead of spinning)."""
        frame = self._inbox.pop()
        if frame is None:
            self._inbox.wait(0)  # clears the wake-ups; a frame queued meanwhile is taken just below
            frame = self._inbox.pop()
        return b"" if frame is None else frame

    def recv_msg(self):
        """The next parsed message, or ``None`` if no frame is waiting (never blocks)."""
        self.pre_message()
        msg = self.mav.parse_char(self.recv())
        if msg is not None:
            self.post_message(msg)
        return msg

    def select(self, timeout) -> bool:
        """Wait up to ``timeout`` seconds for a frame; True if one is waiting."""
        return self._inbox.wait(timeout)

    def write(self, buf) -> None:
        """Publish one encoded frame on ``<fleet>/<target_system>/mav/in``."""
        if self._closed:
            raise UserError(f"{self.address}: link is closed")
        target = self.target_system
        if not target:
            raise UserError(f"{self.address}: no vehicle selected (no heartbeat yet; set target_system)")
        publisher = self._publishers.get(target)
        if publisher is None:
            publisher = self._session.declare_publisher(
                in_key(self.fleet, target), encoding=self._encoding,
                congestion_control=self._zenoh.CongestionControl.BLOCK)
            self._publishers[target] = publisher
        publisher.put(bytes(buf))

    @property
    def dropped(self) -> int:
        """Received frames dropped because nobody read them fast enough."""
        return self._inbox.dropped

    def close(self) -> None:
        """Undeclare the subscriber and publishers, close an owned session. Idempotent."""
        if self._closed:
            return
        self._closed = True
        undeclare_quietly(self._subscriber, *self._publishers.values())
        self._publishers.clear()
        if self._owns_session:
            close_quietly(self._session)
        self._inbox.close()

"""The vehicle's side of the zenoh bus: one more ground link for the controller.

A :class:`VehicleBus` publishes every frame the vehicle sends to its ground stations on
``<fleet>/<sysid>/mav/out/<MSG_NAME>`` (``application/octet-stream``, never blocking: the
control loop must not wait on the network), queues the frames published on
``<fleet>/<sysid>/mav/in`` for the vehicle's own parser, and holds the liveliness token
``<fleet>/@live/<sysid>`` while open.

It is a link in the vehicle's sense: ``send(frame, msg_name)`` out, ``drain()`` in, and
``fileno()`` to wait on it in the vehicle's ``select()`` loop::

    with VehicleBus.connect(sysid=1, endpoint="tcp/127.0.0.1:7447") as bus:
        bus.send(frame, "HEARTBEAT")
        for frame in bus.drain():
            parser.parse_buffer(frame)
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from .inbox import Inbox
from .keys import DEFAULT_FLEET, FRAME_ENCODING, check_fleet, check_sysid, in_key, live_key, out_key
from .session import Mode, close_quietly, open_session, undeclare_quietly

if TYPE_CHECKING:  # pragma: no cover
    import zenoh


class VehicleBus:
    """Bus link of vehicle ``sysid`` in ``fleet``, over an open client ``session``.

    :param session: an open zenoh session (injected; closed by :meth:`close` only if
        ``owns_session``).
    :param sysid: the vehicle's MAVLink system id (1..255).
    :param fleet: first key chunk, default ``mavreact``.
    :param capacity: inbound frames kept at most before the oldest are dropped.
    """

    name = "zenoh"

    def __init__(self, session: zenoh.Session, *, sysid: int, fleet: str = DEFAULT_FLEET,
                 owns_session: bool = False, capacity: int = 4096) -> None:
        import zenoh

        self.fleet = check_fleet(fleet)
        self.sysid = check_sysid(sysid)
        self._zenoh = zenoh
        self._session = session
        self._owns_session = owns_session
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._encoding = zenoh.Encoding(FRAME_ENCODING)
        self.published = 0
        self.publish_errors = 0
        self._closed = False
        self._inbox: Inbox[bytes] = Inbox(capacity)
        inbox = self._inbox
        try:
            # The callback only copies the payload into the inbox: no blocking, no zenoh call.
            self._subscriber = session.declare_subscriber(
                in_key(self.fleet, self.sysid), lambda sample: inbox.put(sample.payload.to_bytes()))
            self._token = session.liveliness().declare_token(live_key(self.fleet, self.sysid))
        except Exception:
            self.close()
            raise

    @classmethod
    def connect(cls, *, sysid: int, fleet: str = DEFAULT_FLEET, endpoint: str | Sequence[str] | None = None,
                config_file: str | Path | None = None, capacity: int = 4096) -> VehicleBus:
        """Open a client session to the router at ``endpoint`` (and/or ``config_file``) and
        return a bus that closes it on :meth:`close`. Raises ``UserError`` if unreachable."""
        connect = [endpoint] if isinstance(endpoint, str) else list(endpoint or [])
        session = open_session(Mode.CLIENT, connect=connect, config_file=config_file)
        try:
            return cls(session, sysid=sysid, fleet=fleet, owns_session=True, capacity=capacity)
        except Exception:
            close_quietly(session)
            raise

    # --- outbound ------------------------------------------------------------------------

    def publish(self, msg_name: str, frame: bytes) -> None:
        """Publish one MAVLink 2 ``frame`` of type ``msg_name``; never blocks (dropped if the
        link is congested), never raises once the bus is open (errors are counted)."""
        if self._closed:
            return
        publisher = self._publishers.get(msg_name)
        try:
            if publisher is None:
                publisher = self._session.declare_publisher(
                    out_key(self.fleet, self.sysid, msg_name), encoding=self._encoding,
                    congestion_control=self._zenoh.CongestionControl.DROP)
                self._publishers[msg_name] = publisher
            publisher.put(bytes(frame))
            self.published += 1
        except Exception:  # noqa: BLE001 - the control loop must survive a broken bus
            self.publish_errors += 1

    def send(self, frame: bytes, msg_name: str) -> None:
        """The vehicle's link interface: same as :meth:`publish` with arguments swapped."""
        self.publish(msg_name, frame)

    # --- inbound -------------------------------------------------------------------------

    def drain(self) -> list[bytes]:
        """Every frame received on ``<fleet>/<sysid>/mav/in`` since the last call, oldest first."""
        return self._inbox.drain()

    def fileno(self) -> int:
        """Readable when frames may be waiting (wait on it with ``select()``)."""
        return self._inbox.fileno()

    @property
    def dropped(self) -> int:
        """Inbound frames dropped because the inbox was full."""
        return self._inbox.dropped

    # --- lifetime ------------------------------------------------------------------------

    def close(self) -> None:
        """Drop the liveliness token, undeclare everything, close an owned session. Idempotent."""
        if self._closed:
            return
        self._closed = True
        undeclare_quietly(getattr(self, "_token", None), getattr(self, "_subscriber", None), *self._publishers.values())
        self._publishers.clear()
        if self._owns_session:
            close_quietly(self._session)
        self._inbox.close()

    def __enter__(self) -> VehicleBus:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

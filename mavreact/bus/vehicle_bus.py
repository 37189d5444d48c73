"""The vehicle's side of the zenoh bus: one more ground link for the controller.

A :class:`VehicleBus` publishes every frame the vehicle sends to its ground stations
(``application/octet-stream``, never blocking: the control loop must not wait on the network),
queues the frames published on ``<fleet>/<sysid>/mav/in`` for the vehicle's own parser, and
holds the liveliness token ``<fleet>/@live/<sysid>`` while open.

Frames go out batched: between ``hold()`` and ``flush()`` (one telemetry tick) they are
published together, concatenated, in one put on ``<fleet>/<sysid>/mav/out``; a frame sent
outside a hold (a command's answer) goes at once, a batch of one. The project's own subscribers
read that key. (While nobody subscribes to either, ``listened`` is False and the vehicle's
telemetry timer skips the bus link altogether.) The contract keys ``<fleet>/<sysid>/mav/out/<MSG_NAME>`` carry each frame alone
too, but only while someone subscribes to one of them: the vehicle watches the zenoh *matching
status* of a publisher declared on ``<fleet>/<sysid>/mav/out/*`` (never put on), which the router
keeps true while any subscriber's key expression meets a per-message key. So a third-party tool
subscribing to ``mavreact/3/mav/out/ATTITUDE`` gets its frames, and a fleet whose subscribers all
read the batched key pays one put per vehicle per tick instead of one per frame. (A subscriber
on ``.../mav/out/**`` meets both keys and gets each frame twice: subscribe to one or the other.)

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
from .keys import (
    DEFAULT_FLEET,
    FRAME_ENCODING,
    batch_key,
    check_fleet,
    check_sysid,
    in_key,
    live_key,
    out_key,
    out_selector,
)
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
        self.batches = 0  # puts on the batched key
        self._closed = False
        self._held: list | None = None  # (msg_name, frame) kept between hold() and flush()
        self._batch = None
        self._watch = None
        self._watch_listener = None
        self.per_message = False  # does anyone subscribe to a per-message key (matching status)?
        self.batch_matching = False  # does anyone subscribe to the batched key?
        self._batch_listener = None
        self._inbox: Inbox[bytes] = Inbox(capacity)
        inbox = self._inbox
        try:
            # The callback only copies the payload into the inbox: no blocking, no zenoh call.
            self._subscriber = session.declare_subscriber(
                in_key(self.fleet, self.sysid), lambda sample: inbox.put(sample.payload.to_bytes()))
            self._token = session.liveliness().declare_token(live_key(self.fleet, self.sysid))
            self._batch = session.declare_publisher(batch_key(self.fleet, self.sysid), encoding=self._encoding,
                                                    congestion_control=zenoh.CongestionControl.DROP)
            self._batch_listener = self._batch.declare_matching_listener(self._on_batch_matching)
            self.batch_matching = bool(self._batch.matching_status.matching)
            # never put on: its matching status says whether a per-message key has a subscriber
            self._watch = session.declare_publisher(out_selector(self.fleet, self.sysid))
            self._watch_listener = self._watch.declare_matching_listener(self._on_matching)
            self.per_message = bool(self._watch.matching_status.matching)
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

    def _on_matching(self, status) -> None:
        # zenoh's callback thread: one attribute set, no zenoh call, nothing that blocks
        self.per_message = bool(status.matching)

    def _on_batch_matching(self, status) -> None:
        self.batch_matching = bool(status.matching)

    @property
    def listened(self) -> bool:
        """Does anyone subscribe to what this vehicle publishes (either key)?"""
        return self.batch_matching or self.per_message

    def publish(self, msg_name: str, frame: bytes) -> None:
        """Publish one MAVLink 2 ``frame`` of type ``msg_name`` (kept for the batch while held);
        never blocks (dropped if the link is congested), never raises once the bus is open
        (errors are counted)."""
        if self._closed:
            return
        if self._held is not None:
            self._held.append((msg_name, frame))
            return
        self._put([(msg_name, frame)])

    def hold(self) -> None:
        """Keep the frames published from now on for one batch (``flush``)."""
        if self._held is None:
            self._held = []

    def flush(self) -> None:
        """Publish the frames kept since ``hold()``: one put of them all on the batched key
        (and each on its per-message key while someone listens there)."""
        held, self._held = self._held, None
        if held and not self._closed:
            self._put(held)

    def _put(self, frames: list) -> None:
        try:
            self._batch.put(b"".join(frame for _, frame in frames))
            self.batches += 1
            self.published += len(frames)
        except Exception:  # noqa: BLE001 - the control loop must survive a broken bus
            self.publish_errors += len(frames)
        if not self.per_message:
            return
        for msg_name, frame in frames:
            publisher = self._publishers.get(msg_name)
            try:
                if publisher is None:
                    publisher = self._session.declare_publisher(
                        out_key(self.fleet, self.sysid, msg_name), encoding=self._encoding,
                        congestion_control=self._zenoh.CongestionControl.DROP)
                    self._publishers[msg_name] = publisher
                publisher.put(bytes(frame))
            except Exception:  # noqa: BLE001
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
        undeclare_quietly(getattr(self, "_token", None), getattr(self, "_subscriber", None),
                          self._watch_listener, self._watch, self._batch_listener, self._batch,
                          *self._publishers.values())
        self._publishers.clear()
        if self._owns_session:
            close_quietly(self._session)
        self._inbox.close()

    def __enter__(self) -> VehicleBus:
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

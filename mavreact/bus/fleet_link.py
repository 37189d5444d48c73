"""One ground connection to a whole fleet over the bus: what a dashboard needs.

A :class:`FleetLink` is a :class:`GroundLink` with ``sysid=None`` (it reads the frames of
every vehicle, batched on ``<fleet>/*/mav/out``) that also follows the liveliness tokens
(:class:`FleetWatcher`) and routes what it writes: a frame for one vehicle (a non-zero
``target_system``, e.g. ``PARAM_REQUEST_READ``) goes to that vehicle's ``mav/in``; a frame
for everyone (``HEARTBEAT``, target 0) goes to every vehicle alive, as a UDP ground station's
heartbeat reaches every vehicle that hears it. So a ground station's heartbeat keeps each
vehicle's data-link failsafe quiet, as on UDP.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink2

from mavreact.contract import GCS_COMPID, GCS_SYSID
from mavreact.errors import UserError

from .discovery import FleetWatcher, VehicleEvent
from .ground_link import GroundLink
from .keys import DEFAULT_FLEET, FRAME_ENCODING, in_key
from .session import Mode, close_quietly, open_session

if TYPE_CHECKING:  # pragma: no cover
    import zenoh


def frame_target(decoder: mavlink2.MAVLink, frame: bytes) -> int:
    """The ``target_system`` of one encoded MAVLink frame, 0 when it has none (broadcast).

    :param decoder: a MAVLink object without a signing key (it only decodes).
    :raises ValueError: ``frame`` is not one valid MAVLink frame.
    """
    try:
        msg = decoder.decode(bytearray(frame))
    except mavlink2.MAVError as exc:
        raise ValueError(f"not a MAVLink frame: {exc}") from None
    return int(getattr(msg, "target_system", 0) or 0)


class FleetLink(GroundLink):
    """mavutil-compatible connection to every vehicle of ``fleet`` over ``session``.

    :param session: an open zenoh client session (closed by :meth:`close` if ``owns_session``).
    :param fleet: first key chunk, default ``mavreact``.
    :param source_system: MAVLink sysid of this ground tool (default 255).
    :param source_component: MAVLink compid of this ground tool (default 190).
    """

    # recv() returns one whole frame: a reader may parse it with ``mav.parse_buffer`` and skip
    # recv_msg()'s per-message bookkeeping (the dashboard does, as for UDP datagrams)
    recv_gives_whole_frames = True

    def __init__(self, session: zenoh.Session, *, fleet: str = DEFAULT_FLEET, source_system: int = GCS_SYSID,
                 source_component: int = GCS_COMPID, owns_session: bool = False, capacity: int = 65536) -> None:
        self._watcher: FleetWatcher | None = None
        self._routes: dict[int, zenoh.Publisher] = {}
        self._alive: set[int] = set()
        self._decoder = mavlink2.MAVLink(None)
        super().__init__(session, sysid=None, fleet=fleet, source_system=source_system,
                         source_component=source_component, owns_session=owns_session, capacity=capacity)
        try:
            self._watcher = FleetWatcher(session, self.fleet)
        except Exception:
            self.close()
            raise

    @classmethod
    def connect(cls, *, fleet: str = DEFAULT_FLEET, endpoint: str | Sequence[str] | None = None,
                config_file: str | Path | None = None, source_system: int = GCS_SYSID,
                source_component: int = GCS_COMPID, sysid=None) -> FleetLink:
        """Open a client session to the router at ``endpoint`` (and/or ``config_file``) and
        return a fleet link that closes it on :meth:`close`. Raises ``UserError`` if unreachable."""
        if sysid is not None:
            raise UserError("FleetLink watches the whole fleet: use GroundLink for one vehicle")
        connect = [endpoint] if isinstance(endpoint, str) else list(endpoint or [])
        session = open_session(Mode.CLIENT, connect=connect, config_file=config_file)
        try:
            return cls(session, fleet=fleet, source_system=source_system, source_component=source_component,
                       owns_session=True)
        except Exception:
            close_quietly(session)
            raise

    # --- liveliness ------------------------------------------------------------------------

    def poll_events(self) -> list[VehicleEvent]:
        """Vehicles that appeared or disappeared since the last call (liveliness), in order."""
        if self._watcher is None:
            return []
        events = self._watcher.poll()
        for event in events:
            (self._alive.add if event.alive else self._alive.discard)(event.sysid)
        return events

    def vehicles(self) -> list[int]:
        """Sorted sysids alive as of the last :meth:`poll_events`."""
        return sorted(self._alive)

    # --- writes ----------------------------------------------------------------------------

    def write(self, buf) -> None:
        """Publish one encoded frame to its target vehicle, or to every vehicle alive when it
        is for everyone (no ``target_system``, or 0). Frames for nobody alive are dropped."""
        if self._closed:
            raise UserError(f"{self.address}: link is closed")
        frame = bytes(buf)
        try:
            target = frame_target(self._decoder, frame)
        except ValueError:
            return
        for sysid in ([target] if target else sorted(self._alive)):
            self._route(sysid).put(frame)

    def _route(self, sysid: int) -> zenoh.Publisher:
        publisher = self._routes.get(sysid)
        if publisher is None:
            publisher = self.session.declare_publisher(
                in_key(self.fleet, sysid), encoding=self._zenoh.Encoding(FRAME_ENCODING),
                congestion_control=self._zenoh.CongestionControl.BLOCK)
            self._routes[sysid] = publisher
        return publisher

    def close(self) -> None:
        """Undeclare the watcher and every route, then close as a :class:`GroundLink`. Idempotent."""
        if self._watcher is not None:
            self._watcher.close()
        for publisher in self._routes.values():
            try:
                publisher.undeclare()
            except Exception:  # noqa: BLE001 - session may already be closed
                pass
        self._routes.clear()
        super().close()

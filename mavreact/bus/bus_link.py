"""The zenoh bus as one more ground link of the controller (``mavreact.vehicle.link.transport.Link``).

:class:`BusLink` gives the vehicle's loop what a UDP link gives it: ``send(frame, msg_name)``
publishes (batched per telemetry tick on ``<fleet>/<sysid>/mav/out``, and on the contract keys
``<fleet>/<sysid>/mav/out/<MSG_NAME>`` while someone listens there), ``fileno()`` is readable when frames
arrived on ``<fleet>/<sysid>/mav/in``, ``receive()`` parses them with the link's own parser
(same handling and signing rule as the UDP links), and the liveliness token lives as long as
the link. Its streams follow ``profile``: ``fleet`` (the default, ``--bus-profile``) streams
what the fleet dashboard draws at a few Hz (``mavreact.protocol.stream_rates.FLEET_RATES``), ``normal`` what a GCS link
streams; a ground tool on the bus that wants more asks (``SET_MESSAGE_INTERVAL``), as on UDP.
``mavreact controller --zenoh [ENDPOINT] [--zenoh-config FILE] [--fleet NAME]`` adds it after
the UDP links::

    links.append(BusLink.connect(sysid, endpoint=args.zenoh, config_file=args.zenoh_config,
                                 fleet=args.fleet))
"""
from __future__ import annotations

from pathlib import Path

from mavreact.vehicle.link.transport import Link

from .keys import DEFAULT_FLEET
from .vehicle_bus import VehicleBus


class BusLink(Link):
    """A vehicle ground link over a :class:`VehicleBus` (which it closes on :meth:`close`)."""

    def __init__(self, bus: VehicleBus, compid: int = 1, profile: str = "fleet") -> None:
        super().__init__("zenoh", bus.sysid, compid)
        from mavreact.protocol.stream_rates import profile_rates
        profile_rates(profile)  # ValueError naming the choices
        self.profile = profile
        self.bus = bus

    @classmethod
    def connect(cls, sysid: int, *, endpoint: str | None = None, config_file: str | Path | None = None,
                fleet: str = DEFAULT_FLEET, profile: str = "fleet") -> BusLink:
        """Open the vehicle's bus session; raises ``UserError`` if no router is reachable."""
        return cls(VehicleBus.connect(sysid=sysid, fleet=fleet, endpoint=endpoint, config_file=config_file),
                   profile=profile)

    def send(self, frame: bytes, msg_name: str) -> None:
        self.bus.publish(msg_name, frame)
        self.stats.tx_frames = self.bus.published
        self.stats.tx_errors = self.bus.publish_errors

    def has_receivers(self) -> bool:
        """Anyone subscribed to the vehicle's frames (zenoh matching status)."""
        return self.bus.listened

    def hold(self) -> None:
        self.bus.hold()

    def flush(self) -> None:
        self.bus.flush()
        self.stats.tx_frames = self.bus.published
        self.stats.tx_errors = self.bus.publish_errors

    def fileno(self) -> int:
        return self.bus.fileno()

    def receive(self) -> list:
        out = []
        for frame in self.bus.drain():
            out.extend(self.feed(frame))
        return out

    def close(self) -> None:
        self.bus.close()

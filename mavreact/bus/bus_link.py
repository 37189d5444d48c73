"""The zenoh bus as one more ground link of the controller (``mavreact.vehicle.link.transport.Link``).

:class:`BusLink` gives the vehicle's loop what a UDP link gives it: ``send(frame, msg_name)``
publishes on ``<fleet>/<sysid>/mav/out/<MSG_NAME>``, ``fileno()`` is readable when frames
arrived on ``<fleet>/<sysid>/mav/in``, ``receive()`` parses them with the link's own parser
(same handling and signing rule as the UDP links), and the liveliness token lives as long as
the link. ``mavreact controller --zenoh [ENDPOINT] [--zenoh-config FILE] [--fleet NAME]``
adds it after the UDP links::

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

    def __init__(self, bus: VehicleBus, compid: int = 1) -> None:
        super().__init__("zenoh", bus.sysid, compid)
        self.bus = bus

    @classmethod
    def connect(cls, sysid: int, *, endpoint: str | None = None, config_file: str | Path | None = None,
                fleet: str = DEFAULT_FLEET) -> BusLink:
        """Open the vehicle's bus session; raises ``UserError`` if no router is reachable."""
        return cls(VehicleBus.connect(sysid=sysid, fleet=fleet, endpoint=endpoint, config_file=config_file))

    def send(self, frame: bytes, msg_name: str) -> None:
        self.bus.publish(msg_name, frame)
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

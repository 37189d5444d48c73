"""The zenoh bus as one more ground link of the controller (``mavreact.vehicle.links.Link``).

:class:`BusLink` gives the vehicle's loop what a UDP link gives it: ``send(frame, msg_name)``
publishes on ``<fleet>/<sysid>/mav/out/<MSG_NAME>``, ``fileno()`` is readable when frames
arrived on ``<fleet>/<sysid>/mav/in``, ``receive()`` parses them with the link's own parser
(same handling and signing rule as the UDP links), and the liveliness token lives as long as
the link. Wiring it into the controller is one line after the UDP links are built::

    links.append(BusLink.connect(sysid, endpoint=args.zenoh, config_file=args.zenoh_config,
                                 fleet=args.fleet))

``python -m mavreact.bus.vehicle_link --zenoh ENDPOINT [--zenoh-config FILE] [--fleet NAME]
-- CONTROLLER_ARGS...`` runs ``mavreact controller CONTROLLER_ARGS`` with that link added
(what the bus benchmark uses until the controller takes ``--zenoh`` itself).
"""
from __future__ import annotations

import sys
from pathlib import Path

from mavreact.vehicle.links import Link

from .keys import DEFAULT_FLEET
from .vehicle_bus import VehicleBus


class BusLink(Link):
    """A vehicle ground link over a :class:`VehicleBus` (which it closes on :meth:`close`)."""

    def __init__(self, bus: VehicleBus, compid: int = 1) -> None:
        super().__init__("zenoh", bus.sysid, compid)
        self.bus = bus

    @classmethod
    def connect(cls, sysid: int, *, endpoint: str | None = None, config_file: str | Path | None = None,
                fleet: str = DEFAULT_FLEET) -> "BusLink":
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


def main(argv: list[str] | None = None) -> int:
    """``mavreact controller`` with a bus link added (see the module docstring)."""
    import argparse
    import signal

    from mavreact.commands import controller
    from mavreact.errors import UserError

    from .session import add_bus_arguments

    argv = list(sys.argv[1:] if argv is None else argv)
    split = argv.index("--") if "--" in argv else len(argv)
    ours, rest = argv[:split], argv[split + 1:]
    p = argparse.ArgumentParser(prog="python -m mavreact.bus.vehicle_link")
    add_bus_arguments(p)
    bus_args = p.parse_args(ours)
    cp = argparse.ArgumentParser(prog="controller")
    controller.register(cp.add_subparsers(dest="command"))
    args = cp.parse_args(["controller", *rest])
    try:
        vehicle = controller.build_vehicle(args)
        try:
            vehicle.links.append(BusLink.connect(vehicle.sysid, endpoint=bus_args.zenoh,
                                                 config_file=bus_args.zenoh_config, fleet=bus_args.fleet))
        except BaseException:
            vehicle.close()
            raise
    except UserError as exc:
        print(f"controller: error: {exc}", file=sys.stderr)
        return exc.exit_code
    signal.signal(signal.SIGTERM, vehicle.stop)
    signal.signal(signal.SIGINT, vehicle.stop)
    print(f"controller instance {vehicle.instance} sysid {vehicle.sysid} on zenoh "
          f"{bus_args.zenoh or bus_args.zenoh_config or 'default'} fleet {bus_args.fleet}", flush=True)
    try:
        vehicle.run()  # closes every link (the bus link too) when it returns
    finally:
        if args.timing:
            controller._write_timing(args.timing, vehicle)
    return 0


if __name__ == "__main__":
    sys.exit(main())

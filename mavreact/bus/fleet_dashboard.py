"""``mavreact dashboard --zenoh [ENDPOINT]``: the live dashboard over the bus, for a fleet.

The same :class:`LiveDashboard` (tracker, views, keys, tlog) fed by one :class:`FleetLink`:
every vehicle's frames through one subscriber, the fleet pane one line per vehicle, the
selected one's detail pane below. Liveliness decides who is there: a vehicle whose token goes
(it stopped, or its process died) leaves the fleet pane at once instead of lingering as a
lost link; one that appears joins with its first messages. Without a terminal, each arrival
and departure is one plain line (``vehicle 3 joined the bus`` / ``vehicle 3 left the bus``).
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from mavreact.dashboard.live import LiveDashboard

from .discovery import VehicleEvent
from .fleet_link import FleetLink


class BusDashboard(LiveDashboard):
    """A :class:`LiveDashboard` over ``link`` whose vehicles are the ones alive on the bus.

    :param link: the fleet link (the caller closes it).
    :param sysids: show only these vehicles (None: every vehicle of the fleet).
    Other keyword arguments go to :class:`LiveDashboard` (``tlog``, ``out``, ``interactive`` ...).
    """

    def __init__(self, link: FleetLink, sysids: Sequence[int] | None = None, **kw: Any) -> None:
        super().__init__([link], sysids=sysids, **kw)
        self.link = link
        self._only = frozenset(sysids) if sysids else None
        self._gone: set[int] = set()
        self.events: list[VehicleEvent] = []

    def step(self, timeout_s: float) -> None:
        """Take the liveliness changes, forget the vehicles that left, then one dashboard step."""
        for event in self.link.poll_events():
            if self._only is not None and event.sysid not in self._only:
                continue
            self.events.append(event)
            if event.alive:
                self._gone.discard(event.sysid)
            else:
                self._gone.add(event.sysid)
                if self.selected == event.sysid:
                    self.selected = None
            if not self.interactive:
                print(f"vehicle {event.sysid} {'joined' if event.alive else 'left'} the bus", file=self.out,
                      flush=True)
        # a frame that was on its way when the token went must not bring a departed vehicle back
        for sysid in self._gone.intersection(self.tracker.sysids):
            self.tracker.forget(sysid)
        super().step(timeout_s)


def run_bus_dashboard(args: argparse.Namespace, tlog: Any = None) -> int:
    """Run the dashboard over the bus the parsed arguments name (``--zenoh``, ``--zenoh-config``,
    ``--fleet``, ``--sysid``, ``--duration``); returns the exit status."""
    from mavreact.errors import UserError

    from .keys import check_fleet
    try:
        check_fleet(args.fleet)
    except ValueError as exc:
        raise UserError(f"--fleet: {exc}") from None
    link = FleetLink.connect(fleet=args.fleet, endpoint=args.zenoh, config_file=args.zenoh_config)
    try:
        return BusDashboard(link, sysids=args.sysid, tlog=tlog).run(args.duration)
    finally:
        link.close()

"""The bus dashboard's fleet view costs what the screen shows: 40 simulated vehicles on the bus
(``mavreact.bench.fleet_feed``, each with its liveliness token and the fleet profile's streams,
batched), a dashboard drawing on a 100x20 console: every vehicle is known (heartbeats are always
decoded) and counted in the fleet pane, the vehicles on screen have their positions, the ones
off screen are counted by their frame headers but not decoded (no position taken), and their
frames are not lost."""
from __future__ import annotations

import io
import sys
import time

import pytest
from bus_helpers import start_router, wait_for_log
from rich.console import Console
from rich.live import Live

from mavreact.bus.fleet_dashboard import BusDashboard
from mavreact.bus.fleet_link import FleetLink
from mavreact.dashboard.views import on_screen, render_dashboard

pytestmark = pytest.mark.integration

VEHICLES = 40
HEIGHT = 20


def test_that_the_fleet_view_decodes_only_the_vehicles_on_screen(processes):
    endpoint, _ = start_router(processes)
    feed = processes.start(sys.executable, "-m", "mavreact.bench.fleet_feed", "--zenoh", endpoint,
                           "--vehicles", str(VEHICLES), "--seconds", "60", name="fleet-feed")
    wait_for_log(processes, feed, "fleet feed:")
    out = io.StringIO()
    with FleetLink.connect(endpoint=endpoint) as link:
        dash = BusDashboard(link, out=out, interactive=False)
        console = Console(file=out, width=100, height=HEIGHT, force_terminal=True)
        dash._console = console  # draw as on a terminal of 100x20, without one
        dash._live = Live(console=console, auto_refresh=False, transient=False)  # never started: renders only
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (len(dash.tracker.sysids) == VEHICLES and dash.frames_skipped > 200):
            dash.step(dash.period_s)
        mark = time.monotonic()  # the whole fleet known: from here on, only the screen's vehicles are decoded
        while time.monotonic() < mark + 2.5:
            dash.step(dash.period_s)
        dash._live = None
    sysids = dash.tracker.sysids
    assert sysids == list(range(1, VEHICLES + 1))
    shown = on_screen(sysids, HEIGHT)
    assert len(shown) < VEHICLES / 2  # the screen holds a part of the fleet
    assert dash.frames_skipped > 200
    snap = {v.sysid: v for v in dash.tracker.snapshot(time.monotonic()).vehicles}
    assert all(snap[s].pos_ned_m is not None for s in shown)
    hidden = [s for s in sysids if s not in shown]

    def decoded_since(sysid: int, mtype: str) -> int:
        return sum(t > mark for t in dash.tracker._vehicles[sysid].arrivals.get(mtype, ()))
    assert all(decoded_since(s, "LOCAL_POSITION_NED") >= 2 for s in shown)
    assert all(decoded_since(s, "LOCAL_POSITION_NED") == 0 for s in hidden)  # off screen: not decoded
    assert all(decoded_since(s, "HEARTBEAT") >= 1 for s in hidden)  # but their heartbeats are
    assert all(snap[s].link.lost == 0 for s in sysids)  # the undecoded frames still count, none lost
    drawn = io.StringIO()
    Console(file=drawn, width=100, height=HEIGHT).print(render_dashboard(
        dash.tracker.snapshot(time.monotonic(), shown), 100, HEIGHT, total=len(sysids)))
    text = drawn.getvalue()
    assert f"fleet: {VEHICLES} vehicles" in text and f"... {VEHICLES - len(shown)} more" in text
    assert f"V{shown[0]:<3d}" in text and f"V{hidden[-1]:<3d}" not in text

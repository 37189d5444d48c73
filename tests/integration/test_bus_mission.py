"""Many machines, on one, with real vehicles: two ``mavreact router`` processes on two loopback
ports (B connected to A), two vehicles (sitl + ``controller --zenoh A``) behind A, and the
mission tools as users run them behind B: ``mavreact mission upload --zenoh B``, ``start``,
``arm``. The mission is flown across the two routers: every item reached in order on each
vehicle, the mission complete, the vehicle landed and disarmed. With MAVLink 2 signing (the
controllers' ``--signing-key``) the signature travels end to end across the bus: an unsigned
``arm`` from behind B is refused, the signed tools are obeyed."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
import time

import pytest
from bus_helpers import start_router
from conftest import REPO, allocate_instance
from pymavlink.dialects.v20 import common as mavlink2
from vehicle_helpers import start_pair, sysid_of

from mavreact.bus.fleet_link import FleetLink
from mavreact.mission.files import load_mission

pytestmark = [pytest.mark.integration, pytest.mark.slow]

SIGNING = importlib.util.find_spec("mavreact.protocol.signing") is not None
# home row, takeoff to 3 m, a waypoint 4 m north (accept 1 m), land there
MISSION = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1
1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1
2\t0\t3\t16\t0\t1\t0\t0\t47.397778\t8.545594\t3\t1
3\t0\t3\t21\t0\t0\t0\t0\t47.397778\t8.545594\t0\t1
"""


def run_all(argvs: list[list[str]], timeout: float = 40.0) -> list[subprocess.CompletedProcess]:
    """Run ``mavreact`` command lines concurrently (one per vehicle); wait for all."""
    procs = [subprocess.Popen([sys.executable, "-m", "mavreact", *a], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, cwd=REPO) for a in argvs]
    out = []
    for argv, p in zip(argvs, procs):
        stdout, stderr = p.communicate(timeout=timeout)
        out.append(subprocess.CompletedProcess(argv, p.returncode, stdout, stderr))
    return out


def pump(link: FleetLink, seconds: float, on_message) -> None:
    """Read the fleet for ``seconds``, a GCS heartbeat to every vehicle each 0.5 s."""
    end = time.monotonic() + seconds
    next_hb = 0.0
    while time.monotonic() < end:
        if time.monotonic() >= next_hb:
            next_hb = time.monotonic() + 0.5
            link.poll_events()
            link.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        msg = link.recv_match(blocking=True, timeout=0.05)
        if msg is not None and msg.get_type() != "BAD_DATA" and on_message(msg):
            return


def test_that_a_mission_flies_across_two_routers(processes, tmp_path):
    vehicles_side, _ = start_router(processes)
    ground_side, _ = start_router(processes, "--connect", vehicles_side)
    key = tmp_path / "fleet.key"
    key.write_text("two routers, one fleet\n")  # a passphrase line (hashed as MAVProxy does)
    signing = ["--signing-key", str(key)] if SIGNING else []
    base = allocate_instance(2)
    sysids = [sysid_of(base), sysid_of(base + 1)]
    for k in range(2):
        start_pair(processes, base + k, sitl_args=("--initial-position", f"0,{3 * k},0"),
                   controller_args=("--zenoh", vehicles_side, *signing))
    mission = tmp_path / "short.waypoints"
    mission.write_text(MISSION)
    items = load_mission(mission)

    with FleetLink.connect(endpoint=ground_side) as link:
        deadline = time.monotonic() + 30
        while set(link.vehicles()) != set(sysids):  # liveliness crosses both routers
            assert time.monotonic() < deadline, f"vehicles on the bus: {link.vehicles()}"
            link.poll_events()
            time.sleep(0.05)

        def tools(*args: str, sign: bool = True):
            return run_all([[*args, "--zenoh", ground_side, "--sysid", str(s), *(signing if sign else [])]
                            for s in sysids])

        if SIGNING:
            refused = tools("arm", sign=False)
            assert [r.returncode for r in refused] == [1, 1], [r.stderr for r in refused]
            assert all("DENIED" in r.stderr for r in refused), [r.stderr for r in refused]
        for step in (("mission", "upload", str(mission)), ("start",), ("arm",)):
            done = tools(*step)
            assert [r.returncode for r in done] == [0, 0], [r.stderr for r in done]

        reached = {s: [] for s in sysids}
        complete = {s: False for s in sysids}
        disarmed = {s: False for s in sysids}
        last = len(items) - 1

        def take(msg) -> bool:
            s = msg.get_srcSystem()
            if s not in reached:
                return False
            kind = msg.get_type()
            if kind == "MISSION_ITEM_REACHED" and (not reached[s] or reached[s][-1] != msg.seq):
                reached[s].append(msg.seq)
            elif kind == "MISSION_CURRENT" and reached[s][-1:] == [last]:
                complete[s] = complete[s] or msg.mission_state == mavlink2.MISSION_STATE_COMPLETE
            elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and complete[s]:
                disarmed[s] = not msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
            return all(disarmed.values())

        pump(link, 90, take)
    for s in sysids:
        assert reached[s] == list(range(len(items))), f"vehicle {s} reached {reached[s]}"
        assert complete[s], f"vehicle {s}: mission not reported complete"
        assert disarmed[s], f"vehicle {s}: not landed and disarmed at the end"

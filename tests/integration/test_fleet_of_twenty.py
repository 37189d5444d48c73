"""A fleet of 20 over the bus (issue "Fifty vehicles"): ``mavreact up --vehicles 20`` on a router
of its own, every vehicle given a mission over the bus (upload, start, arm) and flown to a loiter;
then, while all 20 are in the air, every vehicle answers a command (``MAV_CMD_DO_CHANGE_SPEED``)
and takes a new mission upload, checked by download, and is still flying afterwards.

The vehicles fly on the truth estimator with ideal sensors: what is guarded here is the bus serving
a fleet (20 links' commands, mission transfers and telemetry at once through one router), not the
EKF; at ``--speed 1`` the fleet costs under a core, so the test can run beside others (a loaded
machine slows sim time in lockstep, which changes no answer here)."""
from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
import zenoh
from bus_helpers import start_router, wait_for_log
from conftest import allocate_instance, free_udp_port
from pymavlink.dialects.v20 import common as mavlink2
from vehicle_helpers import sysid_of

from mavreact.bus.fleet_link import FleetLink
from mavreact.bus.ground_link import GroundLink
from mavreact.ground import command_client, mission_client
from mavreact.ground.connection import connect
from mavreact.mission.files import load_mission, same_items

pytestmark = [pytest.mark.integration, pytest.mark.slow]

FLEET = 20
LOITER_M = 3.0
DEG_PER_M = 1.0 / 111_320.0  # latitude degrees per metre north (enough for 2-3 m offsets)


def mission_text(lat: float, lon: float, alt_m: float, north_m: float, height_m: float, takeoff: bool) -> str:
    """QGC WPL: home, (takeoff here,) a loiter without end ``north_m`` north at ``height_m``."""
    rows = [f"0\t1\t0\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt_m:.2f}\t1"]
    if takeoff:
        rows.append(f"{len(rows)}\t0\t3\t22\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{height_m:g}\t1")
    rows.append(f"{len(rows)}\t0\t3\t17\t0\t0\t0\t0\t{lat + north_m * DEG_PER_M:.7f}\t{lon:.7f}\t{height_m:g}\t1")
    return "QGC WPL 110\n" + "\n".join(rows) + "\n"


def keep_heartbeating(link: FleetLink, stop: threading.Event) -> None:
    """The ground station's heartbeat to the whole fleet every 0.5 s (its data link stays up)."""
    while not stop.wait(0.5):
        link.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def airborne(link: FleetLink, sysids: list[int], height_m: float, timeout_s: float) -> dict[int, float]:
    """Wait until every vehicle's GLOBAL_POSITION_INT says it is above ``height_m``; their heights."""
    heights: dict[int, float] = {}
    deadline = time.monotonic() + timeout_s
    while not all(heights.get(s, 0.0) > height_m for s in sysids):
        low = sorted(s for s in sysids if heights.get(s, 0.0) <= height_m)
        assert time.monotonic() < deadline, f"not above {height_m} m: {low} (heights {heights})"
        msg = link.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.2)
        if msg is not None and msg.get_srcSystem() in sysids:
            heights[msg.get_srcSystem()] = msg.relative_alt / 1000.0
    return heights


def test_that_every_vehicle_of_twenty_answers_a_command_and_a_mission_upload_while_the_fleet_flies(
        processes, tmp_path):
    endpoint, _ = start_router(processes)
    base = allocate_instance(FLEET)
    sysids = [sysid_of(base + k) for k in range(FLEET)]
    up = processes.mavreact("up", "--vehicles", str(FLEET), "--speed", "1", "--instance", str(base),
                            "--gcs-port", str(free_udp_port()), "--zenoh", endpoint,
                            "--log-dir", str(tmp_path / "logs"), "--sensors", "ideal", "--estimator", "truth")
    wait_for_log(processes, up, "Ctrl-C stops everything", timeout_s=60)

    session = zenoh.open(zenoh.Config.from_json5(f'{{mode: "client", connect: {{endpoints: ["{endpoint}"]}}}}'))
    stop = threading.Event()
    try:
        with FleetLink.connect(endpoint=endpoint) as fleet:
            deadline = time.monotonic() + 60
            while set(fleet.vehicles()) != set(sysids):
                assert time.monotonic() < deadline, f"on the bus: {sorted(fleet.vehicles())}"
                fleet.poll_events()
                time.sleep(0.1)
            beat = threading.Thread(target=keep_heartbeating, args=(fleet, stop), daemon=True)
            beat.start()
            try:
                def fly(sysid: int) -> str:
                    conn = connect(f"bus vehicle {sysid}", sysid, timeout_s=30,
                                   link=GroundLink(session, sysid=sysid))
                    home = command_client.request_home(conn, timeout_s=3.0, retries=5)
                    assert home is not None, f"vehicle {sysid}: no HOME_POSITION over the bus"
                    path = tmp_path / f"first-{sysid}.waypoints"
                    path.write_text(mission_text(home.lat_deg, home.lon_deg, home.alt_m, 2.0, LOITER_M, takeoff=True))
                    up_ = mission_client.upload(conn, load_mission(path))
                    assert up_.ok, f"vehicle {sysid}: first upload: {up_.message()}"
                    for step in (command_client.start_mission, command_client.arm):
                        outcome = step(conn)
                        assert outcome.ok, f"vehicle {sysid}: {step.__name__}: {outcome.message()}"
                    links[sysid] = (conn, home)
                    return "flying"

                def while_flying(sysid: int) -> str:
                    conn, home = links[sysid]
                    speed = command_client.send_command(conn, mavlink2.MAV_CMD_DO_CHANGE_SPEED, (1, 1.5, -1, 0, 0, 0, 0))
                    assert speed.ok, f"vehicle {sysid}: DO_CHANGE_SPEED in flight: {speed.message()}"
                    path = tmp_path / f"second-{sysid}.waypoints"
                    path.write_text(mission_text(home.lat_deg, home.lon_deg, home.alt_m, -2.0, LOITER_M + 1, takeoff=False))
                    items = load_mission(path)
                    up_ = mission_client.upload(conn, items)
                    assert up_.ok, f"vehicle {sysid}: upload in flight: {up_.message()}"
                    down = mission_client.download(conn)
                    assert down.ok and same_items(items, down.items), f"vehicle {sysid}: download after: {down.message()}"
                    return "answered"

                links: dict[int, tuple] = {}
                with ThreadPoolExecutor(max_workers=FLEET) as pool:
                    assert list(pool.map(fly, sysids)) == ["flying"] * FLEET
                airborne(fleet, sysids, LOITER_M - 1.0, timeout_s=90)
                with ThreadPoolExecutor(max_workers=FLEET) as pool:
                    assert list(pool.map(while_flying, sysids)) == ["answered"] * FLEET
                # still flying, every one of them, after the commands and the new missions
                airborne(fleet, sysids, LOITER_M - 1.0, timeout_s=30)
            finally:
                stop.set()
                beat.join(timeout=5)  # before the link closes under it
    finally:
        stop.set()
        session.close()

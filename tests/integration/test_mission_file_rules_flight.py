"""The mission-file rules that change what is flown (docs/mission-file-rules.md), flown by a real
``mavreact sitl`` + ``mavreact controller`` with the real ``mavreact mission upload`` /
``set-current`` commands: a QGC WPL file written for it whose home line is 0, 0 (rule 8: the
vehicle's own home is used), whose sequence numbers skip (rule 6: renumbered by position) and
one of whose waypoints has autocontinue 0 (rule 4: PX4's navigator holds there until the
mission is continued by a new current item)."""
from __future__ import annotations

import math
import subprocess
import sys
import time

import pytest
from conftest import REPO
from vehicle_helpers import Client, download_items, standby_vehicle

from mavreact.mission import geo
from mavreact.mission.files.checks import format_deg_e7
from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, MissionItem
from sitl.geodesy import DEFAULT_HOME, Home

pytestmark = [pytest.mark.integration, pytest.mark.slow]
HOME = Home(*DEFAULT_HOME)  # where the sitl starts: the vehicle's home, which the file does not name
ALT_M = 5.0
WP1_NE, WP2_NE = (15.0, 0.0), (15.0, 15.0)


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    yield from standby_vehicle(tmp_path_factory, "file-rules-vehicle")


def _cli(c: Client, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mavreact", "mission", *args, "--connect",
                           f"udpout:127.0.0.1:{18570 + c.instance}"], cwd=REPO, capture_output=True, text=True,
                          timeout=60)


def _wpl_point(n: float, e: float) -> tuple[str, str]:
    x, y = geo.ned_to_global_item_xy(n, e, HOME)
    return format_deg_e7(x), format_deg_e7(y)


def _target(ne) -> tuple[float, float, float]:
    x, y = geo.ned_to_global_item_xy(*ne, HOME)
    return geo.item_ned(MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, x=x, y=y, z=ALT_M), HOME)


def test_that_a_wpl_file_without_home_with_skipped_numbers_and_a_held_waypoint_flies_as_px4(vehicle, tmp_path):
    c = vehicle
    (la1, lo1), (la2, lo2) = _wpl_point(*WP1_NE), _wpl_point(*WP2_NE)
    path = tmp_path / "rules.waypoints"
    path.write_text("QGC WPL 110\n" + "\n".join([
        "0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1",                       # home 0, 0: the writer knew none
        f"1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t{ALT_M:g}\t1",
        f"2\t0\t3\t16\t0\t0.5\t0\t0\t{la1}\t{lo1}\t{ALT_M:g}\t0",     # autocontinue 0
        f"5\t0\t3\t16\t0\t0.5\t0\t0\t{la2}\t{lo2}\t{ALT_M:g}\t1",     # 3 and 4 skipped
        "6\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1"]) + "\n")
    up = _cli(c, "upload", str(path))
    assert up.returncode == 0, up.stderr
    assert "warning: line 2: home is 0, 0" in up.stderr and "sequence number 5 where 3 was expected" in up.stderr
    back = download_items(c)
    assert [(m.seq, m.command, m.autocontinue) for m in back] == [(0, 22, 1), (1, 16, 0), (2, 16, 1), (3, 21, 1)]

    for name, value in (("MPC_TKO_SPEED", 3.0), ("MPC_LAND_SPEED", 1.5)):
        c.set_param(name, value)
    assert c.command(400, 1) == 0  # arm
    assert c.set_mode("MISSION") == 0
    reached: list[int] = []
    texts: list[str] = []
    position = None

    def watch(m) -> bool:
        nonlocal position
        if m.get_type() == "STATUSTEXT":  # long texts come as chunks sharing an id
            if m.id and m.chunk_seq > 0 and texts:
                texts[-1] += m.text
            else:
                texts.append(m.text)
        if m.get_type() == "LOCAL_POSITION_NED":
            position = (m.time_boot_ms, (m.x, m.y, m.z))
        elif m.get_type() == "MISSION_ITEM_REACHED" and (not reached or reached[-1] != m.seq):
            reached.append(m.seq)
        return bool(reached) and reached[-1] == 1
    c.wait(watch, 90, "item 1 reached")
    assert reached == [0, 1]

    # held at item 1: for a while of flight nothing goes on, the vehicle stays at the waypoint
    c.wait(lambda m: (watch(m), m.get_type() == "LOCAL_POSITION_NED")[1], 5, "position")  # every message watched
    start_ms = position[0]
    currents = set()
    deadline = time.monotonic() + 6.0
    while time.monotonic() < deadline:
        m = c.pump()
        if m is None:
            continue
        watch(m)
        if m.get_type() == "MISSION_CURRENT":
            currents.add(m.seq)
    held_s = (position[0] - start_ms) / 1000.0
    assert held_s >= 10.0, f"only {held_s} s of flight watched"
    assert reached == [0, 1] and currents == {1}
    assert math.dist(position[1], _target(WP1_NE)) < 1.0, position  # flown from the vehicle's own home
    assert c.armed()
    # said at mission start (PX4's feasibility warnings) and when the item held, as STATUSTEXT warnings
    assert "item 1: autocontinue 0: the mission holds at it until continued" in texts, texts
    assert "holding at item 1 (autocontinue 0): set item 2 current to continue" in texts, texts

    cont = _cli(c, "set-current", "2")
    assert cont.returncode == 0, cont.stderr
    arrived = {}

    def on(m) -> bool:
        watch(m)
        if reached and reached[-1] == 2 and 2 not in arrived and position is not None:
            arrived[2] = position[1]
        return m.get_type() == "HEARTBEAT" and reached[-1:] == [3] and not c.armed()
    c.wait(on, 120, "the rest of the mission and the landing")
    assert reached == [0, 1, 2, 3]
    assert math.dist(arrived[2], _target(WP2_NE)) < 2.0, arrived


def test_that_mission_download_to_wpl_writes_the_vehicles_home_exactly(vehicle, tmp_path):
    """Rule 10: the home line is the vehicle's HOME_POSITION to its last digit (degE7, mm), as
    text that reads back to the very numbers, whatever precision other writers use."""
    c = vehicle
    path = tmp_path / "in.waypoints"
    path.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.36326210\t149.16523780\t584.09\t1\n"
                    "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1\n")
    assert _cli(c, "upload", str(path)).returncode == 0
    c.drain()
    c.mav.command_long_send(c.sysid, 1, 512, 0, 242, 0, 0, 0, 0, 0, 0)  # REQUEST_MESSAGE HOME_POSITION
    hp = c.wait_type("HOME_POSITION", 5)
    out = tmp_path / "out.waypoints"
    down = _cli(c, "download", str(out))
    assert down.returncode == 0, down.stderr
    lat, lon, alt = out.read_text().splitlines()[1].split("\t")[8:11]
    assert (float(lat), float(lon), float(alt)) == (hp.latitude / 1e7, hp.longitude / 1e7, hp.altitude / 1000)
    assert len(lat.partition(".")[2]) <= 7 and len(lon.partition(".")[2]) <= 7  # no noise digits

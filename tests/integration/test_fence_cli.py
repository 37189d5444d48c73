"""``mavreact mission upload|download|clear`` with a QGroundControl .plan holding a geofence
and rally points, against the real controller: all three types go up, come back into a .plan
whose geoFence and rallyPoints equal the file's, and ``clear --type`` deletes one type only."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import REPO
from vehicle_helpers import start_pair

pytestmark = [pytest.mark.integration]
PLAN = REPO / "mission_files" / "fence_rally.plan"


def cli(*args):
    return subprocess.run([sys.executable, "-m", "mavreact", *args], capture_output=True, text=True, timeout=60, check=False,
                          cwd=REPO)


def test_that_a_plan_with_fence_and_rally_points_round_trips_and_clears_per_type(processes, instance, tmp_path):
    start_pair(processes, instance)
    url = f"udpout:127.0.0.1:{18570 + instance}"
    up = cli("mission", "upload", str(PLAN), "--connect", url, "--wait", "20")
    assert up.returncode == 0, up.stderr
    assert "5 geofence items, 2 rally point items" in up.stdout, up.stdout
    out = tmp_path / "back.plan"
    down = cli("mission", "download", str(out), "--connect", url)
    assert down.returncode == 0, down.stderr
    want, got = json.loads(PLAN.read_text()), json.loads(out.read_text())
    assert got["geoFence"] == want["geoFence"] and got["rallyPoints"] == want["rallyPoints"]
    assert [i["command"] for i in got["mission"]["items"]] == [i["command"] for i in want["mission"]["items"]]

    clear = cli("mission", "clear", "--type", "fence", "--connect", url)
    assert clear.returncode == 0 and "cleared the geofence" in clear.stdout, clear.stderr
    shown = cli("mission", "download", "--connect", url)
    assert "geofence: none" in shown.stdout and "rally points: 2" in shown.stdout, shown.stdout
    assert cli("mission", "clear", "--type", "all", "--connect", url).returncode == 0
    shown = cli("mission", "download", "--connect", url)
    assert "rally points: 0" in shown.stdout and "0 items" in shown.stdout, shown.stdout

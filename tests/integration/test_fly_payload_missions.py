"""``mavreact fly`` of real mission files whose DO items drive the payload, at ``--speed max``:
the mission executor hands each DO item to the vehicle's command handler, the same one
COMMAND_LONG reaches.

- A QGroundControl survey from the corpus (its Survey complex item carries the generated
  transects and ``DO_SET_CAM_TRIGG_DIST`` items): ``captures.csv`` holds one row per picture,
  at the trigger distance from the one before unless a camera command took it.
- ArduPilot's parachute autotest mission (take off, ``DO_PARACHUTE`` release): the vehicle
  disarms, comes down under the canopy and lands, and ``fly`` ends landed.
- A mission with ``DO_SET_ROI_LOCATION``: the heading points at the region of interest on the
  legs that follow, until ``DO_SET_ROI_NONE``.
"""
from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

from sitl.geodesy import DEFAULT_HOME, Home, geodetic_to_ned, ned_to_geodetic
from sitl.quaternion import to_euler

pytestmark = [pytest.mark.integration, pytest.mark.slow]
# beside the repository in the team's workspace; MAVREACT_MISSIONS_CORPUS names it from a worktree elsewhere
CORPUS = Path(os.environ.get("MAVREACT_MISSIONS_CORPUS", REPO.parent / "shared" / "missions-corpus"))
SURVEY = CORPUS / "mavlink__MAVSDK__cpp__src__mavsdk__plugins__mission_raw__test_plans__qgroundcontrol_sample_with_survey.plan"
PARACHUTE = CORPUS / ("imkunal007219__MC07_tuning__ardupilot__Tools__autotest__ArduCopter_Tests__Parachute__"
                      "copter_parachute_mission.txt")


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _fly(mission, out, instance, cwd):
    done = subprocess.run([sys.executable, "-m", "mavreact", "fly", str(mission), "--speed", "max", "--no-dashboard",
                           "--no-bus", "--no-figures", "--instance", str(instance), "--out", str(out)],
                          cwd=cwd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return done.stdout


def _simple_items(path):
    out = []

    def walk(items):
        for it in items:
            if it.get("type") == "SimpleItem":
                out.append(it)
            else:
                walk(it.get("TransectStyleComplexItem", {}).get("Items", []))
    walk(json.loads(path.read_text())["mission"]["items"])
    return out


@pytest.mark.skipif(not SURVEY.is_file(), reason="the missions corpus (../shared/missions-corpus) is not here")
def test_that_fly_of_a_qgc_survey_writes_one_capture_per_trigger_distance(tmp_path, instance):
    trigger_m = next(it["params"][0] for it in _simple_items(SURVEY) if it["command"] == 206 and it["params"][0] > 0)
    out = tmp_path / "flight"
    _fly(SURVEY, out, instance, tmp_path)
    rows, events = _rows(out / "captures.csv"), _rows(out / "payload_events.csv")
    assert [int(r["index"]) for r in rows] == list(range(len(rows)))
    commanded = {round(float(e["t"]), 3) for e in events if e["kind"] == "camera"}  # trigger-now, start
    spaced = 0
    for a, b in zip(rows, rows[1:]):
        step = math.dist((float(a["north"]), float(a["east"])), (float(b["north"]), float(b["east"])))
        if round(float(b["t"]), 3) in commanded:
            continue
        assert trigger_m - 0.01 <= step <= trigger_m + 1.0, (a["index"], b["index"], step)
        spaced += 1
    assert spaced >= 3
    assert all(float(r["rel_alt"]) == pytest.approx(50.0, abs=1.0) for r in rows)
    assert json.loads((out / "summary.json").read_text())["captures"] == len(rows)


@pytest.mark.skipif(not PARACHUTE.is_file(), reason="the missions corpus (../shared/missions-corpus) is not here")
def test_that_fly_of_ardupilots_parachute_mission_comes_down_under_the_canopy(tmp_path, instance):
    out = tmp_path / "flight"
    stdout = _fly(PARACHUTE, out, instance, tmp_path)
    assert "landed and disarmed" in stdout
    events = _rows(out / "payload_events.csv")
    assert [e["detail"] for e in events] == ["parachute released", "landed under the parachute"]
    released, landed = (float(e["t"]) for e in events)
    truth = _rows(out / "truth.csv")
    v_terminal = math.sqrt(2 * 4.34 * 9.81 / (1.225 * 1.5 * 2.3))
    descent = [float(r["vz"]) for r in truth if released <= float(r["t"]) <= landed]
    assert max(descent) == pytest.approx(v_terminal, rel=0.05)
    assert min(float(r["pz"]) for r in truth if float(r["t"]) >= landed) > -0.01


def test_that_a_mission_roi_turns_the_heading_to_it_on_the_legs_that_follow(tmp_path, instance):
    home = Home(*DEFAULT_HOME)
    roi = ned_to_geodetic(0.0, 0.0, 0.0, home)  # home itself: fly a square around it, facing it
    corners = [ned_to_geodetic(n, e, 0.0, home) for n, e in ((20, -20), (20, 20), (-20, 20))]
    lines = ["QGC WPL 110",
             f"0\t1\t0\t16\t0\t0\t0\t0\t{home.lat_deg:.7f}\t{home.lon_deg:.7f}\t{home.alt_m:.2f}\t1",
             "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1",
             f"2\t0\t3\t195\t0\t0\t0\t0\t{roi[0]:.7f}\t{roi[1]:.7f}\t0\t1"]
    for k, (lat, lon, _) in enumerate(corners):
        lines.append(f"{3 + k}\t0\t3\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t10\t1")
    lines += ["6\t0\t2\t197\t0\t0\t0\t0\t0\t0\t0\t1", "7\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1"]
    mission = tmp_path / "roi.waypoints"
    mission.write_text("\n".join(lines) + "\n")
    out = tmp_path / "flight"
    _fly(mission, out, instance, tmp_path)
    law = _rows(out / "law.csv")
    truth = {round(float(r["t"]), 2): r for r in _rows(out / "truth.csv")}
    on_legs = [r for r in law if int(r["mission_seq"]) in (4, 5)]  # the legs after the first corner
    assert on_legs
    errors = []
    for r in on_legs:
        tr = truth.get(round(float(r["t"]), 2))
        if tr is None:
            continue
        n, e = float(tr["px"]), float(tr["py"])
        yaw = to_euler(tuple(float(tr[k]) for k in ("qw", "qx", "qy", "qz")))[2]
        bearing = math.atan2(-e, -n)  # from the vehicle to home
        errors.append(abs(math.degrees(math.remainder(yaw - bearing, 2 * math.pi))))
    errors.sort()
    assert errors and errors[len(errors) // 2] < 3.0 and errors[int(0.9 * len(errors))] < 10.0
    assert [e["detail"] for e in _rows(out / "payload_events.csv")][-1] == "region of interest cleared"
    ne = geodetic_to_ned(*corners[0], home)[:2]
    assert math.hypot(*ne) == pytest.approx(20 * math.sqrt(2), abs=0.5)

"""Motor failures mid-mission through the real processes (``mavreact fly`` at --speed max): a
ground station sends MAV_CMD_INJECT_FAILURE to the vehicle, the controller forwards it over the
sim link and the simulator applies it. A motor at 70 % thrust is flown through and the mission
completes; a motor off is a crash that the simulator reports, the controller passes on, the
flight log holds and ``fly``'s exit status (3) names."""
from __future__ import annotations

import csv
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil
from vehicle_helpers import Client

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]
REPO = __import__("pathlib").Path(__file__).resolve().parents[2]
MISSION = REPO / "mission_files" / "paper_case1.waypoints"  # takeoff to 10 m, to (5, 5), hold 10 s


def _fly(instance: int, out, *extra: str) -> subprocess.Popen:
    argv = [sys.executable, "-m", "mavreact", "fly", str(MISSION), "--speed", "max", "--no-dashboard", "--no-bus",
            "--no-figures", "--sensors", "ideal", "--estimator", "truth", "--instance", str(instance),
            "--out", str(out), *extra]
    return subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _inject_when_up(instance: int, fly: subprocess.Popen, *params: float) -> Client:
    """Once the vehicle is 8 m up, SYS_FAILURE_EN = 1 and the failure; the client (still reading)."""
    c = Client(instance, source_system=246)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and fly.poll() is None:
        m = c.pump(0.05)
        if m is not None and m.get_type() == "LOCAL_POSITION_NED" and m.z < -8.0:
            break
    else:
        raise AssertionError(f"the vehicle never climbed to 8 m: {fly.poll()}")
    assert c.set_param("SYS_FAILURE_EN", 1).param_value == 1
    assert c.command(M.MAV_CMD_INJECT_FAILURE, *params) == M.MAV_RESULT_ACCEPTED
    return c


def _finish(fly: subprocess.Popen, c: Client) -> tuple[int, str, str]:
    deadline = time.monotonic() + 300
    while fly.poll() is None and time.monotonic() < deadline:
        c.pump(0.05)
    out, err = fly.communicate(timeout=60)
    c.close()
    return fly.returncode, out, err


def test_that_a_motor_at_70_percent_thrust_mid_mission_is_flown_through(instance, tmp_path):
    fly = _fly(instance, tmp_path / "f", "--controller", "reactive-ff")
    try:
        c = _inject_when_up(instance, fly, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_WRONG, 1, 70)
        c.wait_type("STATUSTEXT", 10, lambda m: "motor 1 at 70 % thrust" in m.text)  # the simulator's, passed on
        code, out, err = _finish(fly, c)
    finally:
        if fly.poll() is None:
            fly.kill()
    assert code == 0, (out[-2000:], err[-2000:])
    assert "mission complete" in out


def test_that_a_motor_off_mid_mission_is_a_crash_that_fly_names(instance, tmp_path):
    fly = _fly(instance, tmp_path / "f")
    try:
        c = _inject_when_up(instance, fly, M.FAILURE_UNIT_SYSTEM_MOTOR, M.FAILURE_TYPE_OFF, 2)
        crash = c.wait_type("STATUSTEXT", 30, lambda m: m.text.startswith("crash: hit ground"))
        assert crash.severity == M.MAV_SEVERITY_CRITICAL
        code, out, err = _finish(fly, c)
    finally:
        if fly.poll() is None:
            fly.kill()
    assert code == 3, (out[-2000:], err[-2000:])
    line = err.strip().splitlines()[-1]
    assert line.startswith("mavreact fly: crashed: vehicle ") and "crashed at t=" in line, err
    with open(tmp_path / "f" / "truth.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows[-1]["crash"] == "1" and float(rows[-1]["pz"]) == 0.0
    import json
    crash = json.loads((tmp_path / "f" / "summary.json").read_text())["crash"]  # the report names it too
    assert crash is not None and crash["t_s"] == pytest.approx(float(next(r for r in rows if r["crash"] == "1")["t"]))
    # the flight log holds the crash as the vehicle said it
    from pymavlink import mavutil as mu
    tlog = mu.mavlink_connection(str(tmp_path / "f" / "flight.tlog"))
    texts = []
    while (m := tlog.recv_match(type="STATUSTEXT")) is not None:
        texts.append(m.text)
    assert any(t.startswith("crash: hit ground") for t in texts), texts
    assert "failure: motor 2 off" in texts

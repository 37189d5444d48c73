"""``mavreact fly --param`` and ``--fault`` as a campaign flies them: real simulator and
controller processes at ``--speed max`` on a short hop (take off to 3 m, 3 m north, land).

A parameter is set on the vehicle before the mission (its PARAM_VALUE in the flight log) and
changes the flight: a cruise speed of 0.5 m/s makes the 3 m leg take more than 5.5 s of sim
time (about 3.5 s at the default). A motor switched off 2 s after the mission start
(MAV_CMD_INJECT_FAILURE, accepted) brings the quadrotor down: fly exits 3 (crashed), the crash
after the injection."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, allocate_instance
from pymavlink import mavutil

pytestmark = pytest.mark.integration

HOP = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
       "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1\n"
       "2\t0\t3\t16\t0\t0\t0\t0\t47.3977690\t8.545594\t3\t1\n"
       "3\t0\t3\t21\t0\t0\t0\t0\t47.3977690\t8.545594\t0\t1\n")
REACHED_RE = re.compile(r"item (\d+) of \d+ reached at t=([\d.]+) s")


def fly(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess:
    mission = tmp_path / "hop.waypoints"
    mission.write_text(HOP)
    argv = [sys.executable, "-m", "mavreact", "fly", str(mission), "--speed", "max", "--no-dashboard", "--no-bus",
            "--estimator", "truth", "--sensors", "ideal", "--no-figures", "--out", str(tmp_path / "flight"),
            "--instance", str(allocate_instance(1)), *extra]
    return subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))


def vehicle_messages(tlog: Path, kind: str) -> list:
    conn = mavutil.mavlink_connection(str(tlog), dialect="common")
    found = []
    while (msg := conn.recv_match(type=kind)) is not None:
        if msg.get_srcSystem() != 255:
            found.append(msg)
    conn.close()
    return found


def test_that_a_param_is_set_before_the_mission_and_changes_the_flight(tmp_path):
    r = fly(tmp_path, "--param", "MPC_XY_CRUISE=0.5", "--param", "RCT_KW=2.5")
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"vehicle \d+: set MPC_XY_CRUISE=0.5, RCT_KW=2.5", r.stdout)
    assert r.stdout.index(": set MPC_XY_CRUISE") < r.stdout.index("mission started")
    values = {str(m.param_id): m.param_value for m in vehicle_messages(tmp_path / "flight" / "flight.tlog", "PARAM_VALUE")}
    assert values["MPC_XY_CRUISE"] == pytest.approx(0.5) and values["RCT_KW"] == pytest.approx(2.5)
    reached = {int(k): float(t) for k, t in REACHED_RE.findall(r.stdout)}
    assert reached[2] - reached[1] > 5.5, reached  # 3 m at 0.5 m/s (about 3.5 s at the default 5 m/s)


def test_that_a_motor_fault_at_its_time_brings_the_vehicle_down(tmp_path):
    r = fly(tmp_path, "--fault", "2:motor:1:off")
    assert r.returncode == 3, r.stdout + r.stderr  # crashed
    said = re.search(r"injected motor 1 off at T\+([\d.]+) s of sim time \(asked T\+2 s\)", r.stdout)
    assert said, r.stdout
    assert said.group(1) == "2.00"  # at --speed max at a hold of the simulator on its exact sim time (fly.gate)
    armed = float(re.search(r"armed at t=([\d.]+) s of sim time", r.stdout).group(1))
    sim_log = next((tmp_path / "flight" / "logs").glob("sitl-*.log")).read_text()
    failed = re.search(r"sitl: failure: motor 1 off at t=([\d.]+)s", sim_log)
    assert failed and float(failed.group(1)) == pytest.approx(armed + 2.0, abs=1e-6), sim_log[-2000:]
    acks = [m for m in vehicle_messages(tmp_path / "flight" / "flight.tlog", "COMMAND_ACK")
            if m.command == mavutil.mavlink.MAV_CMD_INJECT_FAILURE]
    assert acks and acks[0].result == mavutil.mavlink.MAV_RESULT_ACCEPTED
    assert "crashed" in r.stderr, r.stderr  # the truth CSV's crash or the vehicle's own words


def test_that_a_bad_param_or_fault_starts_nothing(tmp_path):
    r = fly(tmp_path, "--param", "RCT_KP=400")
    assert r.returncode == 2 and "RCT_KP=400 outside [0.01, 50]" in r.stderr, r.stderr
    r = fly(tmp_path, "--fault", "2:motor:9:off")
    assert r.returncode == 2 and "--fault '2:motor:9:off'" in r.stderr, r.stderr
    assert not (tmp_path / "flight").exists()

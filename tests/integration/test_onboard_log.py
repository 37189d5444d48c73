"""``mavreact fly`` of a short hop writes the vehicle's on-board ULog, arming to disarming; a
controller serving that log directory hands it to ``mavreact log download`` byte for byte over both protocols (the log
protocol and MAVLink FTP), and ``log list`` shows it the same way over both."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest
from conftest import REPO, allocate_instance

pytestmark = [pytest.mark.integration, pytest.mark.slow]

# take off to 3 m, 3 m north, land: the rule (one file, arming to disarming, the topics) is the
# demo's, in a quarter of its sim time and a smaller log to fetch twice
HOP = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
       "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1\n"
       "2\t0\t3\t16\t0\t0\t0\t0\t47.3977690\t8.545594\t3\t1\n"
       "3\t0\t3\t21\t0\t0\t0\t0\t47.3977690\t8.545594\t0\t1\n")


def _mavreact(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mavreact", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout_s)


def test_that_fly_writes_the_onboard_log_and_log_download_fetches_it_identical_over_both_protocols(tmp_path, processes):
    from pyulog import ULog
    instance = allocate_instance(1)
    out = tmp_path / "flight"
    (tmp_path / "hop.waypoints").write_text(HOP)
    fly = _mavreact("fly", str(tmp_path / "hop.waypoints"), "--no-dashboard", "--no-bus", "--no-figures", "--out",
                    str(out), "--instance", str(instance), timeout_s=300)
    assert fly.returncode == 0, fly.stdout + fly.stderr
    logs = sorted((out / "log").rglob("*.ulg"))
    assert len(logs) == 1, logs  # one arming, one file
    ulog = ULog(str(logs[0]))
    armed_s = float(re.search(r"armed at t=([0-9.]+) s of sim time", fly.stdout).group(1))
    touchdown_s = json.loads((out / "summary.json").read_text())["landing"]["touchdown_s"]
    assert touchdown_s - armed_s > 10  # a flight: up, across, down
    # the whole flight, arming to disarming (after the touchdown)
    assert ulog.start_timestamp / 1e6 == pytest.approx(armed_s, abs=0.1) and ulog.last_timestamp / 1e6 > touchdown_s
    assert {"vehicle_attitude", "vehicle_local_position", "actuator_outputs", "reactive_law"} <= {d.name for d in ulog.data_list}

    # the vehicle again, serving the flight's log directory (no simulator needed for that)
    processes.mavreact("controller", "--instance", str(instance), "--log-dir", str(out / "log"), "--api", "none",
                       "--gcs", f"127.0.0.1:{18570 + instance}")
    connect = ("--connect", f"udpout:127.0.0.1:{18570 + instance}", "--wait", "20")
    listed = _mavreact("log", "list", *connect)
    listed_ftp = _mavreact("log", "list", "--ftp", *connect)
    assert listed.returncode == 0 and listed_ftp.returncode == 0, listed.stderr + listed_ftp.stderr
    size = str(logs[0].stat().st_size)
    assert size in listed.stdout.splitlines()[1].split() and size in listed_ftp.stdout.splitlines()[1].split()
    assert "/fs/microsd/log/" in listed_ftp.stdout
    for how in ((), ("--ftp",)):
        target = tmp_path / f"fetched{'-ftp' if how else ''}.ulg"
        got = _mavreact("log", "download", "latest", str(target), *how, *connect, timeout_s=120)
        assert got.returncode == 0, got.stdout + got.stderr
        assert target.read_bytes() == logs[0].read_bytes(), how
    missing = _mavreact("log", "download", "7", str(tmp_path / "x.ulg"), *connect)
    assert missing.returncode != 0 and "no log 7" in missing.stderr and not (tmp_path / "x.ulg").exists()

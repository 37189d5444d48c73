"""``mavreact fly`` of the demo writes the vehicle's on-board ULog; a controller serving that log
directory hands it to ``mavreact log download`` byte for byte over both protocols (the log
protocol and MAVLink FTP), and ``log list`` shows it the same way over both."""
from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO, allocate_instance

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _mavreact(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mavreact", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout_s)


def test_that_fly_writes_the_onboard_log_and_log_download_fetches_it_identical_over_both_protocols(tmp_path, processes):
    from pyulog import ULog
    instance = allocate_instance(1)
    out = tmp_path / "flight"
    fly = _mavreact("fly", "--no-dashboard", "--no-bus", "--out", str(out), "--instance", str(instance), timeout_s=300)
    assert fly.returncode == 0, fly.stdout + fly.stderr
    logs = sorted((out / "log").rglob("*.ulg"))
    assert len(logs) == 1, logs  # one arming, one file
    ulog = ULog(str(logs[0]))
    assert (ulog.last_timestamp - ulog.start_timestamp) / 1e6 > 60  # the whole demo, arming to disarming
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

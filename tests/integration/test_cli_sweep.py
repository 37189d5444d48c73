"""The CLI swept as a user trying to break it, against one real vehicle (sitl + controller):

- every command that talks to a vehicle, given a ``--sysid`` that is not there, ends within its
  ``--wait`` (plus the interpreter's start) in one line naming the sysid it heard, non-zero;
- every command that writes files, given a full disk (a file-size limit, RLIMIT_FSIZE, with
  SIGXFSZ ignored: the writes fail as ENOSPC does), an unwritable directory or a file in the
  way, ends in one line, non-zero, with nothing half-written: no output file, or (a tlog) only
  whole records.

The commands run in parallel, each its own process, to keep the wall time small."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time

import pytest
from conftest import REPO
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair, upload_items

from mavreact.flightlog.tlog import read_tlog
from mavreact.mission.items import NAV_WAYPOINT, MissionItem

M = mavutil.mavlink
pytestmark = pytest.mark.integration
WRONG = 200
STARTUP_S = 90.0  # the interpreter and pymavlink's import, 15 at once on a loaded 2-core machine (load 17)


def _small_disk():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4000, resource.RLIM_INFINITY))


def _run_all(commands: dict, preexec_fn=None, timeout: float = 120.0) -> dict:
    """Start every command at once; {name: (returncode, stderr, wall s)}."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    started = {}
    for name, argv in commands.items():
        started[name] = (time.monotonic(), subprocess.Popen(
            [sys.executable, "-m", "mavreact", *argv], cwd=REPO, env=env, stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=preexec_fn))
    out = {}
    for name, (t0, p) in started.items():
        try:
            _, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            _, err = p.communicate()
            out[name] = (None, err, time.monotonic() - t0)
            continue
        out[name] = (p.returncode, err, time.monotonic() - t0)
    return out


def _one_line(name: str, result, *words: str) -> None:
    rc, err, _ = result
    assert rc not in (0, None), (name, rc, err)
    assert "Traceback" not in err, (name, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mavreact "), (name, err)
    assert all(w in lines[0] for w in words), (name, lines[0])


def test_that_wrong_sysids_full_disks_and_unwritable_paths_get_one_line_each(processes, instance, tmp_path):
    i = instance
    start_pair(processes, i, controller_args=("--storage", str(tmp_path / "storage")))
    url = f"udpout:127.0.0.1:{18570 + i}"
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        items = [MissionItem(k, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=473977420 + 10 * k,
                             y=85455940, z=10.0) for k in range(100)]  # a .plan of ~30 kB: over the disk's 4 kB
        assert upload_items(c, items) == M.MAV_MISSION_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED  # one on-board log
        time.sleep(1.0)
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    finally:
        c.close()
    wrong = ("--connect", url, "--sysid", str(WRONG), "--wait", "2")
    vehicle_commands = {
        "arm": ["arm", *wrong], "disarm": ["disarm", *wrong], "takeoff": ["takeoff", *wrong],
        "start": ["start", *wrong], "land": ["land", *wrong], "rtl": ["rtl", *wrong],
        "mode": ["mode", "hold", *wrong], "fault": ["fault", "inject", "gps", "off", *wrong],
        "mission upload": ["mission", "upload", str(REPO / "mission_files" / "demo.waypoints"), *wrong],
        "mission download": ["mission", "download", str(tmp_path / "never.plan"), *wrong],
        "mission clear": ["mission", "clear", *wrong], "mission set-current": ["mission", "set-current", "1", *wrong],
        "log list": ["log", "list", *wrong], "log download": ["log", "download", "latest", str(tmp_path), *wrong],
        "dashboard": ["dashboard", "--connect", url, "--sysid", str(WRONG), "--duration", "2"],
    }
    for name, result in _run_all(vehicle_commands).items():
        _one_line(name, result, f"sysid {WRONG}", f"heard sysid {1 + i % 255}")
        assert result[2] < 2.0 + STARTUP_S, (name, result[2])
    assert not list(tmp_path.glob("*.plan")) and not list(tmp_path.glob("*.ulg"))

    full = tmp_path / "full"
    full.mkdir()
    writers = {
        "mission download": ["mission", "download", str(full / "m.plan"), "--connect", url],
        "log download": ["log", "download", "latest", str(full / "l.ulg"), "--connect", url],
        "log download --ftp": ["log", "download", "latest", str(full / "f.ulg"), "--ftp", "--connect", url],
        "dashboard --tlog": ["dashboard", "--connect", url, "--tlog", str(full / "d.tlog"), "--duration", "20"],
    }
    results = _run_all(writers, preexec_fn=_small_disk)
    for name, result in results.items():
        _one_line(name, result, "cannot write")
    assert sorted(p.name for p in full.iterdir()) == ["d.tlog"]  # no half-written mission or log, no temporaries
    assert read_tlog(full / "d.tlog") and (full / "d.tlog").stat().st_size <= 4000  # whole records only

    blocker = tmp_path / "a-file"
    blocker.write_text("in the way\n")
    base = "/proc/mavreact-sweep"  # a directory nobody, root included, can create files in
    bad_paths = {
        "mission download": ["mission", "download", f"{base}/m.plan", "--connect", url],
        "log download": ["log", "download", "latest", f"{base}/l.ulg", "--connect", url],
        "dashboard --tlog": ["dashboard", "--connect", url, "--tlog", f"{base}/d.tlog", "--duration", "20"],
        "fly --out": ["fly", str(REPO / "mission_files" / "paper_case1.waypoints"), "--no-dashboard", "--no-bus",
                      "--out", f"{base}/flight"],
        "reproduce --out": ["reproduce", "case1", "--no-figures", "--out", f"{base}/r"],
        "compare --out": ["compare", "--no-figures", "--out", f"{base}/c"],
        "analyze --out": ["analyze", "roa", "--samples", "2", "--out", f"{base}/a"],
    }
    in_the_way = str(blocker / "sub")
    bad_paths |= {
        "mission download, a file in the way": ["mission", "download", f"{in_the_way}/m.plan", "--connect", url],
        "dashboard --tlog, a file in the way": ["dashboard", "--connect", url, "--tlog", f"{in_the_way}/d.tlog",
                                                "--duration", "20"],
        "analyze --out, a file in the way": ["analyze", "roa", "--samples", "2", "--out", f"{in_the_way}/a"],
    }
    for name, result in _run_all(bad_paths).items():
        _one_line(name, result)
        assert result[2] < STARTUP_S, (name, result[2])  # refused before any work
    assert blocker.read_text() == "in the way\n"

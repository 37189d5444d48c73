"""No tracebacks: a 100,001-item file and a file over the vehicle's capacity are refused before
anything starts; a full disk during ``fly`` (a file-size limit, RLIMIT_FSIZE, on fly and the
processes it starts) ends the flight in one line with a non-zero exit, every process stopped and
the tlog written so far readable; the CLI answers a missing file, a directory, an unwritable
path, a dead vehicle and a wrong sysid in one line each."""
from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time

import pytest
from conftest import REPO, allocate_instance

from mavreact.flightlog.tlog import read_tlog

pytestmark = pytest.mark.integration


def _cli(*args, timeout=120, preexec_fn=None, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "mavreact", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, preexec_fn=preexec_fn, env=dict(os.environ, PYTHONPATH=str(REPO)))


def _one_line_error(r, code: int, *words: str) -> None:
    assert r.returncode == code, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    assert all(w in r.stderr for w in words), r.stderr


def _waypoints(path, n: int) -> None:
    lines = ["QGC WPL 110", "0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1"]
    lines += [f"{k}\t0\t3\t16\t0\t0\t0\t0\t{47.397742 + k * 1e-7:.7f}\t8.545594\t10\t1" for k in range(1, n + 1)]
    path.write_text("\n".join(lines) + "\n")


def test_that_over_long_missions_are_refused_before_anything_starts(tmp_path):
    big, over = tmp_path / "big.waypoints", tmp_path / "over.waypoints"
    _waypoints(big, 100_001)
    _waypoints(over, 2_001)
    for f, why in ((big, "65535"), (over, "more than the vehicle keeps")):
        t0 = time.monotonic()
        r = _cli("fly", str(f), "--no-dashboard", "--out", str(tmp_path / "out"), "--no-bus")
        _one_line_error(r, 2, str(f), why)
        assert not (tmp_path / "out").exists()  # nothing started, nothing written
        r = _cli("mission", "upload", str(f), "--connect", "udpout:127.0.0.1:9")
        _one_line_error(r, 2, str(f), why)
        assert time.monotonic() - t0 < 60


def _small_disk():
    """In the child: a 300 kB file-size limit for everything it writes (a full disk's ENOSPC /
    EFBIG, the signal off so that writes fail instead of killing)."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, resource.RLIM_INFINITY))


@pytest.mark.slow
def test_that_a_full_disk_during_fly_ends_the_flight_cleanly(tmp_path):
    out = tmp_path / "out"
    i = allocate_instance(1)
    r = _cli("fly", str(REPO / "mission_files" / "demo.waypoints"), "--no-dashboard", "--speed", "1",
             "--instance", str(i), "--out", str(out), "--no-bus", "--estimator", "truth", "--sensors", "ideal",
             preexec_fn=_small_disk, timeout=240)
    assert r.returncode != 0, r.stdout[-2000:]
    assert "Traceback" not in r.stderr + r.stdout, r.stderr[-3000:]
    last = r.stderr.strip().splitlines()[-1]
    assert "cannot write" in last, r.stderr[-2000:]
    records = read_tlog(out / "flight.tlog")  # what was written stays readable
    assert records and all(frame[0] in (0xFD, 0xFE) for _, frame in records)
    leftovers = subprocess.run(["pgrep", "-f", f"--instance {i} "], capture_output=True, text=True).stdout.split()
    assert not leftovers, "processes left running"


def test_that_the_cli_answers_bad_paths_and_absent_vehicles_in_one_line(tmp_path):
    i = allocate_instance(1)
    dead = f"udpout:127.0.0.1:{18570 + i}"
    _one_line_error(_cli("mission", "show", str(tmp_path / "missing.waypoints")), 2, "missing.waypoints")
    _one_line_error(_cli("mission", "show", str(tmp_path)), 2, str(tmp_path))
    _one_line_error(_cli("report", str(tmp_path / "nothing")), 2)
    _one_line_error(_cli("arm", "--connect", dead, "--wait", "1"), 1, "no vehicle heartbeat")
    _one_line_error(_cli("mission", "download", str(tmp_path / "x.waypoints"), "--connect", dead, "--wait", "1"), 1)
    _one_line_error(_cli("controller", "--instance", str(i), "--storage", "/proc/mavreact"), 2, "--storage")

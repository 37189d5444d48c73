"""Two ``fly --speed max`` of the same mission and seed, one of them while the machine is
loaded (a busy loop beside it), fly the same flight: the same summary.json to the last bit
and the same truth.csv and law.csv row for row (the file stopped later only holds more rows of
the vehicle at rest after its touchdown). On the EKF with realistic sensors and an injected
fault: the parameters, the arm and the fault take effect at holds of the simulator on fixed sim
times (``fly.gate``), and the report ends at the touchdown (``flightlog.report.flight_window``)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, allocate_instance

pytestmark = [pytest.mark.integration, pytest.mark.slow]

HOP = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
       "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1\n"
       "2\t0\t3\t16\t0\t0\t0\t0\t47.3977690\t8.545594\t3\t1\n"
       "3\t0\t3\t21\t0\t0\t0\t0\t47.3977690\t8.545594\t0\t1\n")
BUSY = "import time\nend = time.monotonic() + 300\nwhile time.monotonic() < end:\n    pass\n"


def fly(tmp_path: Path, name: str) -> Path:
    out = tmp_path / name
    r = subprocess.run([sys.executable, "-m", "mavreact", "fly", str(tmp_path / "hop.waypoints"), "--speed", "max",
                        "--no-dashboard", "--no-bus", "--estimator", "ekf", "--sensors", "realistic", "--seed", "4",
                        "--param", "RCT_KP=2.5", "--fault", "3:motor:1:thrust:90", "--no-figures", "--out", str(out),
                        "--instance", str(allocate_instance(1))],
                       cwd=REPO, capture_output=True, text=True, timeout=300, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "injected motor 1 at 90 % thrust at T+3.00 s" in r.stdout, r.stdout
    return out


def rows(path: Path) -> list[str]:
    return path.read_text().splitlines()


@pytest.mark.timeout(600)
def test_that_a_loaded_machine_flies_the_same_flight(tmp_path):
    (tmp_path / "hop.waypoints").write_text(HOP)
    quiet = fly(tmp_path, "quiet")
    # one busy loop: enough to move the wall-clock moments of fly's exchange, and a core left to
    # the suite's other worker
    busy = [subprocess.Popen([sys.executable, "-c", BUSY])]
    try:
        loaded = fly(tmp_path, "loaded")
    finally:
        for p in busy:
            p.kill()
            p.wait()
    a, b = (json.loads((d / "summary.json").read_text()) for d in (quiet, loaded))
    a.pop("directory"), b.pop("directory")
    assert a == b
    assert a["landing"] is not None and a["end_s"] == a["landing"]["touchdown_s"]
    for name in ("truth.csv", "law.csv", "estimator.csv"):
        x, y = rows(quiet / name), rows(loaded / name)
        n = min(len(x), len(y))
        assert x[:n] == y[:n], name
        assert float(x[n - 1].split(",")[0]) >= a["end_s"], name  # both hold the whole flight

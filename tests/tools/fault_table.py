"""The figures of docs/faults.md: a GPS fault injected in a 10 m hover, over seeded runs.

    PYTHONPATH=. python tests/tools/fault_table.py --fault stuck --seeds 1 2 3 4 5
    PYTHONPATH=. python tests/tools/fault_table.py --fault off --seeds 1 2 3 4 5

Each run: ``sitl --sensors realistic --seed N --truth-csv`` and ``controller --estimator ekf``
(real processes, ``--speed 2``), arm, take off to 10 m, hold 5 s, ``fault inject gps TYPE
--enable``. Printed per run: the detection time (sim s from the injection to the vehicle's
STATUSTEXT naming the fault, timed on ``LOCAL_POSITION_NED.time_boot_ms``, sim time, so to the
telemetry's 0.1 s of wall time), what the vehicle did (its modes after the fault, disarmed or
not), the largest horizontal distance between the vehicle's reported position and the truth
after the fault, and where it touched down from where it was at the fault (truth). One JSON
line per run, then the worst of each figure."""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent), str(HERE.parent / "integration")]
from conftest import Processes, allocate_instance  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from vehicle_helpers import Client  # noqa: E402

M = mavutil.mavlink
REPO = HERE.parents[1]
NEEDLE = {"stuck": "GPS data frozen", "off": "GPS data stopped"}


def one_run(fault: str, seed: int, speed: str) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="fault-table-"))
    procs = Processes(tmp)
    i = allocate_instance(1)
    truth = tmp / "truth.csv"
    procs.mavreact("sitl", "--instance", str(i), "--speed", speed, "--sensors", "realistic", "--seed", str(seed),
                   "--truth-csv", str(truth))
    procs.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}", "--api", "none",
                   "--estimator", "ekf")
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 60, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        end = time.monotonic() + 120
        while c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) != M.MAV_RESULT_ACCEPTED:
            assert time.monotonic() < end, "never armed"
            time.sleep(0.5)
        c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), 10.0)
        c.wait_type("LOCAL_POSITION_NED", 120, lambda m: m.z < -9.5)
        t_hold = c.last["LOCAL_POSITION_NED"].time_boot_ms
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.time_boot_ms > t_hold + 5000)
        argv = [sys.executable, "-m", "mavreact", "fault", "inject", "gps", fault, "--enable",
                "--connect", f"udpout:127.0.0.1:{18570 + i}"]
        c.log.clear()
        p = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t_fault = None
        t_detect = None
        modes = []
        reported = []
        end = time.monotonic() + 300
        while time.monotonic() < end:
            m = c.pump(0.02)
            if m is None:
                continue
            kind = m.get_type()
            if kind == "LOCAL_POSITION_NED":
                reported.append((m.time_boot_ms / 1e3, m.x, m.y))
            if kind == "STATUSTEXT" and "CMD_INJECT_FAILURE" in m.text and t_fault is None:
                t_fault = c.last["LOCAL_POSITION_NED"].time_boot_ms / 1e3
            if kind == "STATUSTEXT" and NEEDLE[fault] in m.text and t_detect is None:
                t_detect = c.last["LOCAL_POSITION_NED"].time_boot_ms / 1e3
            if kind == "HEARTBEAT" and m.get_srcComponent() == 1:
                mode = mavutil.mode_string_v10(m)
                if not modes or modes[-1] != mode:
                    modes.append(mode)
                if not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and t_fault is not None:
                    break
        p.communicate(timeout=30)
        disarmed = not c.armed()
    finally:
        c.close()
        procs.stop_all()
    data = np.genfromtxt(truth, delimiter=",", names=True)
    at = int(np.searchsorted(data["t"], t_fault)) if t_fault is not None else 0
    rep = np.array([r for r in reported if t_fault is not None and r[0] >= t_fault])
    err = 0.0
    if len(rep):
        tx = np.interp(rep[:, 0], data["t"], data["px"])
        ty = np.interp(rep[:, 0], data["t"], data["py"])
        err = float(np.max(np.hypot(rep[:, 1] - tx, rep[:, 2] - ty)))
    touchdown = float(np.hypot(data["px"][-1] - data["px"][at], data["py"][-1] - data["py"][at]))
    return {"fault": fault, "seed": seed, "fault_t_s": t_fault,
            "detect_s": None if t_detect is None or t_fault is None else round(t_detect - t_fault, 2),
            "modes": modes, "disarmed": disarmed, "estimate_error_m": round(err, 2),
            "touchdown_from_fault_m": round(touchdown, 2)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fault", choices=sorted(NEEDLE), default="stuck")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--speed", default="2")
    a = ap.parse_args()
    runs = []
    for seed in a.seeds:
        r = one_run(a.fault, seed, a.speed)
        print(json.dumps(r), flush=True)
        runs.append(r)
    det = [r["detect_s"] for r in runs if r["detect_s"] is not None]
    print(json.dumps({"fault": a.fault, "runs": len(runs), "detect_s_min": min(det, default=None),
                      "detect_s_max": max(det, default=None), "undetected": len(runs) - len(det),
                      "estimate_error_m_max": max(r["estimate_error_m"] for r in runs),
                      "touchdown_from_fault_m_max": max(r["touchdown_from_fault_m"] for r in runs)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())

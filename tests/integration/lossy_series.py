"""A series of large mission uploads through the seeded lossy proxy (not a test: it takes minutes).

    PYTHONPATH=$PWD python tests/integration/lossy_series.py --items 1000 --drop 0.2 --runs 5

Starts a real ``mavreact sitl --speed max`` + ``mavreact controller`` pair on a free instance,
then uploads ``--items`` waypoints ``--runs`` times, each through a new ``LossyProxy`` (``--drop``
each way, 10 % duplication, 5 % reordering, seeds 1..runs). After each upload it downloads the
mission directly (no loss) and checks it item by item: every upload must complete with the
mission intact, or fail with the previous mission kept. Prints one JSON object: per run the
outcome, the seconds it took and the proxy's counts; the median time; how many completed.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path[:0] = [str(HERE), str(REPO)]

from lossy_proxy import LossyProxy  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from vehicle_helpers import Client, download_items, upload_items  # noqa: E402

from mavreact.bench.ports import free_instances  # noqa: E402
from mavreact.ground import mission_client  # noqa: E402
from mavreact.mission.items import NAV_WAYPOINT, MissionItem  # noqa: E402

M = mavutil.mavlink


def _items(n: int, z: float) -> list:
    return [MissionItem(k, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=473977420 + 10 * k, y=85455940, z=z)
            for k in range(n)]


def _upload_through(i: int, drop: float, seed: int, items) -> tuple:
    proxy = LossyProxy(18570 + i, drop=drop, duplicate=0.1, reorder=0.05, seed=seed)
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{proxy.port}", source_system=240, source_component=190)
    try:
        conn.target_system, conn.target_component = 1 + i % 255, 1
        end = time.monotonic() + 20
        while time.monotonic() < end:  # through the loss, the vehicle hears us and we hear it
            conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            if conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.3) is not None:
                break
        t0 = time.monotonic()
        out = mission_client.upload(conn, items)
        return out, time.monotonic() - t0, dict(proxy.counts)
    finally:
        conn.close()
        proxy.close()


def series(n_items: int, drop: float, runs: int, log_dir: Path) -> dict:
    i = free_instances(1)
    env = dict(os.environ, PYTHONPATH=str(REPO))
    procs = []
    for name, argv in (("sitl", ["sitl", "--instance", str(i), "--speed", "max"]),
                       ("controller", ["controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}",
                                       "--api", "none"])):
        with open(log_dir / f"{name}.log", "wb") as f:
            procs.append(subprocess.Popen([sys.executable, "-m", "mavreact", *argv], stdout=f,
                                          stderr=subprocess.STDOUT, cwd=REPO, env=env, start_new_session=True))
    c = Client(i)
    results = []
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        old = _items(3, 7.0)
        items = _items(n_items, 10.0)
        for seed in range(1, runs + 1):
            if upload_items(c, old) != M.MAV_MISSION_ACCEPTED:
                raise RuntimeError("the direct upload of the old mission failed")
            out, took, counts = _upload_through(i, drop, seed, items)
            got = [(m.seq, m.x, m.z) for m in download_items(c)]
            intact = got == [(it.seq, it.x, it.z) for it in items]
            kept = got == [(it.seq, it.x, it.z) for it in old]
            results.append({"seed": seed, "completed": bool(out.ok and intact), "old_mission_kept": kept,
                            "result": out.result.name, "seconds": round(took, 1), "proxy": counts})
            print(json.dumps(results[-1]), file=sys.stderr, flush=True)
    finally:
        c.close()
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    done = [r for r in results if r["completed"]]
    clean = [r for r in results if r["completed"] or r["old_mission_kept"]]
    return {"items": n_items, "drop_each_way": drop, "duplicate": 0.1, "reorder": 0.05, "runs": results,
            "completed": f"{len(done)} of {len(results)}", "clean": f"{len(clean)} of {len(results)}",
            "median_s_completed": statistics.median(r["seconds"] for r in done) if done else None,
            "machine": f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}",
            "load_average_1min": round(os.getloadavg()[0], 1)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--items", type=int, default=1000, help="waypoints per upload (default 1000)")
    p.add_argument("--drop", type=float, default=0.2, help="drop probability each way (default 0.2)")
    p.add_argument("--runs", type=int, default=5, help="uploads, seeds 1..RUNS (default 5)")
    a = p.parse_args(argv)
    if not (1 <= a.items <= 2000 and 0.0 <= a.drop < 1.0 and 1 <= a.runs <= 20):
        p.error("--items in 1..2000, --drop in [0, 1), --runs in 1..20")
    with tempfile.TemporaryDirectory(prefix="mavreact-lossy-") as tmp:
        print(json.dumps(series(a.items, a.drop, a.runs, Path(tmp))), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

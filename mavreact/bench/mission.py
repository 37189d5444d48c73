"""``mavreact bench mission``: the 1,000-item mission up and down over loopback, and MAVProxy beside it.

Starts ``mavreact sitl`` + ``mavreact controller`` at ``--speed max`` on a free instance (or
uses ``--connect URL``), then times with the project's client: ``upload_s`` (MISSION_COUNT to
the vehicle's MISSION_ACK), ``download_s`` (one request at a time, as the spec and PX4 do)
and ``download_window16_s`` (16 requests outstanding, which mavreact's vehicle allows);
and, if ``mavproxy.py`` is installed, MAVProxy's ``wp load`` of the same file against the same
vehicle (``mavproxy_wp_load_s``: from the command to the MISSION_ACK line, MAVProxy's own
figure beside it) and ``wp list`` (``mavproxy_wp_list_s``). Beside the mission it uploads and
downloads a geofence of ``FENCE_VERTICES`` vertices (one inclusion polygon) and
``RALLY_POINTS`` rally points (``fence_upload_s``, ``fence_download_s``, ``rally_upload_s``,
``rally_download_s``). Every transfer is checked.
"""
from __future__ import annotations

import queue
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from mavreact.contract import LOCALHOST, gcs_port, gcs_url
from mavreact.processes import spawn, stop_groups

from .ports import free_instances

FENCE_VERTICES = 100
RALLY_POINTS = 20
REPO = Path(__file__).resolve().parents[2]
STRESS = REPO / "mission_files" / "stress_1000.waypoints"


def add_arguments(parser) -> None:
    parser.add_argument("--connect", metavar="URL", help="use this vehicle instead of starting one")
    parser.add_argument("--file", default=str(STRESS), metavar="FILE", help="mission file (default: stress_1000)")
    parser.add_argument("--no-mavproxy", action="store_true", help="skip the MAVProxy measurement")


def fence_and_rally(vertices: int = FENCE_VERTICES, rally: int = RALLY_POINTS, radius_m: float = 300.0):
    """A ``vertices``-gon inclusion fence of ``radius_m`` around PX4's default home and
    ``rally`` rally points on a circle inside it, as fence and rally items."""
    import math

    from mavreact.mission import fence_items as fi
    from mavreact.mission.geo import ned_to_global_item_xy
    from mavreact.mission.items import (
        FRAME_GLOBAL,
        FRAME_GLOBAL_RELATIVE_ALT,
        MissionItem,
    )
    from sitl.geodesy import DEFAULT_HOME, Home
    home = Home(*DEFAULT_HOME)

    def at(k, n, r):
        return ned_to_global_item_xy(r * math.cos(2 * math.pi * k / n), r * math.sin(2 * math.pi * k / n), home)
    fence = [MissionItem(k, FRAME_GLOBAL, fi.FENCE_POLYGON_INCLUSION, autocontinue=0, param1=float(vertices),
                         x=at(k, vertices, radius_m)[0], y=at(k, vertices, radius_m)[1], mission_type=1)
             for k in range(vertices)]
    points = [MissionItem(k, FRAME_GLOBAL_RELATIVE_ALT, fi.RALLY_POINT, autocontinue=0, x=at(k, rally, radius_m / 2)[0],
                          y=at(k, rally, radius_m / 2)[1], z=10.0, mission_type=2) for k in range(rally)]
    return fence, points


def free_instance() -> int:
    """An instance in [2000, 3000) whose contract ports are free."""
    return free_instances(1)


class Vehicle:
    """sitl + controller of one instance at --speed max, in their own process groups."""

    def __init__(self, instance: int, log_dir: Path) -> None:
        self.instance = instance
        self.url = gcs_url(instance)
        self.procs: list[subprocess.Popen] = []
        mavreact = [sys.executable, "-m", "mavreact"]
        for name, args in (("sitl", ["sitl", "--instance", str(instance), "--speed", "max"]),
                           ("controller", ["controller", "--instance", str(instance), "--api", "none",
                                           "--gcs", f"{LOCALHOST}:{gcs_port(instance)}"])):
            self.procs.append(spawn(mavreact + args, log=log_dir / f"{name}.log", append=False, cwd=REPO))

    def stop(self) -> None:
        stop_groups(self.procs, 5.0)


def mavproxy_executable() -> str | None:
    here = Path(sys.executable).parent / "mavproxy.py"
    return str(here) if here.exists() else shutil.which("mavproxy.py")


class MavproxySession:
    """MAVProxy run headless on a pipe: commands in on stdin, lines out read with a timeout."""

    def __init__(self, url: str, workdir: Path, source_system: int = 254) -> None:
        exe = mavproxy_executable()
        if exe is None:
            raise FileNotFoundError("mavproxy.py is not installed")
        self.lines: list[str] = []
        self._queue: queue.Queue = queue.Queue()
        self.proc = spawn(
            [sys.executable, exe, f"--master={url}", f"--source-system={source_system}", "--nodtr", "--no-state",
             "--default-modules=wp", f"--state-basedir={workdir}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=workdir)
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        """Reader thread: every output line into the queue, then None at end of output."""
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._queue.put(line.rstrip("\n"))
        self._queue.put(None)

    def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def wait_for(self, pattern: str, timeout_s: float) -> re.Match | None:
        """Read lines until one matches ``pattern`` (regex); None on timeout or exit."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self._queue.get(timeout=left)
            except queue.Empty:
                return None
            if line is None:
                self._queue.put(None)
                return None
            self.lines.append(line)
            m = rx.search(line)
            if m:
                return m
        return None

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("exit")
                self.proc.wait(timeout=2)
            except (BrokenPipeError, subprocess.TimeoutExpired, OSError):
                pass
        stop_groups([self.proc], 0.0)  # MAVProxy's own group, whatever "exit" left


LIST_LINE = r"^(?:\S*> )?(\d+) (\d+) (-?\d+\.\d+) (-?\d+\.\d+) (-?\d+\.\d+) p1="


def mavproxy_load_and_list(url: str, path: Path, workdir: Path, timeout_s: float = 60.0,
                           session: MavproxySession | None = None) -> dict:
    """``wp load PATH`` then ``wp list`` through MAVProxy (a new session unless ``session``
    is given, already connected); timings and the rows listed (command, frame, x, y, z)."""
    mp = session or MavproxySession(url, workdir)
    try:
        if session is None and mp.wait_for(r"Detected vehicle", 30) is None:
            raise RuntimeError("MAVProxy saw no vehicle: " + " | ".join(mp.lines[-5:]))
        t0 = time.perf_counter()
        for attempt in range(2):
            mark = len(mp.lines)
            mp.send(f"wp load {path}")
            own = mp.wait_for(r"Loaded (\d+) waypoints in ([0-9.]+)s|Request for bad", timeout_s)
            if own is not None and own.group(1) is None and attempt == 0:
                # MAVProxy answered the vehicle's item requests from an empty loader (seen once
                # in CI, on a loaded machine, at a session's first load): the vehicle times the
                # upload out and keeps the old mission; the load is sent once more
                mp.wait_for(r"Got MISSION_ACK: TYPE_MISSION: (\w+)", timeout_s)
                continue
            break
        ack = mp.wait_for(r"Got MISSION_ACK: TYPE_MISSION: (\w+)", timeout_s)
        load_s = time.perf_counter() - t0
        if ack is None or own is None or own.group(1) is None:
            raise RuntimeError("MAVProxy's wp load did not finish: " + " | ".join(mp.lines[mark:][-8:]))
        n = int(own.group(1))
        t1 = time.perf_counter()
        mp.send("wp list")
        rows = []
        while len(rows) < n:
            m = mp.wait_for(LIST_LINE, timeout_s)
            if m is None:
                raise RuntimeError(f"MAVProxy's wp list stopped after {len(rows)} of {n} items")
            rows.append((int(m.group(1)), int(m.group(2)), float(m.group(3)), float(m.group(4)), float(m.group(5))))
        list_s = time.perf_counter() - t1
        return {"count": n, "ack": ack.group(1), "load_s": load_s, "load_self_reported_s": float(own.group(2)),
                "list_s": list_s, "rows": rows}
    finally:
        if session is None:
            mp.close()


def run(args) -> dict:
    from mavreact.errors import OperationFailed
    from mavreact.ground import mission_client
    from mavreact.ground.connection import connect
    from mavreact.mission.files import load_mission, same_items

    items = load_mission(args.file)
    with tempfile.TemporaryDirectory(prefix="mavreact-bench-mission-") as tmp:
        vehicle = None
        url = args.connect
        try:
            if url is None:
                vehicle = Vehicle(free_instance(), Path(tmp))
                url = vehicle.url
            conn = connect(url, timeout_s=30.0)
            try:
                up = mission_client.upload(conn, items)
                down = mission_client.download(conn)
                fast = mission_client.download(conn, window=16)
                fence, rally = fence_and_rally()
                fence_up = mission_client.upload(conn, fence, mission_type=1)
                fence_down = mission_client.download(conn, mission_type=1)
                rally_up = mission_client.upload(conn, rally, mission_type=2)
                rally_down = mission_client.download(conn, mission_type=2)
            finally:
                conn.close()
            for name, o in (("upload", up), ("download", down), ("windowed download", fast), ("fence upload", fence_up),
                            ("fence download", fence_down), ("rally upload", rally_up),
                            ("rally download", rally_down)):
                if not o.ok:
                    raise OperationFailed(f"bench mission: {name} failed: {o.message()}")
            if not (same_items(down.items, items) and same_items(fast.items, items)):
                raise OperationFailed("bench mission: the downloaded mission differs from the uploaded one")
            if not (same_items(fence_down.items, fence) and same_items(rally_down.items, rally)):
                raise OperationFailed("bench mission: the downloaded fence or rally points differ from the uploaded ones")
            result = {"items": len(items), "upload_s": round(up.elapsed_s, 4), "download_s": round(down.elapsed_s, 4),
                      "download_window16_s": round(fast.elapsed_s, 4), "resent": up.resent + down.resent + fast.resent,
                      "fence_items": len(fence), "fence_upload_s": round(fence_up.elapsed_s, 4),
                      "fence_download_s": round(fence_down.elapsed_s, 4), "rally_items": len(rally),
                      "rally_upload_s": round(rally_up.elapsed_s, 4), "rally_download_s": round(rally_down.elapsed_s, 4)}
            if not args.no_mavproxy and mavproxy_executable():
                try:
                    mp = mavproxy_load_and_list(url, Path(args.file).resolve(), Path(tmp))
                    result.update({"mavproxy_wp_load_s": round(mp["load_s"], 4),
                                   "mavproxy_wp_load_self_reported_s": mp["load_self_reported_s"],
                                   "mavproxy_wp_list_s": round(mp["list_s"], 4),
                                   "mavproxy_items": mp["count"], "mavproxy_ack": mp["ack"]})
                except (RuntimeError, OSError) as exc:
                    result["mavproxy_error"] = str(exc)
            return result
        finally:
            if vehicle is not None:
                vehicle.stop()

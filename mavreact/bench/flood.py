"""``mavreact bench flood``: a mission flown at real time while both ground ports are flooded.

Starts ``mavreact sitl --speed 1`` and ``mavreact controller`` on a free instance (loopback
only), plays a real ground station in this process (GCS heartbeats at 1 Hz, mission upload,
arm, start; ``COM_DL_LOSS_T`` set to ``--dl-loss-s``), and once the vehicle is flying starts the
flooder process (``mavreact.bench.flooder``) at both ground ports: ``--rate`` datagrams/s of
mixed garbage and ``--big-rate`` of 64 kB per port, until the mission ends or ``--limit-s``.
Reports:
- ``sim_wall_ratio``: sim time (the vehicle's telemetry stamps) over wall time while flooded;
- ``late_fraction``: share of the control steps due in the flooded window that came more than
  one exchange period behind the simulator's real-time schedule (``fleet_metrics``);
- ``mission_completed`` (the last item reached, landed and disarmed where the mission lands)
  and ``failsafe`` (any data-link loss or failsafe STATUSTEXT);
- the flooder's achieved rates and the vehicle's own counts (``RX_BAD``, ``RX_DROP``).

``--compare`` flies the mission three times in one run, side by side: flooded, then unflooded
beside a CPU hog (``mavreact.bench.hog``) burning what the flooder burnt, then unflooded alone.
The flooder shares this 2-core machine with the vehicle, so the hog run tells plain contention
for a core from the flood's own cost in the controller (reading, parsing, waking).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mavreact import contract
from mavreact.processes import spawn, stop_groups

from .fleet_metrics import cpu_s, late_fraction
from .ports import free_instances

REPO = Path(__file__).resolve().parents[2]
DEMO = REPO / "mission_files" / "demo.waypoints"
EXCHANGE_HZ = 250.0


def add_arguments(parser) -> None:
    parser.add_argument("--mission", default=str(DEMO), metavar="FILE", help="mission to fly (default: demo)")
    parser.add_argument("--rate", type=float, default=10000.0,
                        help="garbage datagrams per second per ground port (default 10000)")
    parser.add_argument("--big-rate", type=float, default=300.0,
                        help="64 kB datagrams per second per ground port (default 300)")
    parser.add_argument("--limit-s", type=float, default=150.0, help="give up after this many wall seconds (default 150)")
    parser.add_argument("--dl-loss-s", type=float, default=3.0,
                        help="COM_DL_LOSS_T for the flight, s (default 3: three missed GCS heartbeats fire it)")
    parser.add_argument("--instance", type=int, default=None, metavar="I",
                        help="the vehicle's instance (its ports); default: a free one")
    parser.add_argument("--compare", action="store_true",
                        help="fly three times side by side: flooded, unflooded beside a CPU hog of the flooder's "
                             "measured cost, and unflooded alone")


def _spawn(argv: list[str], log: Path) -> subprocess.Popen:
    return spawn([sys.executable, *argv], log=log, append=False, cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)))


def _stop(procs: list[subprocess.Popen]) -> None:
    stop_groups(procs)


def _free_udp_port() -> int:
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Gcs:
    """The real ground station of the bench: heartbeats at 1 Hz, and what the vehicle says."""

    def __init__(self, conn, last_seq: int) -> None:
        self.conn = conn
        self.last_seq = last_seq
        self.next_beat = 0.0
        self.reached: set[int] = set()
        self.failsafe: list[str] = []
        self.armed_seen = False
        self.disarmed_after = False
        self.sim_ms: tuple[float, int] | None = None  # (wall s, time_boot_ms) of the last ATTITUDE
        self.named: dict[str, int] = {}

    def pump(self, seconds: float) -> None:
        from mavreact.ground.connection import send_gcs_heartbeat
        end = time.monotonic() + seconds
        while True:
            now = time.monotonic()
            if now >= self.next_beat:
                send_gcs_heartbeat(self.conn)
                self.next_beat = now + 1.0
            if now >= end:
                return
            m = self.conn.recv_match(blocking=True, timeout=min(end, self.next_beat) - now)
            if m is None or m.get_srcSystem() != self.conn.target_system:
                continue
            kind = m.get_type()
            if kind == "MISSION_ITEM_REACHED":
                self.reached.add(m.seq)
            elif kind == "STATUSTEXT" and ("failsafe" in m.text or "data link lost" in m.text):
                self.failsafe.append(m.text)
            elif kind == "HEARTBEAT" and m.get_srcComponent() == 1:
                armed = bool(m.base_mode & 128)
                self.armed_seen |= armed
                if self.armed_seen and not armed:
                    self.disarmed_after = True
            elif kind == "ATTITUDE":
                self.sim_ms = (time.monotonic(), m.time_boot_ms)
            elif kind == "NAMED_VALUE_INT":
                self.named[m.name] = m.value

    @property
    def done(self) -> bool:
        return self.last_seq in self.reached and (self.disarmed_after or not self.lands)

    lands = True


def _load_process(load: str, ports: list[int], rate: float, big_rate: float, hog_pct: float,
                  limit_s: float) -> subprocess.Popen | None:
    """The flooder (``load`` "flood"), the CPU hog ("hog") or nothing ("none")."""
    if load == "flood":
        argv = ["-m", "mavreact.bench.flooder", *[a for p in ports for a in ("--port", str(p))],
                "--rate", str(rate), "--big-rate", str(big_rate), "--seconds", str(limit_s)]
    elif load == "hog":
        argv = ["-m", "mavreact.bench.hog", "--percent", str(hog_pct), "--seconds", str(limit_s)]
    else:
        return None
    return spawn([sys.executable, *argv], stdout=subprocess.PIPE, stderr=None, cwd=REPO,
                 env=dict(os.environ, PYTHONPATH=str(REPO)))


def fly_flooded(mission: str, rate: float, big_rate: float, limit_s: float, dl_loss_s: float, tmp: Path,
                load: str = "flood", hog_pct: float = 0.0, instance: int | None = None) -> dict:
    from mavreact.ground import command_client as gc
    from mavreact.ground import mission_client
    from mavreact.ground.connection import connect
    from mavreact.mission.files import load_mission
    from mavreact.mission.items import NAV_LAND

    items = load_mission(mission)
    i = free_instances(1) if instance is None else instance
    gcs_port, api_port = contract.gcs_port(i), contract.api_port(i)
    timing = tmp / "timing.json"
    procs: list[subprocess.Popen] = []
    flooder = None
    conn = None
    try:
        procs.append(_spawn(["-m", "mavreact", "sitl", "--instance", str(i), "--speed", "1"], tmp / "sitl.log"))
        procs.append(_spawn(["-m", "mavreact", "controller", "--instance", str(i),
                             "--gcs", f"127.0.0.1:{gcs_port},127.0.0.1:{_free_udp_port()}",
                             "--api", f"127.0.0.1:{api_port},127.0.0.1:{_free_udp_port()}",
                             "--timing", str(timing)], tmp / "controller.log"))
        conn = connect(f"udpout:127.0.0.1:{gcs_port}", timeout_s=30.0)
        conn.mav.param_set_send(conn.target_system, 1, b"COM_DL_LOSS_T", dl_loss_s, 9)
        out = mission_client.upload(conn, items)
        if not out.ok:
            raise RuntimeError(f"upload failed: {out.message}")
        gcs = Gcs(conn, len(items) - 1)
        gcs.lands = items[-1].command == NAV_LAND
        for _attempt in range(30):  # the vehicle refuses to arm until its state has settled
            if gc.arm(conn).ok:
                break
            gcs.pump(0.5)
        else:
            raise RuntimeError("the vehicle did not arm")
        if not gc.start_mission(conn).ok:
            raise RuntimeError("the mission did not start")
        gcs.pump(1.0)
        ctl_pid = procs[1].pid
        cpu0 = {"controller": cpu_s(ctl_pid), "sitl": cpu_s(procs[0].pid)}
        flooder = _load_process(load, [gcs_port, api_port], rate, big_rate, hog_pct, limit_s)
        gcs.pump(0.5)
        start = time.monotonic()
        sim0 = gcs.sim_ms
        while time.monotonic() - start < limit_s and not gcs.done and (flooder is None or flooder.poll() is None):
            gcs.pump(0.5)
        end = time.monotonic()
        sim1 = gcs.sim_ms
        cpu = {"controller": cpu_s(ctl_pid) - cpu0["controller"], "sitl": cpu_s(procs[0].pid) - cpu0["sitl"]}
        flood = {}
        if flooder is not None:
            cpu[load if load == "hog" else "flooder"] = cpu_s(flooder.pid)
            flooder.send_signal(signal.SIGTERM)
            report, _ = flooder.communicate(timeout=10)
            flood = json.loads(report.decode().strip().splitlines()[-1]) if report.strip() else {}
        gcs.pump(1.5)  # the counters after the flood
        named = dict(gcs.named)
    finally:
        stop_groups([flooder], 0.0)
        if conn is not None:
            conn.close()
        _stop(procs[1:])  # the controller writes its timing at exit
        _stop(procs[:1])
    arrivals = json.loads(timing.read_text())["arrival_s"] if timing.exists() else []
    # arrivals are perf_counter stamps: map the window through the clocks' offset
    offset = time.perf_counter() - time.monotonic()
    late = late_fraction(arrivals, start + offset, end + offset, EXCHANGE_HZ)
    inside = [t for t in arrivals if start + offset <= t <= end + offset]
    gaps = sorted(b - a for a, b in zip(inside, inside[1:]))
    gap_ms = {q: round(1000 * gaps[int(q * (len(gaps) - 1))], 2) for q in (0.5, 0.99)} if gaps else {}
    if gaps:
        gap_ms["max"] = round(1000 * gaps[-1], 2)
    ratio = None
    if sim0 and sim1 and sim1[0] > sim0[0]:
        ratio = (sim1[1] - sim0[1]) / 1000.0 / (sim1[0] - sim0[0])
    wall = end - start
    return {"load": load, "flooded_s": round(wall, 1), "sim_wall_ratio": None if ratio is None else round(ratio, 4),
            "late_fraction": round(late, 5), "step_gap_ms": gap_ms, "mission_completed": gcs.done, "failsafe": gcs.failsafe[:3],
            "mission_items": len(items), "items_reached": len(gcs.reached),
            "vehicle_rx_bad_total": named.get("RX_BAD"), "vehicle_rx_dropped_total": named.get("RX_DROP"),
            "flooder" if load != "hog" else "hog": flood,
            "cpu_pct": {k: round(100.0 * v / wall, 1) for k, v in cpu.items()},
            "goals": {"sim_wall_ratio": ">= 0.99", "late_fraction": "< 0.01", "mission_completed": True,
                      "failsafe": []}}


def run(args) -> dict:
    from mavreact.errors import UserError
    if not Path(args.mission).is_file():
        raise UserError(f"--mission {args.mission}: no such file")
    if not (args.rate >= 0 and args.big_rate >= 0 and 0 < args.limit_s <= 900 and args.dl_loss_s > 0):
        raise UserError("--rate and --big-rate must be >= 0, --limit-s in (0, 900], --dl-loss-s > 0")
    machine = f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}"
    fly = (args.mission, args.rate, args.big_rate, args.limit_s, args.dl_loss_s)
    if args.instance is not None:
        from .ports import instance_free
        if not instance_free(args.instance):
            raise UserError(f"--instance {args.instance}: its ports are in use (a vehicle running there?)")
    with tempfile.TemporaryDirectory(prefix="mavreact-flood-") as tmp:
        result = fly_flooded(*fly, _run_dir(tmp, "flood"), instance=args.instance)
        if not args.compare:
            result["machine"] = machine
            return result
        hog_pct = min(100.0, result["cpu_pct"].get("flooder", 0.0))
        hogged = fly_flooded(*fly, _run_dir(tmp, "hog"), "hog", hog_pct, args.instance)
        alone = fly_flooded(*fly, _run_dir(tmp, "none"), "none", instance=args.instance)
    keys = ("sim_wall_ratio", "late_fraction", "step_gap_ms", "mission_completed", "failsafe", "cpu_pct")
    return {"flooded": result, "hog": hogged, "unflooded": alone,
            "side_by_side": {name: {k: r[k] for k in keys} for name, r in
                             (("flooded", result), ("hog", hogged), ("unflooded", alone))},
            "machine": machine}


def _run_dir(tmp: str, name: str) -> Path:
    path = Path(tmp) / name
    path.mkdir()
    return path

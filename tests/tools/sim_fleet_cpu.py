"""The simulator's own CPU per vehicle for a fleet in one ``sitl --and`` process (docs/design.md,
the sim link): the simulator is flown by a lean answering client of this script (one lockstep
answer per state, an altitude hold to 3 m on the state's own numbers), so the figure is the
simulator's alone, not a controller's.

    PYTHONPATH=. python tests/tools/sim_fleet_cpu.py --vehicles 10 25 50 --seconds 20
    PYTHONPATH=. python tests/tools/sim_fleet_cpu.py --vehicles 50 --carrier   # every vehicle on one connection
    PYTHONPATH=. python tests/tools/sim_fleet_cpu.py --sim-dir /tmp/old --vehicles 50   # another tree's sitl

Per run, one JSON line: vehicles, the simulator's CPU (user + system, from /proc) over the
measured window as a percentage of one core, the CPU per vehicle per second of sim time flown
(the share of a core one vehicle costs in real time, whether or not a loaded machine kept up),
the slowest vehicle's sim time over the window's wall time (1.0: real time), and the machine's
load average. ``--sensors
realistic --speed 1`` unless ``--sim-args`` says otherwise.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import select
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE.parent.parent)]
from sitl.airframe import load_airframe  # noqa: E402
from sitl.contract import vehicle_sysid  # noqa: E402
from sitl.wire import Encoder  # noqa: E402

BASE_INSTANCE = 400  # ports 4960+: clear of the tests (instances 20-250) and their controllers


def hover_command() -> float:
    a = load_airframe()
    return math.sqrt(a.mass_kg * a.gravity_m_s2 / (4 * a.thrust_coefficient_n_per_rad_s2)) / a.rotor_speed_max_rad_s


_HSQ = 115  # HIL_STATE_QUATERNION: time_usec at payload offset 0, alt (mm) at 44, vz (cm/s) at 52
_TIME, _ALT, _VZ = struct.Struct("<Q"), struct.Struct("<i"), struct.Struct("<h")


class Answerer:
    """Answers every vehicle's states: an altitude hold (P on height, D on climb rate). Lean on
    purpose (the frames' headers walked in place, no CRC check on loopback), so that it keeps
    up with fifty vehicles and the simulator's figure is not the client's."""

    def __init__(self, instances: list, carrier: bool) -> None:
        self.u0 = hover_command()
        self.socks = [socket.create_connection(("127.0.0.1", 4560 + i), timeout=10) for i in instances]
        for s in self.socks:
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.rest = {s: b"" for s in self.socks}
        self.enc = {vehicle_sysid(i): Encoder(vehicle_sysid(i), 1) for i in instances}
        self.ground_mm = {}
        self.sim_us = dict.fromkeys(self.enc, 0)
        self.carrier = self.socks[0] if carrier else None

    def _answers(self, data: bytes) -> tuple:
        out = []
        i, n = 0, len(data)
        u0, ground, sim_us, enc = self.u0, self.ground_mm, self.sim_us, self.enc
        while i + 12 <= n:
            end = i + 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
            if end > n:
                break
            if data[i + 7] == _HSQ and not data[i + 8] and not data[i + 9]:
                sysid = data[i + 5]
                p = data[i + 10:i + 10 + data[i + 1]]
                if len(p) < 64:  # MAVLink 2 strips trailing zero bytes (at rest on the ground: no acceleration)
                    p += bytes(64 - len(p))
                t = _TIME.unpack_from(p, 0)[0]
                alt = _ALT.unpack_from(p, 44)[0]
                vz = _VZ.unpack_from(p, 52)[0]
                up_m = (alt - ground.setdefault(sysid, alt)) / 1000.0
                u = min(max(u0 * (1.0 + 0.08 * (3.0 - up_m) - 0.1 * vz / 100.0), 0.0), 1.0)
                sim_us[sysid] = t
                out.append(enc[sysid].hil_actuator_controls(t, u, u, u, u, 128, 1))
            i = end
        return out, data[i:]

    def run(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for s in select.select(self.socks, [], [], 0.5)[0]:
                data = s.recv(1 << 20)
                if not data:
                    raise ConnectionError("the simulator closed a connection")
                out, self.rest[s] = self._answers(self.rest[s] + data)
                if out:
                    (self.carrier or s).sendall(b"".join(out))

    def close(self) -> None:
        for s in self.socks:
            s.close()


def cpu_s(pid: int) -> float:
    f = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def measure(n: int, seconds: float, warmup_s: float, carrier: bool, sim_dir: Path, sim_args: list) -> dict:
    instances = list(range(BASE_INSTANCE, BASE_INSTANCE + n))
    argv = [sys.executable, "-m", "sitl"]
    for k, i in enumerate(instances):
        argv += (["--and"] if k else []) + ["--instance", str(i), "--seed", str(k), "--initial-position",
                                           f"{3 * (k // 10)},{3 * (k % 10)},0", *sim_args]
    sim = subprocess.Popen(argv, cwd=sim_dir, env={**os.environ, "PYTHONPATH": str(sim_dir)},
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in sim.stdout:
            if f"sitl instance {instances[-1]} listening" in line:
                break
        else:
            raise RuntimeError("the simulator did not start")
        client = Answerer(instances, carrier)
        client.run(warmup_s)
        c0, t0, s0 = cpu_s(sim.pid), time.monotonic(), dict(client.sim_us)
        client.run(seconds)
        c1, t1 = cpu_s(sim.pid), time.monotonic()
        flown_s = [(client.sim_us[k] - s0[k]) / 1e6 for k in s0]
        client.close()
    finally:
        sim.terminate()
        sim.wait(timeout=20)
    cpu = 100.0 * (c1 - c0) / (t1 - t0)
    per_sim_s = 100.0 * (c1 - c0) / sum(flown_s)  # a core's share per vehicle flying in real time
    return {"vehicles": n, "carrier": carrier, "sim_cpu_pct": round(cpu, 1), "per_vehicle_pct": round(per_sim_s, 2),
            "slowest_realtime": round(min(flown_s) / (t1 - t0), 3), "loadavg_1m": os.getloadavg()[0]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--vehicles", type=int, nargs="+", default=[10, 25, 50])
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--warmup", type=float, default=5.0)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--carrier", action="store_true", help="answer every vehicle on the first vehicle's connection")
    p.add_argument("--sim-dir", type=Path, default=HERE.parent.parent, help="the tree whose sitl runs")
    p.add_argument("--sim-args", default="--sensors realistic --speed 1")
    a = p.parse_args()
    for n in a.vehicles:
        for _ in range(a.repeat):
            print(json.dumps(measure(n, a.seconds, a.warmup, a.carrier, a.sim_dir, a.sim_args.split())), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

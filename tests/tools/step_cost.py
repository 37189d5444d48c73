"""The controller's CPU per control step, measured in-process on a recorded flight (load moves it
less than a real-time figure), and a check that the replay answers with the same controls.

``python tests/tools/step_cost.py record FILE [SIM_S]`` from the repository root: a simulator
process (``--speed max``, realistic sensors, seed 3) and a vehicle built in this process (the EKF,
``--fly-setpoint 1,1,-2``, no ground links) fly SIM_S sim seconds (default 40); every chunk of bytes
the sim link read and every controls frame it sent go to FILE (a pickle).

``python tests/tools/step_cost.py replay FILE [REPEATS]``: a fresh vehicle of the same config is
fed the recorded chunks (``Vehicle._on_sim_readable``, the controls collected instead of sent),
REPEATS times (default 5); prints one JSON line: the median (and the least) over the repeats of
the CPU (``process_time``) per control step after the EKF aligned, in µs, and whether every controls
frame is the recorded one. Record once, then replay in two trees (``git archive REV | tar -x -C
DIR``) to compare: the same file feeds both.
"""
from __future__ import annotations

import json
import pickle
import statistics
import subprocess
import sys
import time

sys.path.insert(0, ".")

from mavreact.bench.ports import free_instances  # noqa: E402
from mavreact.vehicle.build import build  # noqa: E402
from mavreact.vehicle.config import VehicleConfig  # noqa: E402
from sitl.busypoll import settle_gc  # noqa: E402
from sitl.wire import StateReader  # noqa: E402

SEED = 3
SETPOINT = (1.0, 1.0, -2.0)
WARM_S = 12.0  # the EKF aligns and passes its GPS checks (10 s): steps after this are counted


def _config(instance: int, sim_s: float) -> VehicleConfig:
    return VehicleConfig(instance=instance, estimator="ekf", fly_setpoint=SETPOINT, exit_after_s=sim_s)


def record(path: str, sim_s: float) -> None:
    instance = free_instances(1, 2900, 3000)
    sim = subprocess.Popen([sys.executable, "-m", "mavreact", "sitl", "--instance", str(instance), "--speed", "max",
                            "--sensors", "realistic", "--seed", str(SEED)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in sim.stdout:
            if "listening" in line:
                break
        v = build(_config(instance, sim_s))
        chunks: list[bytes] = []
        sent: list[bytes] = []
        receive, send = v.sim.receive, v.sim._send_frame

        def receive_recorded(data=None):
            if data is None:
                try:
                    data = v.sim.sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    return [], False
                except OSError:
                    data = b""
            chunks.append(data)
            return receive(data)

        def send_recorded(frame):
            sent.append(frame)
            return send(frame)

        v.sim.receive, v.sim._send_frame = receive_recorded, send_recorded
        v.run()
    finally:
        sim.terminate()
        sim.wait(timeout=30)
    with open(path, "wb") as f:
        pickle.dump({"instance": instance, "sim_s": sim_s, "chunks": chunks, "sent": sent}, f)
    print(json.dumps({"chunks": len(chunks), "controls": len(sent)}))


def replay_once(rec: dict, max_steps: int | None = None) -> tuple[float, int, bool]:
    """(CPU s of the steps after ``WARM_S``, those steps, every controls frame the recorded one);
    ``max_steps``: stop after that many control steps."""
    v = build(_config(rec["instance"], rec["sim_s"]))
    sim = v.sim
    sim.connected, sim.parser, sim.held = True, StateReader(), []
    held = sim.held
    warm = int(WARM_S * 250)
    settle_gc()
    cpu, steps = 0.0, 0
    clock = time.process_time
    for data in rec["chunks"]:
        n, t = len(held), clock()
        v._on_sim_readable(data)
        dt = clock() - t
        if n >= warm:
            cpu += dt
            steps += len(held) - n
        if v.stopping or (max_steps is not None and len(held) >= max_steps):
            break
    same = held == rec["sent"][:len(held)] and len(held) >= len(rec["sent"]) - 1
    v.close()
    return cpu, steps, same


def replay(path: str, repeats: int) -> None:
    with open(path, "rb") as f:
        rec = pickle.load(f)
    per_step, same_all = [], True
    for _ in range(repeats):
        cpu, steps, same = replay_once(rec)
        per_step.append(cpu / steps * 1e6)
        same_all &= same
    print(json.dumps({"us_per_step": round(statistics.median(per_step), 1), "min": round(min(per_step), 1),
                      "runs": [round(x, 1) for x in per_step], "same_controls": same_all}))


def main(argv: list[str]) -> int:
    if len(argv) >= 2 and argv[0] == "record":
        record(argv[1], float(argv[2]) if len(argv) > 2 else 40.0)
    elif len(argv) >= 2 and argv[0] == "replay":
        replay(argv[1], int(argv[2]) if len(argv) > 2 else 5)
    else:
        print("usage: step_cost.py record FILE [SIM_S] | replay FILE [REPEATS]", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

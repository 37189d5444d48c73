"""``mavreact up``: two vehicles spawned apart, a killed controller is restarted, SIGTERM
leaves no process behind."""
from __future__ import annotations

import os
import re
import signal
import time

import pytest
from conftest import allocate_instance, free_udp_port
from vehicle_helpers import Client

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _pids(text: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started (\w+ \d+) \(pid (\d+)\)", text)}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie of a child we did not reap counts as gone
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _wait_log(processes, proc, pattern: str, timeout: float = 20.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = processes.log(proc)
        if re.search(pattern, text):
            return text
        time.sleep(0.05)
    raise AssertionError(f"{pattern!r} not in log:\n{processes.log(proc)}")


def test_that_up_runs_a_supervised_fleet_and_stops_it_completely(processes, tmp_path):
    i = allocate_instance(2)
    up = processes.mavreact("up", "--vehicles", "2", "--speed", "max", "--instance", str(i),
                            "--gcs-port", str(free_udp_port()), "--log-dir", str(tmp_path / "logs"),
                            "--no-bus",  # UDP only here (tests never touch the default router port 7447)
                            "--sensors", "ideal", "--estimator", "truth")  # exact spawn positions below
    text = _wait_log(processes, up, r"Ctrl-C stops everything")
    assert "MAVProxy: mavproxy.py --master=udpin" in text and "udpin://0.0.0.0:" in text
    clients = [Client(i), Client(i + 1)]
    try:
        for k, c in enumerate(clients):
            c.connect()
            pos = c.wait_type("LOCAL_POSITION_NED", 20)
            assert abs(pos.y - 3.0 * k) < 0.01 and abs(pos.x) < 0.01 and abs(pos.z) < 0.01  # spawn 3 m apart

        pids = _pids(processes.log(up))
        os.kill(pids[f"controller {i}"], signal.SIGKILL)
        _wait_log(processes, up, rf"controller {i} exited with code -9")
        text = _wait_log(processes, up, rf"restarting controller {i}")
        text = _wait_log(processes, up, rf"started controller {i} \(pid (?!{pids[f'controller {i}']}\))")
        restarted = _pids(text)[f"controller {i}"]
        assert restarted != pids[f"controller {i}"]
        # the restarted controller is the vehicle again: fresh heartbeats, same sysid
        clients[0].conn.recv_match(blocking=False)  # drop the backlog
        t0 = time.monotonic()
        clients[0].wait_type("HEARTBEAT", 20, lambda m: time.monotonic() - t0 > 0.2)
    finally:
        for c in clients:
            c.close()

    all_pids = list(_pids(processes.log(up)).values())
    os.kill(up.pid, signal.SIGTERM)
    assert up.wait(timeout=15) == 0
    assert "all processes stopped" in processes.log(up)
    assert not [p for p in all_pids if _alive(p)]

"""The real-time policy of a paced fleet (``mavreact.launcher.realtime``): ``up`` at ``--speed 1``
gives each simulator/controller pair's main thread ``SCHED_FIFO`` (where this user may), leaves
their other threads and ``--no-realtime`` fleets ordinary, and a simulator that falls behind real
time gives the policy up (``sitl.pacing.leave_realtime``)."""
from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

import pytest
from conftest import allocate_instance, free_udp_port
from test_sitl_process import HOVER_U, Controller, start_sitl, wait_for_line

from mavreact.launcher import realtime

pytestmark = pytest.mark.integration

FIFO = os.SCHED_FIFO


def _policy(tid: int) -> int:
    return os.sched_getscheduler(tid) & ~os.SCHED_RESET_ON_FORK


def _may_use_fifo() -> bool:
    """Can this user give a process SCHED_FIFO? (root, CAP_SYS_NICE or an RLIMIT_RTPRIO)"""
    import subprocess
    import sys
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(5)"])
    try:
        return realtime(child.pid)
    finally:
        child.kill()
        child.wait()


def _started(text: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started ((?:sitl|controller) [\d-]+) \(pid (\d+)\)", text)}


def _up(processes, tmp_path, *extra: str):
    i = allocate_instance(2)
    up = processes.mavreact("up", "--vehicles", "2", "--speed", "1", "--instance", str(i),
                            "--gcs-port", str(free_udp_port()), "--log-dir", str(tmp_path / "logs"), "--no-bus",
                            "--sensors", "ideal", "--estimator", "truth", *extra)
    text = wait_for_line(processes, up, "Ctrl-C stops everything", 30.0)
    pids = _started(text)
    assert sorted(name.split()[0] for name in pids) in (["controller", "sitl"], ["controller"] * 2 + ["sitl"] * 2)
    return up, pids, text


def _stop(processes, up) -> None:
    os.kill(up.pid, signal.SIGTERM)
    assert up.wait(timeout=20) == 0, processes.log(up)


def test_that_up_at_real_time_gives_the_vehicle_pairs_fifo_and_only_their_main_threads(processes, tmp_path):
    allowed = _may_use_fifo()
    up, pids, text = _up(processes, tmp_path)
    try:
        for name, pid in pids.items():
            if allowed:
                assert _policy(pid) == FIFO, name
                assert os.sched_getparam(pid).sched_priority == 1, name
                assert os.sched_getscheduler(pid) & os.SCHED_RESET_ON_FORK, name  # what it starts is ordinary
            else:
                assert _policy(pid) == os.SCHED_OTHER, name
        if allowed:  # the controller's other threads (zenoh's, the log writers) stay ordinary
            ctl = next(pid for name, pid in pids.items() if name.startswith("controller"))
            others = [int(t) for t in os.listdir(f"/proc/{ctl}/task") if int(t) != ctl]
            assert all(_policy(t) == os.SCHED_OTHER for t in others)
            assert "no real-time priority here" not in text
        else:
            assert "no real-time priority here (SCHED_FIFO needs root or CAP_SYS_NICE)" in text
    finally:
        _stop(processes, up)


def test_that_no_realtime_leaves_the_pairs_ordinary(processes, tmp_path):
    up, pids, text = _up(processes, tmp_path, "--no-realtime")
    try:
        assert all(_policy(pid) == os.SCHED_OTHER for pid in pids.values())
        assert "no real-time priority here" not in text
    finally:
        _stop(processes, up)


def test_that_a_simulator_behind_real_time_leaves_the_realtime_policy(processes, instance):
    """A controller that answers each 4 ms state after 8 ms holds the sim at a third of real
    time: after its 5 s window the simulator says so and is back to SCHED_OTHER."""
    sim = start_sitl(processes, instance, "--speed", "1")
    if not realtime(sim.pid):
        pytest.skip("this user may not use SCHED_FIFO")
    assert _policy(sim.pid) == FIFO
    c = Controller(instance)
    try:
        s = c.state()
        deadline = time.monotonic() + 20.0
        while "left the real-time policy" not in processes.log(sim):
            assert time.monotonic() < deadline, processes.log(sim)
            time.sleep(0.008)
            c.answer(s["HIL_STATE_QUATERNION"].time_usec, [HOVER_U] * 4)
            s = c.state()
        assert "sim at 0." in processes.log(sim)  # the notice of falling behind came first
        assert _policy(sim.pid) == os.SCHED_OTHER
    finally:
        c.close()
    assert Path(f"/proc/{sim.pid}").exists()  # and it flies on

"""``mavreact up`` on the zenoh bus: it starts a router when none answers (and stops it with the
fleet, leaving no process behind), or uses the one that runs (and leaves it running); every
controller is a client of it, seen over the bus with its spawn point."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from bus_helpers import free_tcp_port, start_router, wait_for_log
from conftest import allocate_instance, free_udp_port
from vehicle_helpers import sysid_of

from mavreact.bus.fleet_link import FleetLink
from mavreact.bus.launch import router_reachable

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _pids(text: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"started (\w+(?: \d+)?) \(pid (\d+)\)", text)}


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[-1].split()[0] != "Z"
    except OSError:
        return False


def _spawn_east_m(endpoint: str, sysids: list[int], timeout_s: float = 30.0) -> dict[int, float]:
    """Each vehicle's east position (LOCAL_POSITION_NED.y), read over the bus."""
    east: dict[int, float] = {}
    with FleetLink.connect(endpoint=endpoint) as link:
        deadline = time.monotonic() + timeout_s
        while set(east) != set(sysids):
            assert time.monotonic() < deadline, f"positions over the bus: {east}"
            msg = link.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.1)
            if msg is not None:
                east[msg.get_srcSystem()] = msg.y
    return east


def _up(processes, tmp_path, endpoint: str, vehicles: int):
    i = allocate_instance(vehicles)
    up = processes.mavreact("up", "--vehicles", str(vehicles), "--speed", "max", "--instance", str(i),
                            "--gcs-port", str(free_udp_port()), "--zenoh", endpoint,
                            "--log-dir", str(tmp_path / "logs"),
                            "--sensors", "ideal", "--estimator", "truth")  # exact spawn positions below
    text = wait_for_log(processes, up, "Ctrl-C stops everything", timeout_s=30)
    return up, [sysid_of(i + k) for k in range(vehicles)], text


def _stop(processes, up) -> list[int]:
    pids = list(_pids(processes.log(up)).values())
    os.kill(up.pid, signal.SIGTERM)
    assert up.wait(timeout=20) == 0
    assert "all processes stopped" in processes.log(up)
    return pids


def test_that_up_starts_a_router_for_its_fleet_and_stops_it(processes, tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    assert not router_reachable(endpoint)
    up, sysids, text = _up(processes, tmp_path, endpoint, 2)
    assert f"zenoh router listening on {endpoint} (stopped with the fleet)" in text
    assert "router" in _pids(text)
    assert f"--zenoh {endpoint}" in text  # the connection help names the bus
    _spawn_east_m(endpoint, sysids)  # both streaming
    shown = subprocess.run([sys.executable, "-m", "mavreact", "dashboard", "--zenoh", endpoint, "--duration", "2"],
                           capture_output=True, text=True, timeout=30)
    assert shown.returncode == 0, shown.stderr
    for sysid, east in zip(sysids, ("E+0.00", "E+3.00")):  # spawned 3 m apart, all on the dashboard
        lines = [line for line in shown.stdout.splitlines() if line.startswith(f"V{sysid} ")]
        assert lines and f"N+0.00 {east} D+0.00" in lines[-1], shown.stdout

    pids = _stop(processes, up)
    assert len(pids) == 5  # router, 2 sitl, 2 controllers
    assert not [p for p in pids if _alive(p)], "a process outlived mavreact up"
    assert not router_reachable(endpoint)


def test_that_up_uses_a_running_router_and_leaves_it_running(processes, tmp_path):
    endpoint, router = start_router(processes)
    up, sysids, text = _up(processes, tmp_path, endpoint, 1)
    assert f"zenoh bus: using the router already at {endpoint}" in text
    assert "router" not in _pids(text)
    assert list(_spawn_east_m(endpoint, sysids)) == sysids

    pids = _stop(processes, up)
    assert not [p for p in pids if _alive(p)]
    assert router.poll() is None and router_reachable(endpoint), "the user's router was stopped"


def test_that_ensure_router_starts_one_only_when_none_answers(tmp_path):
    # what mavreact fly calls: start a router when needed, stop only the one it started
    from mavreact.bus.launch import ensure_router

    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    with ensure_router(endpoint, log_path=tmp_path / "router.log") as first:
        assert first.started and router_reachable(endpoint)
        pid = first.proc.pid
        with ensure_router(endpoint) as second:
            assert not second.started  # the first one answers: used, not duplicated
        assert router_reachable(endpoint)  # leaving the second handle stopped nothing
    assert not router_reachable(endpoint) and not _alive(pid)


def test_that_a_router_dies_with_a_killed_launcher(processes, tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    script = ("import sys, time; from mavreact.bus.launch import ensure_router; "
              f"r = ensure_router({endpoint!r}, log_path={str(tmp_path / 'router.log')!r}); "
              "print('router pid', r.proc.pid, flush=True); time.sleep(60)")
    launcher = processes.start(sys.executable, "-c", script, name="launcher")
    text = wait_for_log(processes, launcher, "router pid", timeout_s=20)
    pid = int(text.split("router pid")[1].split()[0])
    assert _alive(pid) and router_reachable(endpoint)
    os.kill(launcher.pid, signal.SIGKILL)  # no chance to clean up: the kernel's parent-death signal does
    deadline = time.monotonic() + 10
    while _alive(pid):
        assert time.monotonic() < deadline, "the router outlived its SIGKILLed launcher"
        time.sleep(0.05)
    assert not router_reachable(endpoint)

"""Across machines: two "machines" made as network namespaces on this one, linked by a veth
pair. Each has its own ``mavreact router`` (listening on its veth address; the second's
``--connect`` reaches the first across the link) and a ``mavreact up`` of 10 vehicles (sysids
1-10 on the first, 11-20 on the second); one ``mavreact dashboard --zenoh`` on the second
machine sees all 20, with their positions (telemetry crossed the router-to-router link, not
just liveliness).

Needs root and iproute2 (``ip netns``); skipped with the reason otherwise. The namespaces and
the veth pair are always removed, whatever the test did.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time

import pytest
from bus_helpers import READY

pytestmark = pytest.mark.integration

VEHICLES_EACH = 10
SUBNET = "10.233.0"
PORT = 7447  # each machine has its own loopback and addresses: the default port on both


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=10)


def _why_no_netns() -> str | None:
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    if shutil.which("ip") is None:
        return "iproute2's ip is not installed"
    probe = f"mrprobe{os.getpid() % 100000}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


@pytest.fixture
def machines(processes):
    """Two namespaces joined by a veth pair: [(name, address), (name, address)]."""
    why = _why_no_netns()
    if why:
        pytest.skip(why)
    tag = os.getpid() % 100000
    names = [f"mr{tag}a", f"mr{tag}b"]
    veth = [f"mrv{tag}a", f"mrv{tag}b"]
    made: list[str] = []
    try:
        for ns in names:
            _ip("netns", "add", ns)
            made.append(ns)
        _ip("link", "add", veth[0], "type", "veth", "peer", "name", veth[1])
        out = []
        for k, (ns, dev) in enumerate(zip(names, veth)):
            address = f"{SUBNET}.{k + 1}"
            _ip("link", "set", dev, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{address}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            out.append((ns, address))
        yield out
    finally:
        processes.stop_all()  # nothing left running in a namespace about to go
        for ns in made:
            _ip("netns", "del", ns, check=False)  # takes its end of the veth pair (and so the pair) with it
        _ip("link", "del", veth[0], check=False)  # if it never moved into a namespace


def _in(processes, ns: str, *args: str) -> subprocess.Popen:
    return processes.start("ip", "netns", "exec", ns, sys.executable, "-m", "mavreact", *args,
                           name=f"{ns}-{args[0]}")


def _wait_log(processes, proc, pattern: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        log = processes.log(proc)
        if re.search(pattern, log):
            return log
        if proc.poll() is not None:
            raise AssertionError(f"exited ({proc.returncode}) before {pattern!r}:\n{log[-3000:]}")
        time.sleep(0.2)
    raise AssertionError(f"{pattern!r} not seen within {timeout_s} s:\n{processes.log(proc)[-3000:]}")


def test_that_one_dashboard_sees_the_vehicles_of_two_machines(machines, processes):
    (ns_a, addr_a), (ns_b, addr_b) = machines
    ep_a, ep_b = f"tcp/{addr_a}:{PORT}", f"tcp/{addr_b}:{PORT}"
    router_a = _in(processes, ns_a, "router", "--listen", ep_a)
    _wait_log(processes, router_a, READY, 20)
    router_b = _in(processes, ns_b, "router", "--listen", ep_b, "--connect", ep_a)
    _wait_log(processes, router_b, READY, 20)
    for k, (ns, ep) in enumerate(((ns_a, ep_a), (ns_b, ep_b))):
        # truth and ideal sensors: the test is about the bus across machines, not the EKF's CPU
        _in(processes, ns, "up", "--vehicles", str(VEHICLES_EACH), "--instance", str(k * VEHICLES_EACH),
            "--zenoh", ep, "--estimator", "truth", "--sensors", "ideal")
    dashboard = _in(processes, ns_b, "dashboard", "--zenoh", ep_b, "--duration", "50")
    wanted = set(range(1, 2 * VEHICLES_EACH + 1))
    deadline = time.monotonic() + 50
    seen: set[int] = set()
    while time.monotonic() < deadline and seen != wanted:
        log = processes.log(dashboard)
        # a plain line with a position: that vehicle's telemetry reached the dashboard
        seen = {int(m) for m in re.findall(r"^V(\d+) .* N[+-]\d", log, re.M)}
        if dashboard.poll() is not None:
            break
        time.sleep(0.5)
    assert seen == wanted, (f"the dashboard on {ns_b} saw {sorted(seen)}, missing {sorted(wanted - seen)}:\n"
                            f"{processes.log(dashboard)[-3000:]}")
    joined = {int(m) for m in re.findall(r"^vehicle (\d+) joined the bus", processes.log(dashboard), re.M)}
    assert joined == wanted  # liveliness crossed the routers too

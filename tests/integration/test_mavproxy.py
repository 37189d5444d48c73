"""A real ground station: MAVProxy (headless, fed commands on stdin) listening for the
vehicle as users run it (``--master=udpin:...``), arms, takes off, lands; a pymavlink
observer on the vehicle's GCS port checks what the vehicle did.

MAVProxy 1.8.75's ``mode land`` cannot command a PX4 vehicle: its mode module passes
pymavlink's PX4 mode tuple where a number is expected and raises before sending anything. The
test lands with ``long NAV_LAND`` (MAV_CMD_NAV_LAND, what QGroundControl's Land sends) and
checks that MAVProxy names the PX4 modes it sees.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
from conftest import allocate_instance, free_udp_port
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]
MAVPROXY = shutil.which("mavproxy.py") or str(Path(__import__("sys").executable).with_name("mavproxy.py"))


def _say(proc, line: str) -> None:
    proc.stdin.write((line + "\n").encode())
    proc.stdin.flush()


def _wait_log(processes, proc, pattern: str, timeout: float = 20.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = processes.log(proc)
        if re.search(pattern, text):
            return text
        time.sleep(0.05)
    raise AssertionError(f"{pattern!r} not in MAVProxy's output:\n{processes.log(proc)[-3000:]}")


def test_that_mavproxy_arms_takes_off_and_lands_the_vehicle(processes, tmp_path):
    i = allocate_instance()
    peer = free_udp_port()
    params = tmp_path / "vehicle.params"
    params.write_text("COM_DISARM_PRFLT 120\n")  # a person types slower than max speed flies
    start_pair(processes, i, controller_args=("--params", str(params)), gcs_peer=peer)
    mp = processes.start(MAVPROXY, f"--master=udpin:127.0.0.1:{peer}", "--no-state",
                         "--default-modules=cmdlong,arm,mode", name="mavproxy", stdin=subprocess.PIPE, cwd=tmp_path)
    observer = Client(i)
    try:
        observer.connect()
        _wait_log(processes, mp, rf"online system {observer.sysid}")
        _wait_log(processes, mp, r"Mode LOITER")

        _say(mp, "arm throttle")
        _wait_log(processes, mp, r"COMPONENT_ARM_DISARM: ACCEPTED")
        observer.wait_type("HEARTBEAT", 10, lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)

        _say(mp, "takeoff 10")
        _wait_log(processes, mp, r"NAV_TAKEOFF: ACCEPTED")
        _wait_log(processes, mp, r"Mode TAKEOFF|AP: mode Takeoff")  # at --speed max the mode may pass between heartbeats
        observer.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -9.8)
        g = observer.wait_type("GLOBAL_POSITION_INT", 5)
        assert abs(g.relative_alt - 10000) < 300  # MAVProxy's takeoff altitude is above home

        _say(mp, "long NAV_LAND")
        _wait_log(processes, mp, r"NAV_LAND: ACCEPTED")
        _wait_log(processes, mp, r"Mode LAND|AP: mode Land")
        observer.wait_type("HEARTBEAT", 60, lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        final = observer.wait_type("LOCAL_POSITION_NED", 5)
        assert abs(final.z) < 0.05
        _wait_log(processes, mp, r"AP: disarmed")
    finally:
        observer.close()
        try:
            _say(mp, "set requireexit True")
            _say(mp, "exit")
            mp.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            pass

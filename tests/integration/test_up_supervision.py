"""``mavreact up`` supervises the simulator too: a simulator killed in flight is restarted and
the controller takes the new simulation for a new vehicle on the ground (no flyaway towards a
target of the old one, mission kept); a child that keeps dying makes ``up`` stop everything and
exit 1 with a line saying so."""
from __future__ import annotations

import math
import os
import signal
import socket
import time

import pytest
from conftest import allocate_instance, free_udp_port
from pymavlink import mavutil
from test_up import _pids, _wait_log
from vehicle_helpers import Client, download_items, upload_items

from mavreact.mission.items import NAV_TAKEOFF, NAV_WAYPOINT, MissionItem

M = mavutil.mavlink
HOME_E7 = (473977420, 85455940)
pytestmark = pytest.mark.integration


def arm_when_ready(c, timeout_s: float = 40.0) -> None:
    """Arm once the pre-arm checks pass (``up`` flies on the EKF, which needs a few seconds)."""
    end = time.monotonic() + timeout_s
    while c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) != M.MAV_RESULT_ACCEPTED:
        assert time.monotonic() < end, "the vehicle never became ready to arm"
        time.sleep(0.5)


def test_that_a_simulator_killed_in_flight_is_restarted_and_nothing_flies_away(processes, tmp_path):
    i = allocate_instance(1)
    # on the simulator's truth: on the EKF a restarted controller aligns first, motors off (see docs/robustness.md)
    # --speed 4: lockstep, the new simulation and the 3 s on the ground are sim time; only the pacing is faster
    up = processes.mavreact("up", "--speed", "4", "--instance", str(i), "--gcs-port", str(free_udp_port()),
                            "--estimator", "truth", "--sensors", "ideal",
                            "--log-dir", str(tmp_path / "logs"), "--no-bus")
    _wait_log(processes, up, r"Ctrl-C stops everything")
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=HOME_E7[0], y=HOME_E7[1], z=6.0),
                 MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param1=30.0,
                             x=HOME_E7[0] + 2000, y=HOME_E7[1], z=6.0)]
        assert upload_items(c, items) == M.MAV_MISSION_ACCEPTED
        arm_when_ready(c)
        assert c.command(M.MAV_CMD_MISSION_START) == M.MAV_RESULT_ACCEPTED
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -4.0 and m.x > 2.0)  # climbing out, on its way
        sitl_pid = _pids(processes.log(up))[f"sitl {i}"]
        start = len(c.log)
        os.kill(sitl_pid, signal.SIGKILL)
        _wait_log(processes, up, rf"restarting sitl {i}")
        c.since(start, "STATUSTEXT", 30, lambda m: "new simulation" in m.text)
        c.wait_type("HEARTBEAT", 10, lambda m: not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
                    and m.system_status == M.MAV_STATE_STANDBY)
        # a new vehicle on the ground: it stays there, at the spawn point, for seconds of sim time
        t_end = c.wait_type("ATTITUDE", 5).time_boot_ms + 3000
        while True:
            pos = c.wait_type("LOCAL_POSITION_NED", 5)
            assert math.hypot(pos.x, pos.y) < 0.5 and abs(pos.z) < 0.2, pos
            if pos.time_boot_ms > t_end:
                break
        assert not c.armed()
        home = c.wait_type("HOME_POSITION", 10)
        assert abs(home.latitude - HOME_E7[0]) < 20 and abs(home.longitude - HOME_E7[1]) < 20  # where it is now
        assert [m.command for m in download_items(c)] == [NAV_TAKEOFF, NAV_WAYPOINT]  # the mission is kept
    finally:
        c.close()
    os.kill(up.pid, signal.SIGTERM)
    assert up.wait(timeout=15) == 0


def test_that_up_gives_up_on_a_controller_that_keeps_dying_and_says_so(processes, tmp_path):
    i = allocate_instance(1)
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("0.0.0.0", 18570 + i))  # the controller cannot listen on its GCS port: it exits at once
    try:
        up = processes.mavreact("up", "--speed", "max", "--instance", str(i), "--gcs-port", str(free_udp_port()),
                                "--log-dir", str(tmp_path / "logs"), "--no-bus")
        assert up.wait(timeout=90) == 1
    finally:
        blocker.close()
    text = processes.log(up)
    last = text.strip().splitlines()[-1]
    assert "gave up restarting controller" in last and "Traceback" not in text, text
    assert "all processes stopped" in text

"""A controller restarted under a vehicle in flight takes it over where it is and holds."""
from __future__ import annotations

import math
import os
import signal

import pytest
from conftest import allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_that_a_restarted_controller_holds_a_vehicle_caught_climbing(processes):
    i = allocate_instance()
    # 10x real time, not max: the climb between 4 m and the top lasts ~3 s of sim time, which at
    # 60x is a sample or two of the 30 Hz (wall) telemetry; at 10x it is about ten
    _, ctl = start_pair(processes, i, sitl_args=("--speed", "10"))
    c = Client(i)
    try:
        c.connect()
        home_alt_m = c.wait_type("HOME_POSITION", 10).altitude / 1000.0
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, home_alt_m + 10.0) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        # kill the controller mid-climb, while the vehicle still goes up at more than 1 m/s
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -4.0 and m.vz < -1.0)
        os.killpg(ctl.pid, signal.SIGKILL)
        ctl.wait()
        processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}", "--api", "none")
        # the new controller (no peer yet: it learns ours from our next heartbeat) reports armed
        c.wait_type("HEARTBEAT", 20, lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        # it stays in the air: over the next seconds of sim time the height never drops below 3 m
        # and the vehicle comes to rest near where it was caught
        start = c.wait_type("LOCAL_POSITION_NED", 5).time_boot_ms
        last = c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.time_boot_ms > start + 8000 or m.z > -3.0)
        assert last.z < -3.0, "the vehicle fell after the takeover"
        assert abs(last.vz) < 0.3
    finally:
        c.close()

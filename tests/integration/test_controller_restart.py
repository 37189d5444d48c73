"""A controller killed in flight and started again on its storage (issue 24, item 4): the new
process says nothing until its stored flight is taken back, so no ground station hears
"booting, disarmed, on the ground" from a vehicle that is flying: every HEARTBEAT after the kill
says armed, from the first one on."""
from __future__ import annotations

import os
import signal
import time

import pytest
from conftest import allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

M = mavutil.mavlink
pytestmark = pytest.mark.integration


def test_that_a_restarted_controller_is_heard_armed_from_its_first_frame(processes, tmp_path):
    i = allocate_instance(1)
    args = ("--storage", str(tmp_path / "storage"))
    _, ctl = start_pair(processes, i, controller_args=args)
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"),
                         6.0) == M.MAV_RESULT_ACCEPTED
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -4.0)
        time.sleep(0.3)  # the storage's writer has it
        os.killpg(ctl.pid, signal.SIGKILL)
        ctl.wait()
        c.drain()
        start = len(c.log)
        processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}", "--api", "none",
                           *args)
        c.since(start, "STATUSTEXT", 30, lambda m: "restarted in the air" in m.text)
        c.wait_type("HEARTBEAT", 5)
    finally:
        c.close()
    beats = [m for m in c.log[start:] if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
    assert beats
    disarmed = [m for m in beats if not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED]
    assert not disarmed, f"{len(disarmed)} of {len(beats)} heartbeats said disarmed, e.g. {disarmed[0]}"
    assert all(m.system_status == M.MAV_STATE_ACTIVE for m in beats), [m.system_status for m in beats]

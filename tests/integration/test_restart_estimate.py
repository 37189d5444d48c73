"""A controller killed (-9) during a landing under ``mavreact up`` (the EKF, realistic sensors)
starts its filter from the estimate its storage holds (``estimate.json``, a fraction of a second
old) instead of resetting it onto the first GPS fix: the position it reports over MAVLink after
the restart goes on from the one it reported before (issue 24, item 4). Started afresh, the
filter jumped by the distance between its estimate and the receiver's wandering fix (1.76 m
sideways in the fault campaign; 0.87-1.25 m in this rig on the code before, five runs); seeded,
the first fixes are fused through the innovation gates: the first report after the restart is
2-15 mm from the last before it, and the largest over the next 3 s 0.07-0.15 m (the vehicle's own
drift in the landing; six runs). The controller's log says the filter started from the store."""
from __future__ import annotations

import math
import os
import signal
import time

import pytest
from conftest import allocate_instance, free_udp_port
from pymavlink import mavutil
from test_up import _pids, _wait_log
from vehicle_helpers import Client

M = mavutil.mavlink
pytestmark = pytest.mark.integration
# the largest horizontal move of the reported position from the last one before the kill, over the
# 3 s after the restart: the vehicle lands in place (LAND holds the horizontal position). Below the
# GPS position noise floor (EKF2_GPS_P_NOISE, 0.5 m), 2.7 times the largest seen seeded (0.15 m),
# under half the smallest jump seen unseeded (0.87 m).
JUMP_BOUND_M = 0.4


def test_that_a_controller_restarted_in_a_landing_keeps_its_position_estimate(processes, tmp_path):
    i = allocate_instance(1)
    up = processes.mavreact("up", "--speed", "2", "--instance", str(i), "--gcs-port", str(free_udp_port()),
                            "--log-dir", str(tmp_path / "logs"), "--no-bus")
    _wait_log(processes, up, r"Ctrl-C stops everything")
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        end = time.monotonic() + 40  # up flies on the EKF: arming waits for its pre-arm checks
        while c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) != M.MAV_RESULT_ACCEPTED:
            assert time.monotonic() < end, "the vehicle never became ready to arm"
            time.sleep(0.5)
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"),
                         12.0) == M.MAV_RESULT_ACCEPTED
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -11.5)
        time.sleep(2.0)  # settled in the hover
        assert c.command(M.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"), float("nan"), float("nan"),
                         float("nan")) == M.MAV_RESULT_ACCEPTED
        c.wait_type("LOCAL_POSITION_NED", 30, lambda m: m.z > -9.0)  # descending
        time.sleep(0.3)  # the storage's writer has the landing and a recent estimate

        pid = _pids(processes.log(up))[f"controller {i}"]
        c.drain()
        before = c.last["LOCAL_POSITION_NED"]
        start = len(c.log)
        os.kill(pid, signal.SIGKILL)
        _wait_log(processes, up, rf"restarting controller {i}")
        said = c.since(start, "STATUSTEXT", 30, lambda m: "restarted in the air: landing" in m.text)
        until = time.monotonic() + 3.0
        while time.monotonic() < until:
            c.pump()
    finally:
        c.close()
    # said at the restart's first state, before which nothing is sent: every report after it is the new filter's
    after = [m for m in c.log[c.log.index(said):] if m.get_type() == "LOCAL_POSITION_NED"]
    assert len(after) > 20
    first = after[0]
    assert -before.z > 2.0 and -first.z > 1.0, "the vehicle was no longer in the air"
    moves = [math.hypot(m.x - before.x, m.y - before.y) for m in after]
    print(f"restart in the landing at {-before.z:.1f} m: first position {moves[0]:.3f} m from the last "
          f"before the kill, at most {max(moves):.3f} m over {len(after)} reports")
    assert max(moves) < JUMP_BOUND_M, (
        f"the position estimate jumped {max(moves):.2f} m at the restart (first report {moves[0]:.2f} m away)")
    log = (tmp_path / "logs" / f"controller-{i}.log").read_text()
    assert "the EKF started from its stored estimate" in log, log
    os.kill(up.pid, signal.SIGTERM)
    assert up.wait(timeout=15) == 0

"""A simulator restarted under a flying controller (issue 24, item 3): once the controller has
detected the new simulation (its STATUSTEXT "new simulation ..."), nothing of the old one goes
out on the ground link: no LOCAL_POSITION_NED, GLOBAL_POSITION_INT or GPS_RAW_INT at the old
place and height, no old home, while the EKF aligns on the new vehicle (about a second), then
the new vehicle's state on the ground."""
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
HEIGHT_M = 8.0


def test_that_after_a_simulator_restart_nothing_of_the_old_simulation_is_sent(processes):
    i = allocate_instance(1)
    sim, ctl = start_pair(processes, i, controller_args=("--estimator", "ekf"))
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        end = time.monotonic() + 40
        while c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) != M.MAV_RESULT_ACCEPTED:  # the EKF's pre-arm checks
            assert time.monotonic() < end, "never ready to arm"
            time.sleep(0.5)
        assert c.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"),
                         HEIGHT_M) == M.MAV_RESULT_ACCEPTED
        c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -(HEIGHT_M - 1.0))
        os.killpg(sim.pid, signal.SIGKILL)
        sim.wait()
        # a new simulation on the ground, in real time: the EKF aligns again for a second of wall time
        processes.mavreact("sitl", "--instance", str(i), "--speed", "1")
        c.drain()
        start = len(c.log)
        c.since(start, "STATUSTEXT", 60, lambda m: "new simulation" in m.text)
        detected = len(c.log)
        c.wait_type("LOCAL_POSITION_NED", 30)  # the new vehicle's state, once the EKF is aligned again
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:
            c.pump()
    finally:
        c.close()
    after = c.log[detected:]
    old = [m for m in after if m.get_type() == "LOCAL_POSITION_NED" and m.z < -1.0]
    old += [m for m in after if m.get_type() == "GLOBAL_POSITION_INT" and m.relative_alt > 1000]
    old += [m for m in after if m.get_type() == "GPS_RAW_INT" and m.alt > 488_000 + 1000 * (HEIGHT_M - 2)]
    assert not old, f"{len(old)} messages of the old simulation after its end, e.g. {old[0]}"
    assert any(m.get_type() == "LOCAL_POSITION_NED" for m in after)
    assert ctl.poll() is None

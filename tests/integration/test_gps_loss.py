"""A GPS loss injected in flight (``mavreact fault inject gps off``) through the real processes,
realistic sensors, the controller on its EKF: the injection is denied until SYS_FAILURE_EN is
set (as PX4), arming is refused while the estimate has no global position, and the loss ends in a controlled
landing that STATUSTEXT, SYS_STATUS and ESTIMATOR_STATUS explain."""
from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]
REPO = __import__("pathlib").Path(__file__).resolve().parents[2]


def _fault(c: Client, *args: str) -> subprocess.CompletedProcess:
    """``mavreact fault inject ARGS`` while ``c`` keeps reading (a client that stops reading has
    its socket buffer overrun, and the vehicle's STATUSTEXTs of that moment are lost)."""
    argv = [sys.executable, "-m", "mavreact", "fault", "inject", *args,
            "--connect", f"udpout:127.0.0.1:{18570 + c.instance}"]
    p = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while p.poll() is None and time.monotonic() < deadline:
        c.pump(0.01)
    out, err = p.communicate(timeout=10)
    return subprocess.CompletedProcess(argv, p.returncode, out, err)


def _text(c: Client, needle: str, timeout: float) -> None:
    """Wait for a STATUSTEXT containing ``needle`` (long texts come in chunks: joined here)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        c.pump()
        if needle in "".join(_texts(c)):
            return
    raise AssertionError(f"no STATUSTEXT {needle!r} in {timeout} s; the vehicle said {_texts(c)}")


def _command(c: Client, command: int, *params: float, timeout: float = 10.0):
    c.drain()
    p = list(params) + [0.0] * (7 - len(params))
    c.mav.command_long_send(c.sysid, 1, command, 0, *p)
    return c.wait_type("COMMAND_ACK", timeout, lambda m: m.command == command)


def _texts(c: Client) -> list[str]:
    return [m.text for m in c.log if m.get_type() == "STATUSTEXT"]


def test_that_gps_loss_in_flight_ends_in_a_controlled_landing_the_log_explains(processes, instance, tmp_path):
    truth = tmp_path / "truth.csv"
    start_pair(processes, instance, sitl_args=("--sensors", "realistic", "--truth-csv", str(truth)),
               controller_args=("--estimator", "ekf"))
    c = Client(instance)
    c.wait_type("HEARTBEAT", 30, lambda m: m.get_srcComponent() == 1 and m.system_status == M.MAV_STATE_STANDBY)  # the EKF is aligned
    denied = _fault(c, "gps", "off")  # SYS_FAILURE_EN is 0: PX4 denies the command
    assert denied.returncode == 1 and "DENIED" in denied.stderr.upper(), denied
    # GPS off on the ground: once the estimate has no global position, arming is refused with
    # PX4's reason (waited for, not raced: at --speed max the 10 s GPS check passes in a blink)
    assert _fault(c, "gps", "off", "--enable").returncode == 0
    c.wait_type("ESTIMATOR_STATUS", 60, lambda m: not m.flags & M.ESTIMATOR_POS_HORIZ_ABS)
    ack = _command(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == M.MAV_RESULT_DENIED
    _text(c, "Preflight Fail", 5)
    assert _fault(c, "gps", "ok").returncode == 0
    c.wait_type("ESTIMATOR_STATUS", 60, lambda m: m.flags & M.ESTIMATOR_POS_HORIZ_ABS)
    for _ in range(50):
        if _command(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED:
            break
    else:
        raise AssertionError(f"never armed: {_texts(c)[-3:]}")
    assert _command(c, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"), float("nan"), 8.0).result == \
        M.MAV_RESULT_ACCEPTED
    c.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -7.5)
    sys_status = c.wait_type("SYS_STATUS", 10)
    assert sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS

    c.log.clear()  # the texts of the ground test above are not the flight's
    assert _fault(c, "gps", "off").returncode == 0  # SYS_FAILURE_EN stays 1

    _text(c, "CMD_INJECT_FAILURE, gps off", 10)
    _text(c, "GPS data stopped", 30)
    _text(c, "no global position (GPS lost): holding altitude, landing in 5 s", 30)
    c.wait_type("HEARTBEAT", 30, lambda m: m.get_srcComponent() == 1 and mavutil.mode_string_v10(m) == "LAND")
    status = c.wait_type("ESTIMATOR_STATUS", 10)
    assert not status.flags & M.ESTIMATOR_POS_HORIZ_ABS
    sys_status = c.wait_type("SYS_STATUS", 10)
    assert not sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_GPS
    assert not sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    c.wait_type("HEARTBEAT", 120, lambda m: m.get_srcComponent() == 1  # the autopilot (a camera also beats)
                and not m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)  # landed and disarmed
    _text(c, "disarmed: landed", 10)
    # the truth: a descent held to the landing speed, upright, near where GPS was lost
    c.conn.close()
    processes.stop_all()  # the simulator writes truth.csv as it stops
    data = np.genfromtxt(truth, delimiter=",", names=True)
    airborne = data["pz"] < -7.5
    lost_at = np.argmax(airborne)  # the climb's end is close to where the failure came
    after = slice(lost_at, None)
    assert np.max(data["vz"][after]) < 1.5  # never a fall: the descent is controlled (MPC_LAND_SPEED 0.7)
    tilt = 2 * np.degrees(np.arcsin(np.clip(np.hypot(data["qx"], data["qy"]), 0, 1)))
    assert np.max(tilt[after]) < 20.0
    drift = np.hypot(data["px"][-1] - data["px"][lost_at], data["py"][-1] - data["py"][lost_at])
    assert drift < 10.0
    assert data["pz"][-1] > -0.05  # on the ground

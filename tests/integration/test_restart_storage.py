"""A controller killed (-9) in flight under ``mavreact up`` comes back from its storage: the
mission resumes at the current item in MISSION mode, with the original home, the parameters
and the mission as they were, and a signed ARM captured before the restart is refused as a
replay after it (the signing streams' timestamps are stored). It flies on the EKF (``up``'s
default): the restarted filter starts in the air from its first samples, with no height lost,
and the ground station, silent since the kill, hears the restart's STATUSTEXT (the admitted
telemetry peers are stored)."""
from __future__ import annotations

import os
import signal
import time

import pytest
from conftest import allocate_instance, free_udp_port
from pymavlink import mavutil
from test_up import _pids, _wait_log
from vehicle_helpers import Client, download_items, upload_items

from mavreact.ground.connection import setup_signing
from mavreact.mission.items import NAV_TAKEOFF, NAV_WAYPOINT, MissionItem
from mavreact.protocol.signing import passphrase_to_key

M = mavutil.mavlink
HOME_E7 = (473977420, 85455940)
PASSPHRASE = "mavreact storage test"
pytestmark = pytest.mark.integration


def test_that_a_controller_killed_in_flight_takes_its_flight_back_and_refuses_a_replay(processes, tmp_path):
    i = allocate_instance(1)
    key_file = tmp_path / "key.txt"
    key_file.write_text(PASSPHRASE + "\n")
    # --speed 4: lockstep, the simulation waits for the killed controller; only the pacing is faster
    up = processes.mavreact("up", "--speed", "4", "--instance", str(i), "--gcs-port", str(free_udp_port()),
                            "--log-dir", str(tmp_path / "logs"), "--no-bus", "--signing-key", str(key_file))
    _wait_log(processes, up, r"Ctrl-C stops everything")
    c = Client(i)
    setup_signing(c.conn, passphrase_to_key(PASSPHRASE))
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        assert c.set_param("MPC_XY_CRUISE", 4.0).param_value == 4.0
        items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=HOME_E7[0], y=HOME_E7[1], z=5.0),
                 MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param1=2.0,
                             x=HOME_E7[0] + 1500, y=HOME_E7[1], z=5.0),
                 MissionItem(2, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param1=60.0,
                             x=HOME_E7[0] + 1500, y=HOME_E7[1] + 3000, z=5.0)]
        assert upload_items(c, items) == M.MAV_MISSION_ACCEPTED
        end = time.monotonic() + 40  # up flies on the EKF: arming waits for its pre-arm checks
        while True:
            arm = c.mav.command_long_encode(c.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            captured = arm.pack(c.mav)  # what an eavesdropper records
            c.drain()
            c.conn.write(captured)
            if c.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM).result == 0:
                break
            assert time.monotonic() < end, "the vehicle never became ready to arm"
            time.sleep(0.5)
        assert c.command(M.MAV_CMD_MISSION_START) == M.MAV_RESULT_ACCEPTED
        home = c.wait_type("HOME_POSITION", 10)
        c.wait_type("MISSION_CURRENT", 60, lambda m: m.seq == 1)  # on its way to item 1 (item 2 still ahead)
        height_m = -c.wait_type("LOCAL_POSITION_NED", 5).z
        time.sleep(0.2)  # the storage's writer has it on disk (it writes within milliseconds of a change)

        pid = _pids(processes.log(up))[f"controller {i}"]
        c.drain()
        start = len(c.log)
        c._next_hb = float("inf")  # the ground station stays silent: no HEARTBEAT admits it again
        os.kill(pid, signal.SIGKILL)
        _wait_log(processes, up, rf"restarting controller {i}")
        text = c.since(start, "STATUSTEXT", 30, lambda m: "restarted in the air" in m.text)
        rest = c.since(start, "STATUSTEXT", 5, lambda m: m.id == text.id and m.chunk_seq == 1)  # 50 chars a frame
        # at the stored current item: 1, or 2 when a loaded machine let the vehicle reach item 1 first
        assert text.text + rest.text in ("restarted in the air: resuming the mission at item 1",
                                         "restarted in the air: resuming the mission at item 2")
        c._next_hb = 0.0
        after = [m.z for m in c.log[start:] if m.get_type() == "LOCAL_POSITION_NED"]
        after += [c.wait_type("LOCAL_POSITION_NED", 5).z for _ in range(10)]
        assert max(after) < -(height_m - 0.5)  # the in-air start holds the height (the EKF's, within ~0.1 m of truth)
        beat = c.wait_type("HEARTBEAT", 5, lambda m: m.get_srcComponent() == 1 and mavutil.mode_string_v10(m) == "MISSION")
        assert beat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert c.wait_type("MISSION_CURRENT", 5).seq in (1, 2)
        assert c.wait_type("LOCAL_POSITION_NED", 5).z < -3.0  # still flying, never cut
        back = c.wait_type("HOME_POSITION", 10)
        assert (back.latitude, back.longitude) == (home.latitude, home.longitude)  # the original home
        c.wait_type("MISSION_ITEM_REACHED", 60, lambda m: m.seq == 2)  # it flies on to the next item
        c.mav.param_request_read_send(c.sysid, 1, b"MPC_XY_CRUISE", -1)
        assert c.wait_type("PARAM_VALUE", 5, lambda m: m.param_id == "MPC_XY_CRUISE").param_value == 4.0
        assert [m.command for m in download_items(c)] == [NAV_TAKEOFF, NAV_WAYPOINT, NAV_WAYPOINT]

        c.drain()
        c.conn.write(captured)  # the eavesdropper replays the ARM after the restart
        ack = c.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM)
        assert ack.result == M.MAV_RESULT_DENIED
    finally:
        c.close()
    os.kill(up.pid, signal.SIGTERM)
    assert up.wait(timeout=15) == 0

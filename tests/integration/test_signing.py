"""MAVLink 2 signing through the real controller (``--signing-key``): unsigned, wrongly signed
and replayed writes are refused with an answer, signed ones accepted; telemetry still reaches
an unsigned listener, signed; the ground CLI signs with ``--signing-key``."""
from __future__ import annotations

import subprocess
import sys

import pytest
from conftest import REPO, Processes, allocate_instance, free_udp_port
from pymavlink import mavutil
from vehicle_helpers import Client, download_items, start_pair, upload_items

from mavreact.ground.connection import setup_signing
from mavreact.mission.items import NAV_TAKEOFF, NAV_WAYPOINT, MissionItem
from mavreact.protocol.signing import passphrase_to_key

M = mavutil.mavlink
PASSPHRASE = "mavreact signing test"
KEY = passphrase_to_key(PASSPHRASE)
pytestmark = [pytest.mark.integration, pytest.mark.slow]


@pytest.fixture(scope="module")
def signed_vehicle(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("signing")
    key_file = tmp / "key.txt"
    key_file.write_text(PASSPHRASE + "\n")  # MAVProxy's passphrase form
    procs = Processes(tmp)
    i = allocate_instance()
    peer = free_udp_port()
    start_pair(procs, i, controller_args=("--signing-key", str(key_file)), gcs_peer=peer)
    # the unsigned listener is where QGC listens: the GCS link's default peer. An unsigned sender
    # never joins the telemetry list of a signing vehicle; its reads are answered to it alone
    plain, signed = Client(i, source_system=245), Client(i, source_system=246)
    plain.conn.close()
    plain.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{peer}", source_system=245, source_component=190)
    setup_signing(signed.conn, KEY)
    try:
        signed.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        plain.connect()
        assert signed.set_param("COM_DISARM_PRFLT", 600.0).param_value == 600.0  # stays armed on the ground
        assert signed.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, 100_000) == 0  # 10 Hz
        yield i, plain, signed, key_file
    finally:
        plain.close()
        signed.close()
        procs.stop_all()


def _armed_now(c: Client) -> bool:
    c.drain()
    c.wait_type("HEARTBEAT", 5)
    c.wait_type("HEARTBEAT", 5)  # one full period (0.1 s) after the command
    return c.armed()


def _frame_signed(msg) -> bool:
    return bool(msg.get_msgbuf()[2] & 0x01)


def test_that_telemetry_reaches_an_unsigned_listener_signed(signed_vehicle):
    _, plain, _, _ = signed_vehicle
    for name in ("HEARTBEAT", "ATTITUDE", "LOCAL_POSITION_NED", "SYS_STATUS"):
        msg = plain.wait_type(name, 5)
        assert _frame_signed(msg), name
    # and it verifies with the key (pymavlink parser holding the key)
    rx = mavutil.mavlink.MAVLink(None)
    rx.signing.secret_key = KEY
    (back,) = rx.parse_buffer(plain.wait_type("HEARTBEAT", 5).get_msgbuf())
    assert back.get_signed()


def test_that_an_unsigned_arm_is_denied_and_a_signed_one_accepted(signed_vehicle):
    _, plain, signed, _ = signed_vehicle
    assert plain.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
    assert plain.command_int(M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_FRAME_GLOBAL, 1) == M.MAV_RESULT_DENIED
    assert not _armed_now(plain)
    assert signed.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert _armed_now(plain)
    assert signed.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    assert not _armed_now(plain)


def test_that_a_wrong_key_is_denied(signed_vehicle):
    i, plain, _, _ = signed_vehicle
    wrong = Client(i, source_system=247)
    try:
        setup_signing(wrong.conn, passphrase_to_key("not the key"))
        assert wrong.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
        assert wrong.set_mode("MISSION") == M.MAV_RESULT_DENIED
        assert not _armed_now(plain) and plain.mode() != "MISSION"
    finally:
        wrong.close()


def test_that_a_replayed_signed_frame_is_denied(signed_vehicle):
    i, plain, signed, _ = signed_vehicle
    arm = signed.mav.command_long_encode(signed.sysid, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    captured = arm.pack(signed.mav)  # exactly what went on the wire
    signed.drain()
    signed.conn.write(captured)
    assert signed.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM).result == 0
    assert signed.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
    assert not _armed_now(plain)
    # the attacker resends the captured bytes, from its own socket and from the GCS's
    attacker = Client(i, source_system=248)
    try:
        start = len(attacker.log)
        attacker.conn.write(captured)
        attacker.since(start, "COMMAND_ACK", 5, lambda m: m.result == M.MAV_RESULT_DENIED)
        signed.drain()
        signed.conn.write(captured)
        ack = signed.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_COMPONENT_ARM_DISARM)
        assert ack.result == M.MAV_RESULT_DENIED
        assert not _armed_now(plain)
    finally:
        attacker.close()


def test_that_unsigned_parameter_and_mode_writes_change_nothing(signed_vehicle):
    _, plain, signed, _ = signed_vehicle
    assert plain.set_param("RCT_KP", 3.0).param_value == 2.0  # the value stands
    assert plain.set_mode("MISSION") == M.MAV_RESULT_DENIED
    plain.drain()
    plain.mav.set_mode_send(plain.sysid, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4 << 16 | 4 << 24)
    assert plain.wait_type("COMMAND_ACK", 5, lambda m: m.command == M.MAV_CMD_DO_SET_MODE).result == M.MAV_RESULT_DENIED
    plain.drain()
    plain.mav.param_request_read_send(plain.sysid, 1, b"RCT_KP", -1)
    assert plain.wait_type("PARAM_VALUE", 5, lambda m: m.param_id == "RCT_KP").param_value == 2.0  # reads are open
    assert signed.set_param("RCT_KP", 2.0).param_value == 2.0
    assert plain.mode() == "LOITER"


def _items(north_deg: float):
    home = (473977420, 85455940)
    return [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=home[0], y=home[1], z=5.0),
            MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=home[0] + int(north_deg * 1e7),
                        y=home[1], z=5.0)]


def _upload(c: Client, items) -> int:
    return upload_items(c, items)


def _download(c: Client) -> list:
    return [(m.command, m.x, m.y, m.z) for m in download_items(c)]


def test_that_an_unsigned_mission_upload_is_denied_and_the_old_mission_stays(signed_vehicle):
    _, plain, signed, _ = signed_vehicle
    old = _items(0.0002)
    assert _upload(signed, old) == M.MAV_MISSION_ACCEPTED
    assert _upload(plain, _items(0.0005)) == M.MAV_MISSION_DENIED
    plain.drain()
    plain.mav.mission_clear_all_send(plain.sysid, 1, 0)
    assert plain.wait_type("MISSION_ACK", 5, lambda m: m.target_system == plain.conn.mav.srcSystem).type == M.MAV_MISSION_DENIED
    assert _download(plain) == [(it.command, it.x, it.y, it.z) for it in old]  # downloads are open


def _cli(*args, timeout=30):
    return subprocess.run([sys.executable, "-m", "mavreact", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout)


def test_that_the_ground_cli_signs_with_signing_key(signed_vehicle):
    i, plain, _, key_file = signed_vehicle
    url = f"udpout:127.0.0.1:{18570 + i}"
    refused = _cli("mode", "mission", "--connect", url)
    assert refused.returncode == 1 and "denied" in refused.stderr.lower()
    ok = _cli("mode", "mission", "--connect", url, "--signing-key", str(key_file))
    assert ok.returncode == 0, ok.stderr
    plain.wait_type("HEARTBEAT", 5, lambda m: mavutil.mode_string_v10(m) == "MISSION")
    assert signed_vehicle[2].set_mode("LOITER") == M.MAV_RESULT_ACCEPTED
    bad = _cli("mode", "hold", "--connect", url, "--signing-key", str(key_file) + ".missing")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and ".missing" in bad.stderr


def test_that_the_controller_refuses_an_unreadable_key_in_one_line(processes, tmp_path):
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    p = processes.mavreact("controller", "--instance", str(allocate_instance()), "--api", "none",
                           "--signing-key", str(empty))
    assert p.wait(timeout=20) == 2
    out = processes.log(p).strip().splitlines()
    assert len(out) == 1 and "empty" in out[0]

"""The .tlog writer: the standard format, read back by pymavlink and by mavlogdump.py."""
from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import _dashboard_frames as f
import pytest
from pymavlink import mavutil

from mavreact.flightlog.tlog import TlogWriter, log_outgoing, read_tlog

T0 = 1_700_000_000.0  # a fixed unix time, s


def write_sample(path: Path) -> list[bytes]:
    v = f.Vehicle(1)
    signed = f.Vehicle(2, signing_key=b"k" * 32)
    frames = [v.frame(f.heartbeat()),
              v.frame(f.attitude(1000, 0.1, -0.2, 1.5, 0.01, 0.02, 0.03)),
              v.frame(f.named(1000, "RCT_ERR", 0.125)),
              v.frame(f.statustext(6, "Takeoff to 10.0 m")),
              signed.frame(f.heartbeat(f.PX4_AUTO, f.SUB_LOITER, armed=False))]
    with TlogWriter(path) as log:
        for i, frame in enumerate(frames):
            log.write_frame(frame, T0 + 0.25 * i)
    return frames


def test_that_records_are_a_big_endian_microsecond_stamp_then_the_frame(tmp_path):
    path = tmp_path / "flight.tlog"
    frames = write_sample(path)
    data = path.read_bytes()
    assert data[:8] == struct.pack(">Q", int(T0 * 1e6))
    assert data[8:8 + len(frames[0])] == frames[0]
    assert len(data) == sum(8 + len(fr) for fr in frames)
    records = read_tlog(path)
    assert [fr for _, fr in records] == frames
    assert [t for t, _ in records] == pytest.approx([T0 + 0.25 * i for i in range(5)])


def test_that_pymavlink_reads_the_messages_and_timestamps_back(tmp_path):
    path = tmp_path / "flight.tlog"
    write_sample(path)
    log = mavutil.mavlink_connection(str(path))
    got = []
    while (msg := log.recv_match()) is not None:
        got.append(msg)
    log.close()
    assert [m.get_type() for m in got] == ["HEARTBEAT", "ATTITUDE", "NAMED_VALUE_FLOAT", "STATUSTEXT", "HEARTBEAT"]
    assert [m._timestamp for m in got] == pytest.approx([T0 + 0.25 * i for i in range(5)])
    assert got[1].yaw == pytest.approx(1.5) and got[2].name == "RCT_ERR" and got[2].value == 0.125
    assert got[3].text == "Takeoff to 10.0 m"
    assert got[4].get_srcSystem() == 2 and got[4].get_header().incompat_flags & 1  # signed frame kept


def test_that_mavlogdump_reads_it(tmp_path):
    path = tmp_path / "flight.tlog"
    write_sample(path)
    script = shutil.which("mavlogdump.py", path=os.path.dirname(sys.executable)) or shutil.which("mavlogdump.py")
    if script is None:
        pytest.fail("mavlogdump.py is not installed next to the interpreter (pymavlink's script)")
    out = subprocess.run([sys.executable, script, "--types", "ATTITUDE,NAMED_VALUE_FLOAT,STATUSTEXT", str(path)],
                         capture_output=True, text=True, timeout=60, check=True).stdout
    lines = [line for line in out.splitlines() if line.strip()]
    assert len(lines) == 3, out
    assert "ATTITUDE" in lines[0] and "yaw : 1.5" in lines[0]
    assert "RCT_ERR" in lines[1] and "value : 0.125" in lines[1]
    assert "Takeoff to 10.0 m" in lines[2]


def test_that_messages_sent_through_a_connection_are_logged_too(tmp_path):
    path = tmp_path / "out.tlog"
    conn = mavutil.mavlink_connection("udpout:127.0.0.1:9", source_system=255, source_component=190)
    try:
        with TlogWriter(path) as log:
            log_outgoing(conn, log)
            conn.mav.heartbeat_send(6, 8, 0, 0, 4)
            conn.mav.param_request_read_send(1, 1, b"RCT_ALPHA", -1)
    finally:
        conn.close()
    back = mavutil.mavlink_connection(str(path))
    types = []
    while (msg := back.recv_match()) is not None:
        types.append((msg.get_type(), msg.get_srcSystem()))
    back.close()
    assert types == [("HEARTBEAT", 255), ("PARAM_REQUEST_READ", 255)]


def test_that_a_corrupt_log_is_named_with_its_offset(tmp_path):
    path = tmp_path / "bad.tlog"
    path.write_bytes(struct.pack(">Q", 1) + b"\x00garbage")
    with pytest.raises(ValueError, match="bad.tlog: byte 8"):
        read_tlog(path)

"""The ULog writer against pyulog (an independent reader of PX4's format), and MAVLink FTP's
payload layout."""
from __future__ import annotations

import io

import pytest

from mavreact.protocol import ftp
from mavreact.vehicle.logger.ulog import ULogWriter


def test_that_pyulog_reads_back_formats_rows_info_params_and_text(tmp_path):
    from pyulog import ULog
    path = tmp_path / "t.ulg"
    with open(path, "wb") as f:
        w = ULogWriter(f, 1_000_000)
        w.info("sys_name", "mavreact")
        w.info("answer", 42)
        att = w.add_topic("vehicle_attitude", [("uint64_t", "timestamp", 1), ("float", "q", 4)])
        st = w.add_topic("vehicle_status", [("uint64_t", "timestamp", 1), ("uint8_t", "nav_state", 1),
                                            ("int32_t", "item", 1), ("double", "lat", 1)])
        w.param("RCT_KP", 2.5, False)
        w.param("RCT_SAT", 1, True)
        w.start_data()
        for k in range(10):
            w.write(att, 1_000_000 + k * 20_000, 1.0, 0.0, 0.0, k * 0.01)
        w.write(st, 1_100_000, 3, -1, 47.397742)
        w.text(6, 1_150_000, "mode Mission")
        w.param("RCT_KP", 3.0, False)  # a change during the flight
    u = ULog(str(path))
    assert u.start_timestamp == 1_000_000 and u.msg_info_dict["sys_name"] == "mavreact" and u.msg_info_dict["answer"] == 42
    a = u.get_dataset("vehicle_attitude").data
    assert list(a["timestamp"]) == [1_000_000 + k * 20_000 for k in range(10)]
    assert a["q[3]"][9] == pytest.approx(0.09)
    s = u.get_dataset("vehicle_status").data
    assert s["nav_state"][0] == 3 and s["item"][0] == -1 and s["lat"][0] == 47.397742
    assert u.initial_parameters == {"RCT_KP": 2.5, "RCT_SAT": 1}
    assert [(p[1], p[2]) for p in u.changed_parameters] == [("RCT_KP", 3.0)]
    assert [m.message for m in u.logged_messages] == ["mode Mission"]


def test_that_a_topic_must_start_with_its_timestamp():
    w = ULogWriter(io.BytesIO(), 0)
    with pytest.raises(ValueError):
        w.add_topic("bad", [("float", "x", 1)])


def test_that_an_ftp_payload_packs_and_unpacks_as_mavlink_ftp_lays_it_out():
    payload = ftp.pack(513, 2, ftp.ACK, ftp.READ, 70000, b"abc", burst_complete=1)
    assert len(payload) == 251
    raw = bytes(payload)
    assert raw[0:2] == (513).to_bytes(2, "little") and raw[2] == 2 and raw[3] == ftp.ACK and raw[4] == 3
    assert raw[5] == ftp.READ and raw[6] == 1 and raw[8:12] == (70000).to_bytes(4, "little") and raw[12:15] == b"abc"
    assert ftp.unpack(payload) == (513, 2, ftp.ACK, ftp.READ, 1, 70000, b"abc")

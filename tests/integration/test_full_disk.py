"""A full disk in flight (issue 24, item 1): the vehicle's storage, its on-board ULog and its
``--law-csv`` share a small tmpfs that the flight fills. The controller flies the mission to its
end: the logs stop, each said once ("[logger] ... No space left on device"), what they hold is
whole (the ULog reads with pyulog, every CSV row has all its columns), ``state.json`` keeps
following the flight (the item reached, the mode) after the disk is full (the test fills what
is left at every item, as another program would), and at the end the
controller names the log it could not finish in one line and exits 1 (no traceback)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import pytest
from conftest import allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair, upload_items

from mavreact.mission.items import NAV_TAKEOFF, NAV_WAYPOINT, MissionItem
from mavreact.vehicle.logger.law_log import LAW_HEADER

M = mavutil.mavlink
HOME_E7 = (473977420, 85455940)
DISK = "192k"  # a few seconds of flight logs; the test fills the rest at every item
pytestmark = pytest.mark.integration


@pytest.fixture
def small_disk(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    where = tmp_path / "disk"
    where.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={DISK}", "tmpfs", str(where)], check=True)
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def _fill(disk) -> None:
    """What the disk has left goes into a file of its own (as another program filling it would)."""
    try:
        with open(disk / "filler", "ab", buffering=0) as f:
            while True:
                f.write(bytes(4096))
    except OSError:
        pass


def _stored(storage) -> dict:
    return json.loads((storage / "state.json").read_text())


def test_that_a_disk_filling_in_flight_stops_the_logs_once_and_the_vehicle_flies_and_saves_on(processes, small_disk):
    i = allocate_instance(1)
    storage, logs, law = small_disk / "storage", small_disk / "log", small_disk / "law.csv"
    _, ctl = start_pair(processes, i, controller_args=("--storage", str(storage), "--log-dir", str(logs),
                                                       "--law-csv", str(law)))
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=HOME_E7[0], y=HOME_E7[1], z=5.0)]
        items += [MissionItem(k, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param1=1.0,
                              x=HOME_E7[0] + 300 * k, y=HOME_E7[1] + 400 * (k % 2), z=5.0) for k in range(1, 7)]
        assert upload_items(c, items) == M.MAV_MISSION_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_MISSION_START) == M.MAV_RESULT_ACCEPTED
        said = []
        seen_seq = -1
        deadline = time.monotonic() + 120
        while seen_seq < 6:
            assert time.monotonic() < deadline, f"the mission stalled at item {seen_seq}; said {said}"
            assert ctl.poll() is None, processes.log(ctl)[-3000:]  # the controller flies on
            m = c.pump()
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":  # whole texts: over 50 characters they come in chunks
                if m.chunk_seq == 0:
                    said.append(m.text)
                elif m.id and said:
                    said[-1] += m.text
            if m.get_type() == "MISSION_CURRENT" and m.seq > seen_seq:
                seen_seq = m.seq
                if seen_seq >= 2:
                    _fill(small_disk)  # full, whatever the logs gave back when they stopped
                if seen_seq >= 3:  # the disk is full by now: the item reached is stored all the same
                    end = time.monotonic() + 2.0
                    while _stored(storage)["current_seq"] < seen_seq:
                        assert time.monotonic() < end, (seen_seq, _stored(storage))
                        time.sleep(0.05)
        logger_lines = [t for t in said if t.startswith("[logger]")]
        assert any("No space left on device" in t for t in logger_lines), said
        assert len(logger_lines) == len(set(logger_lines)) <= 2, logger_lines  # each log said once (ULog, law.csv)
        assert not any("flying on without saving" in t for t in said), said  # the storage kept saving

        _fill(small_disk)
        assert c.set_mode("LOITER") == M.MAV_RESULT_ACCEPTED  # a mode change after the disk filled is stored too
        end = time.monotonic() + 2.0
        while _stored(storage)["mode"] != "HOLD":
            assert time.monotonic() < end, _stored(storage)
            time.sleep(0.05)
    finally:
        c.close()
    os.killpg(ctl.pid, signal.SIGTERM)
    assert ctl.wait(20) == 1
    out = processes.log(ctl)
    assert "Traceback" not in out, out[-3000:]
    assert f"--law-csv {law}: No space left on device" in out, out[-2000:]
    rows = law.read_text().splitlines()  # under its own name; empty if the disk was full before its first block
    assert not rows or rows[0] == LAW_HEADER
    assert all(len(r.split(",")) == len(LAW_HEADER.split(",")) for r in rows), "a half row was kept"
    from pyulog import ULog
    ulgs = list(logs.rglob("*.ulg"))
    assert len(ulgs) == 1, ulgs
    if ulgs[0].stat().st_size:
        ULog(str(ulgs[0]))  # whole messages only: it reads


@pytest.fixture
def tiny_disk(tmp_path):
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    where = tmp_path / "tiny"
    where.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=40k", "tmpfs", str(where)], check=True)
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def test_that_sitl_truth_csv_and_compare_out_on_a_full_disk_end_in_one_line_exit_1_with_whole_rows(
        processes, tiny_disk, tmp_path):
    import sys

    from conftest import REPO

    from sitl.truth_log import TRUTH_HEADER
    i = allocate_instance(1)
    truth = tiny_disk / "truth.csv"
    sim, _ = start_pair(processes, i, sitl_args=("--truth-csv", str(truth)))
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        end = time.monotonic() + 60
        while "stopped writing it" not in processes.log(sim):  # 100 rows/s of sim time into 40 kB
            assert time.monotonic() < end and sim.poll() is None, processes.log(sim)[-2000:]
            c.pump()
    finally:
        c.close()
    os.killpg(sim.pid, signal.SIGTERM)
    assert sim.wait(20) == 1
    out = processes.log(sim)
    assert "Traceback" not in out and f"sitl: error: --truth-csv {truth}: No space left on device" in out, out[-2000:]
    rows = truth.read_text().splitlines()
    assert rows[0] == TRUTH_HEADER and len(rows) > 10
    assert all(len(r.split(",")) == len(TRUTH_HEADER.split(",")) for r in rows), "a half row was kept"

    # compare's figures (tens of kB each) into what is left of the disk
    for f in tiny_disk.iterdir():
        f.unlink()
    r = subprocess.run([sys.executable, "-m", "mavreact", "compare", "case2", "--duration", "2",
                        "--out", str(tiny_disk / "cmp")], cwd=REPO, capture_output=True, text=True, timeout=300,
                       env=dict(os.environ, PYTHONPATH=str(REPO)))
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 1 and len(lines) == 1 and "No space left on device" in lines[0], r.stderr[-2000:]
    assert "Traceback" not in r.stderr and str(tiny_disk / "cmp") in lines[0]
    for png in (tiny_disk / "cmp").glob("*.png"):  # what was written is whole
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.read_bytes()[-8:-4] == b"IEND"
    assert not list((tiny_disk / "cmp").glob(".*.tmp"))

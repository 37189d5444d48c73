"""Several vehicles in one simulator process and one controller process (``--and``): each
keeps its own port, sysid, lockstep and state, exactly as when it has processes of its own."""
from __future__ import annotations

import json
import os
import signal
import socket
import time

import pytest
from conftest import allocate_instance
from pymavlink import mavutil
from test_sitl_process import Controller, wait_for_line

pytestmark = pytest.mark.integration


def _group_sitl(processes, first: int, count: int, *extra: str):
    argv = ["sitl"]
    for k in range(count):
        argv += (["--and"] if k else []) + ["--instance", str(first + k), "--speed", "max",
                                           "--initial-position", f"0,{3 * k},0", *extra]
    proc = processes.mavreact(*argv)
    wait_for_line(processes, proc, f"sitl instance {first + count - 1} listening on tcp")
    return proc


def test_that_each_vehicle_of_a_group_has_its_own_port_sysid_spawn_point_and_lockstep(processes):
    i = allocate_instance(2)
    _group_sitl(processes, i, 2)
    a, b = Controller(i), Controller(i + 1)
    sa, sb = a.state()["HIL_STATE_QUATERNION"], b.state()["HIL_STATE_QUATERNION"]
    assert (sa.get_srcSystem(), sb.get_srcSystem()) == (1 + i % 255, 1 + (i + 1) % 255)
    assert sa.lat == sb.lat and sb.lon > sa.lon  # the second spawns 3 m east of the first
    assert sb.lon - sa.lon == pytest.approx(3.0 / (111_320 * 0.6768) * 1e7, rel=0.01)  # cos(47.4°)
    flown = a.fly(100, [0.9] * 4)["HIL_STATE_QUATERNION"]
    assert flown.time_usec == 100 * 4000 and flown.alt > sa.alt  # a climbs
    assert b.nothing_arrives(0.2)  # b has not answered: its time has not moved
    again = b.fly(1, [0.0] * 4)["HIL_STATE_QUATERNION"]
    assert again.time_usec == 4000 and again.alt == sb.alt
    a.close()
    b.close()


def test_that_a_grouped_vehicle_flies_bit_for_bit_as_one_with_its_own_process(processes):
    i = allocate_instance(3)
    processes.mavreact("sitl", "--instance", str(i + 2), "--speed", "max")
    _group_sitl(processes, i, 2)
    time.sleep(0.5)
    alone, grouped = Controller(i + 2), Controller(i)
    u = [0.7, 0.72, 0.7, 0.69]
    s1 = alone.fly(200, u)["HIL_STATE_QUATERNION"].to_dict()
    s2 = grouped.fly(200, u)["HIL_STATE_QUATERNION"].to_dict()
    assert s1 == s2
    alone.close()
    grouped.close()


def test_that_losing_one_controller_leaves_the_others_flying_and_it_can_come_back(processes):
    i = allocate_instance(2)
    proc = _group_sitl(processes, i, 2)
    a, b = Controller(i), Controller(i + 1)
    last = a.fly(20, [0.8] * 4)["HIL_STATE_QUATERNION"]
    a.close()
    wait_for_line(processes, proc, f"sitl {i}: controller lost at t={last.time_usec / 1e6:.3f}s (disconnected)")
    assert b.fly(50, [0.8] * 4)["HIL_STATE_QUATERNION"].time_usec == 50 * 4000
    a2 = Controller(i)
    assert a2.state()["HIL_STATE_QUATERNION"].to_dict() == last.to_dict()  # taken over where it was
    a2.close()
    b.close()


def test_that_sigterm_finishes_every_truth_csv_and_a_duplicate_instance_is_a_one_line_error(processes, tmp_path):
    i = allocate_instance(2)
    argv = ["sitl", "--instance", str(i), "--speed", "max", "--truth-csv", str(tmp_path / "a.csv"),
            "--and", "--instance", str(i + 1), "--speed", "max", "--truth-csv", str(tmp_path / "b.csv")]
    proc = processes.mavreact(*argv)
    wait_for_line(processes, proc, f"sitl instance {i + 1} listening on tcp")
    c = Controller(i + 1)
    c.fly(10, [0.5] * 4)
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=10) == 0
    c.close()
    assert len((tmp_path / "a.csv").read_text().splitlines()) == 2  # header + t = 0 (never answered)
    assert len((tmp_path / "b.csv").read_text().splitlines()) == 1 + 5  # t = 0 .. 0.04 s at 100 Hz
    dup = processes.mavreact("sitl", "--instance", str(i), "--and", "--instance", str(i))
    assert dup.wait(timeout=20) == 2
    assert processes.log(dup).strip().splitlines() == [
        "mavreact sitl: error: two vehicles of one simulator process have the same --instance"]
    bad = processes.mavreact("sitl", "--instance", str(i), "--and", "--instance", str(i + 1), "--speed", "fast")
    assert bad.wait(timeout=20) == 2
    assert processes.log(bad).strip().splitlines() == [  # which vehicle of the process, and what
        f"mavreact sitl: error: vehicle 2 (--instance {i + 1}): --speed: expected a number in [0.01, 1000] or 'max', got 'fast'"]
    ctl = processes.mavreact("controller", "--instance", str(i), "--api", "none", "--and", "--instance", str(i + 1),
                             "--api", "none", "--law-csv", str(tmp_path / "nowhere" / "law.csv"))
    assert ctl.wait(timeout=20) == 2
    out = processes.log(ctl).strip().splitlines()
    assert len(out) == 1 and out[0].startswith(f"mavreact controller: error: vehicle 2 (--instance {i + 1}): --law-csv")


def test_that_one_controller_process_flies_two_vehicles_each_on_its_own_links(processes, tmp_path):
    i = allocate_instance(2)
    _group_sitl(processes, i, 2)
    gcs = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
    for s in gcs:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in gcs]
    for s in gcs:
        s.close()
    argv = ["controller"]
    for k in range(2):
        argv += (["--and"] if k else []) + [
            "--instance", str(i + k), "--gcs", f"127.0.0.1:{18570 + i + k},127.0.0.1:{ports[k]}", "--api", "none",
            "--fly-setpoint", f"2,{3 * k + 1},-4", "--exit-after", str(16 + 2 * k), "--timing", str(tmp_path / f"t{k}.json")]
    seen = {}
    links = [mavutil.mavlink_connection(f"udpin:127.0.0.1:{p}", source_system=255) for p in ports]
    ctl = processes.mavreact(*argv)
    try:
        deadline = time.monotonic() + 20
        while len(seen) < 2 and time.monotonic() < deadline:
            for k, link in enumerate(links):
                hb = link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
                if hb is not None:
                    seen[k] = hb.get_srcSystem()
        assert seen == {0: 1 + i % 255, 1: 1 + (i + 1) % 255}  # each vehicle on its own GCS link
        assert ctl.wait(timeout=60) == 0  # both reached --exit-after (16 s and 18 s of sim time)
    finally:
        for link in links:
            link.close()
    for k in range(2):
        t = json.loads((tmp_path / f"t{k}.json").read_text())
        assert t["sim_time_s"] == pytest.approx(16 + 2 * k, abs=0.01)
        n, e, d = t["final_pos_ned_m"]
        assert abs(n - 2) < 0.2 and abs(e - (3 * k + 1)) < 0.2 and abs(d + 4) < 0.2  # at its own set-point
    out = processes.log(ctl)
    assert f"controller instance {i} stopped" in out and f"controller instance {i + 1} stopped" in out

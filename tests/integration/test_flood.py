"""A flood at both ground ports while a mission flies at real time (real processes, loopback).

The flooder process sends mixed garbage and 64 kB datagrams from 64 source ports; the real
ground station (this test) keeps sending its heartbeats. The data-link failsafe must not fire
(COM_DL_LOSS_T is 2 s, so two missed seconds of heartbeats would), the simulation keeps up with
the wall clock, the flood is counted (RX_DROP, RX_BAD keep counting), and a sender of garbage
never joins the telemetry list. ``mavreact bench flood`` is the full-rate measurement.
"""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest
from conftest import REPO, free_udp_port
from pymavlink import mavutil
from vehicle_helpers import Client, upload_items

from mavreact.mission.items import NAV_TAKEOFF, NAV_WAYPOINT, MissionItem

M = mavutil.mavlink
HOME_E7 = (473977420, 85455940)
FLOOD_S = 8.0
pytestmark = pytest.mark.integration


def _named(c, name):
    return c.wait_type("NAMED_VALUE_INT", 5, lambda m: m.name == name).value


def test_that_a_flood_neither_stalls_the_loop_nor_fires_the_data_link_failsafe(processes, instance):
    i = instance
    processes.mavreact("sitl", "--instance", str(i), "--speed", "1")
    processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}",
                       "--api", f"127.0.0.1:{14580 + i},127.0.0.1:{free_udp_port()}")
    c = Client(i)
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind(("127.0.0.1", 0))
    stranger.setblocking(False)
    flooder = None
    try:
        c.wait_type("HEARTBEAT", 30, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        c.set_param("COM_DL_LOSS_T", 2.0)
        items = [MissionItem(0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=HOME_E7[0], y=HOME_E7[1], z=3.0),
                 MissionItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param1=60.0,
                             x=HOME_E7[0] + 300, y=HOME_E7[1], z=3.0)]
        assert upload_items(c, items) == M.MAV_MISSION_ACCEPTED
        assert c.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert c.command(M.MAV_CMD_MISSION_START) == M.MAV_RESULT_ACCEPTED
        c.wait_type("HEARTBEAT", 10, lambda m: mavutil.mode_string_v10(m) == "MISSION")
        dropped0, bad0 = _named(c, "RX_DROP"), _named(c, "RX_BAD")
        flooder = subprocess.Popen([sys.executable, "-m", "mavreact.bench.flooder", "--port", str(18570 + i),
                                    "--port", str(14580 + i), "--rate", "5000", "--big-rate", "100",
                                    "--seconds", str(FLOOD_S)], stdout=subprocess.PIPE, cwd=REPO)
        start = len(c.log)
        t0 = time.monotonic()
        sim0 = c.wait_type("ATTITUDE", 5).time_boot_ms
        while time.monotonic() - t0 < FLOOD_S - 1:
            stranger.sendto(b"\xfd\x09garbage from a stranger", ("127.0.0.1", 18570 + i))
            c.pump(0.05)
        sim1, t1 = c.wait_type("ATTITUDE", 5).time_boot_ms, time.monotonic()
        report = json.loads(flooder.communicate(timeout=30)[0])
        lost = [m.text for m in c.log[start:] if m.get_type() == "STATUSTEXT" and "data link" in m.text]
        assert not lost, lost
        beats = [m for m in c.log[start:] if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
        assert beats and mavutil.mode_string_v10(beats[-1]) == "MISSION"
        ratio = (sim1 - sim0) / 1000.0 / (t1 - t0)
        print(f"flood: {report['achieved_small_per_s_per_port']}/s + {report['achieved_big_per_s_per_port']}/s "
              f"of 64 kB per port; sim/wall {ratio:.3f}")
        # generous (a shared 2-core machine runs at 0.9x unflooded when busy): the flood without its
        # budget stalled the loop at 0.036x-0.0x; the bench states the real figure
        assert ratio > 0.3, ratio
        assert _named(c, "RX_DROP") > dropped0 + report["big_sent"] // 2  # oversize ones at least
        assert _named(c, "RX_BAD") > bad0
        assert c.command(31999) == M.MAV_RESULT_UNSUPPORTED  # still answering
        try:
            got = stranger.recv(4096)
        except BlockingIOError:
            got = None
        assert got is None, "a sender of garbage got telemetry"
    finally:
        if flooder is not None and flooder.poll() is None:
            flooder.kill()
            flooder.wait()
        stranger.close()
        c.close()

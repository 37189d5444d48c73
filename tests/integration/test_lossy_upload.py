"""Mission uploads through a lossy link (a seeded proxy on loopback: drop, duplicate, reorder):
at 20 % drop each way with 10 % duplication the upload completes, every time; at 30 % it
completes or fails cleanly with the old mission kept. Both ends retry while progress is made
(an upload is given up only after 5 s without a new item), not after a fixed count per item.
60 items here, to keep the wall time small; docs/robustness.md states the times."""
from __future__ import annotations

import time

import pytest
from lossy_proxy import LossyProxy
from pymavlink import mavutil
from vehicle_helpers import Client, download_items, start_pair, upload_items

from mavreact.ground import mission_client
from mavreact.mission.items import NAV_WAYPOINT, MissionItem

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def _items(n: int, z: float = 10.0) -> list:
    return [MissionItem(k, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=473977420 + 10 * k, y=85455940, z=z)
            for k in range(n)]


def _upload_through(i: int, drop: float, seed: int, items) -> tuple:
    proxy = LossyProxy(18570 + i, drop=drop, duplicate=0.1, reorder=0.05, seed=seed)
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{proxy.port}", source_system=240, source_component=190)
    try:
        conn.target_system, conn.target_component = 1 + i % 255, 1
        end = time.monotonic() + 20
        while time.monotonic() < end:  # through the loss, the vehicle hears us and we hear it
            conn.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            if conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.3) is not None:
                break
        t0 = time.monotonic()
        out = mission_client.upload(conn, items)
        return out, time.monotonic() - t0, dict(proxy.counts)
    finally:
        conn.close()
        proxy.close()


def test_that_uploads_complete_at_20_percent_loss_and_fail_cleanly_at_30(processes, instance):
    i = instance
    start_pair(processes, i)
    c = Client(i)
    try:
        c.wait_type("HEARTBEAT", 20, lambda m: m.system_status == M.MAV_STATE_STANDBY)
        old = _items(3, z=7.0)
        assert upload_items(c, old) == M.MAV_MISSION_ACCEPTED
        items = _items(60)
        for seed in (1, 2, 3):
            out, took, counts = _upload_through(i, 0.2, seed, items)
            print(f"20 % drop, seed {seed}: {out.result.name} in {took:.1f} s, {counts}")
            assert out.ok, out.message
            assert [m.z for m in download_items(c)] == [10.0] * 60
            assert upload_items(c, old) == M.MAV_MISSION_ACCEPTED
        out, took, counts = _upload_through(i, 0.3, 4, items)
        print(f"30 % drop: {out.result.name} in {took:.1f} s, {counts}")
        got = [m.z for m in download_items(c)]
        assert got == ([10.0] * 60 if out.ok else [7.0] * 3)  # complete, or the old mission kept
    finally:
        c.close()

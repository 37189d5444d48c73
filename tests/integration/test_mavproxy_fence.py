"""MAVProxy's fence module against the real controller: no spurious "fence breach" at
connection (SYS_STATUS carries a healthy geofence bit), ``fence load`` of an ArduPilot-format
fence file goes up as MAV_MISSION_TYPE_FENCE and is what the vehicle stores, MAVProxy then
reports the fence present and enabled, and ``fence list`` downloads it back."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import free_udp_port
from vehicle_helpers import Client, start_pair

from mavreact.ground import mission_client
from mavreact.mission.files.area_files import read_area_file

pytestmark = [pytest.mark.integration, pytest.mark.slow]
MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).with_name("mavproxy.py"))
FENCE = """47.397742 8.545594
47.3972 8.5450
47.3972 8.5462
47.3983 8.5462
47.3983 8.5450
47.3972 8.5450
"""


def _wait(processes, proc, pattern: str, timeout: float = 30.0) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = processes.log(proc)
        if re.search(pattern, text):
            return text
        time.sleep(0.05)
    raise AssertionError(f"{pattern!r} not in MAVProxy's output:\n{processes.log(proc)[-3000:]}")


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed")
def test_that_mavproxy_loads_and_lists_a_fence_without_a_spurious_breach(processes, instance, tmp_path):
    peer = free_udp_port()
    start_pair(processes, instance, gcs_peer=peer)
    observer = Client(instance)
    mp = processes.start(MAVPROXY, f"--master=udpin:127.0.0.1:{peer}", "--no-state", "--default-modules=fence",
                         name="mavproxy", stdin=subprocess.PIPE, cwd=tmp_path)
    try:
        observer.connect()
        _wait(processes, mp, rf"online system {observer.sysid}")
        observer.wait_type("SYS_STATUS", 10)
        time.sleep(2.0)  # a few SYS_STATUS at 1 Hz reach MAVProxy
        assert "fence breach" not in processes.log(mp)
        path = tmp_path / "fence.txt"
        path.write_text(FENCE)
        mp.stdin.write(f"fence load {path}\n".encode())
        mp.stdin.flush()
        _wait(processes, mp, r"MISSION_ACK: TYPE_FENCE: ACCEPTED")
        _wait(processes, mp, r"fence enabled")
        observer.drain()
        down = mission_client.download(observer.conn, mission_type=1)
        assert down.ok and [(it.command, it.x, it.y) for it in down.items] == [
            (it.command, it.x, it.y) for it in read_area_file(FENCE, "fence.txt")[1]]
        mp.stdin.write(b"fence list\n")
        mp.stdin.flush()
        text = _wait(processes, mp, r"(5001 .*\n.*){4}")
        assert text.count("5000 ") >= 1 and "fence breach" not in text
    finally:
        observer.close()
        try:
            mp.stdin.write(b"set requireexit True\nexit\n")
            mp.stdin.flush()
        except OSError:
            pass

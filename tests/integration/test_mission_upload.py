"""The mission protocol against the real vehicle (sitl + controller at --speed max) on loopback:
round trips of every sample through the project's client, the CLI and MAVProxy; a lossy
link; a client that dies halfway. The stored mission is checked by downloading it."""
from __future__ import annotations

import random
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest
from conftest import REPO, Processes, allocate_instance

from mavreact.bench.mission import MavproxySession, mavproxy_executable, mavproxy_load_and_list
from mavreact.ground import command_client, mission_client
from mavreact.ground.connection import connect
from mavreact.mission import items as mi
from mavreact.mission.files import load_mission, read_mission_file, same_items, samples
from mavreact.mission.items import MissionItem

pytestmark = pytest.mark.integration
SAMPLES = sorted(samples.SAMPLES)


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    """One vehicle for the module: (instance, url). Each test uploads what it needs."""
    procs = Processes(tmp_path_factory.mktemp("vehicle"))
    i = allocate_instance(1)
    procs.mavreact("sitl", "--instance", str(i), "--speed", "max")
    procs.mavreact("controller", "--instance", str(i), "--api", "none", "--gcs", f"127.0.0.1:{18570 + i}")
    url = f"udpout:127.0.0.1:{18570 + i}"
    try:
        connect(url, timeout_s=30).close()
        yield i, url
    finally:
        procs.stop_all()


@pytest.fixture
def link(vehicle):
    conn = connect(vehicle[1], timeout_s=10)
    yield conn
    conn.close()


def _stored(conn) -> list[MissionItem]:
    out = mission_client.download(conn)
    assert out.ok, out.message()
    return out.items


@pytest.mark.parametrize("name", SAMPLES)
def test_that_every_sample_comes_back_exactly_through_the_client(link, name):
    items = load_mission(REPO / "mission_files" / name)
    up = mission_client.upload(link, items)
    assert up.ok, up.message()
    assert same_items(_stored(link), items)


def test_that_the_cli_uploads_and_downloads_a_file_byte_for_byte(vehicle, tmp_path):
    _, url = vehicle
    cli = [sys.executable, "-m", "mavreact"]
    src = REPO / "mission_files" / "demo.waypoints"
    up = subprocess.run(cli + ["mission", "upload", str(src), "--connect", url], capture_output=True, text=True,
                        timeout=60, cwd=REPO)
    assert up.returncode == 0, up.stderr
    out = tmp_path / "back.waypoints"
    down = subprocess.run(cli + ["mission", "download", str(out), "--connect", url], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert down.returncode == 0, down.stderr
    assert out.read_text() == src.read_text()  # same items and the vehicle's home as line 0


def test_that_a_broken_file_uploads_nothing_and_exits_2(vehicle, link, tmp_path):
    assert mission_client.upload(link, samples.square()).ok
    bad = tmp_path / "bad.waypoints"
    text = (REPO / "mission_files" / "demo.waypoints").read_text().replace("47.3979219", "north", 1)
    bad.write_text(text)
    r = subprocess.run([sys.executable, "-m", "mavreact", "mission", "upload", str(bad), "--connect", vehicle[1]],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    assert r.returncode == 2 and "line 4 column 9 (latitude): 'north' is not a number" in r.stderr
    assert "Traceback" not in r.stderr
    assert same_items(_stored(link), samples.square())


def test_that_rejections_come_back_as_results_in_words(link):
    too_far = [MissionItem(0, mi.FRAME_GLOBAL_RELATIVE_ALT, 31000)]  # an unknown command
    out = mission_client.upload(link, too_far)
    assert not out.ok and out.result == mission_client.MissionResult.UNSUPPORTED
    assert "does not support a command" in out.message()


def test_that_clear_and_set_current_work_and_a_bad_item_number_is_refused(link):
    assert mission_client.upload(link, samples.demo()).ok
    assert command_client.set_mission_current(link, 3).ok
    bad = command_client.set_mission_current(link, 99)
    assert not bad.ok and bad.result != command_client.CommandResult.TIMEOUT
    assert mission_client.clear(link).ok
    assert _stored(link) == []


def test_that_flight_commands_report_the_vehicles_answer(vehicle, link):
    assert mission_client.upload(link, samples.paper_case1()).ok
    assert command_client.set_mode(link, "hold").ok
    armed = command_client.arm(link)
    assert armed.ok, armed.message()
    assert command_client.disarm(link).ok
    r = subprocess.run([sys.executable, "-m", "mavreact", "mode", "mission", "--connect", vehicle[1]],
                       capture_output=True, text=True, timeout=60, cwd=REPO)
    assert r.returncode == 0 and "DO_SET_MODE: ACCEPTED" in r.stdout, r.stderr


class LossyProxy:
    """UDP proxy on loopback dropping each datagram, both ways, with probability ``drop`` (seeded)."""

    def __init__(self, vehicle_port: int, drop: float, seed: int) -> None:
        self.rng = random.Random(seed)
        self.drop = drop
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.client = None
        self.dropped = self.passed = 0
        self.running = True
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    @property
    def port(self) -> int:
        return self.front.getsockname()[1]

    def _run(self) -> None:
        import select
        while self.running:
            ready, _, _ = select.select([self.front, self.back], [], [], 0.05)
            for s in ready:
                data, addr = s.recvfrom(65535)
                if s is self.front:
                    self.client = addr
                if self.rng.random() < self.drop:
                    self.dropped += 1
                    continue
                self.passed += 1
                if s is self.front:
                    self.back.sendto(data, self.vehicle)
                elif self.client is not None:
                    self.front.sendto(data, self.client)

    def close(self) -> None:
        self.running = False
        self.thread.join(2)
        self.front.close()
        self.back.close()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 3])
def test_that_a_20_percent_lossy_link_completes_or_leaves_the_old_mission(vehicle, link, seed):
    old, new = samples.square(), samples.demo()
    assert mission_client.upload(link, old).ok
    proxy = LossyProxy(18570 + vehicle[0], 0.2, seed)
    try:
        lossy = connect(f"udpout:127.0.0.1:{proxy.port}", timeout_s=10)
        try:
            out = mission_client.upload(lossy, new)
        finally:
            lossy.close()
    finally:
        proxy.close()
    assert proxy.dropped > 0
    if not out.ok:
        time.sleep(1.6)  # let a vehicle-side transfer time out if it was cut off
    stored = _stored(link)
    if out.ok:
        assert same_items(stored, new)
    else:
        assert same_items(stored, old) or same_items(stored, new), "a half mission was stored"


CHILD = """
import os, signal, sys
from mavreact.ground import mission_client
from mavreact.ground.connection import connect
from mavreact.mission.files import load_mission
items = load_mission(sys.argv[2])
conn = connect(sys.argv[1], timeout_s=10)
def die(done, total):
    if done >= total // 2:
        os.kill(os.getpid(), signal.SIGKILL)
mission_client.upload(conn, items, progress=die)
"""


def test_that_a_client_killed_halfway_leaves_the_old_mission_intact(vehicle, link):
    old = samples.square()
    assert mission_client.upload(link, old).ok
    child = subprocess.run([sys.executable, "-c", CHILD, vehicle[1], str(REPO / "mission_files" / "stress_1000.waypoints")],
                           timeout=60, cwd=REPO)
    assert child.returncode == -signal.SIGKILL
    time.sleep(1.6)  # the vehicle's transfer timeout: 5 re-requests of 250 ms
    assert same_items(_stored(link), old)


@pytest.mark.slow
@pytest.mark.skipif(mavproxy_executable() is None, reason="MAVProxy is not installed")
def test_that_mavproxy_wp_load_and_wp_list_round_trip_every_sample(vehicle, link, tmp_path):
    """MAVProxy sends every line of a .waypoints file, home (line 0) included, as ArduPilot
    expects; so the vehicle holds home + the items, numbered as in the file."""
    session = MavproxySession(vehicle[1], tmp_path)
    try:
        assert session.wait_for(r"Detected vehicle", 30), session.lines[-5:]
        for name in SAMPLES:
            if not name.endswith(".waypoints") or name.startswith("stress"):
                continue  # the 1,000 items go through MAVProxy in `mavreact bench mission`
            path = REPO / "mission_files" / name
            mf = read_mission_file(path)
            mp = mavproxy_load_and_list(vehicle[1], path, tmp_path, session=session)
            assert mp["ack"] == "ACCEPTED" and mp["count"] == len(mf.items) + 1
            home = MissionItem(0, mi.FRAME_GLOBAL, mi.NAV_WAYPOINT, current=1, x=round(mf.home.lat_deg * 1e7),
                               y=round(mf.home.lon_deg * 1e7), z=mf.home.alt_m)
            expected = [home] + [it.replace(seq=it.seq + 1, param1=it.param1 + (it.command == mi.DO_JUMP))
                                 for it in mf.items]
            assert same_items(_stored(link), expected), name  # exactly what the file says
            for row, it in zip(mp["rows"], expected):  # and MAVProxy's own download agrees
                command, frame, x, y, z = row
                assert (command, frame) == (it.command, it.frame)
                if it.is_global:
                    assert (round(x * 1e7), round(y * 1e7)) == (it.x, it.y)
                assert abs(z - it.z) < 1e-5
    finally:
        session.close()

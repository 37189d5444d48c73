"""The simulator process (`mavreact sitl`) driven over TCP by a minimal pymavlink controller."""
from __future__ import annotations

import math
import os
import random
import signal
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl.airframe import load_airframe
from sitl.truth_log import TRUTH_HEADER

pytestmark = pytest.mark.integration

AF = load_airframe()
G = AF.gravity_m_s2
HOVER_U = AF.hover_rotor_speed_rad_s / AF.rotor_speed_max_rad_s  # sqrt(mg / 4 c_T) / sigma_max
PERIOD_US = 4000
HOME_ALT_MM = 488_000


def wait_for_line(processes, proc, text: str, timeout_s: float = 15.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        log = processes.log(proc)
        if text in log:
            return log
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    raise AssertionError(f"{text!r} not seen; log:\n{processes.log(proc)}")


def start_sitl(processes, instance: int, *extra: str):
    proc = processes.mavreact("sitl", "--instance", str(instance), *extra)
    line = wait_for_line(processes, proc, "listening on tcp")
    assert f"sitl instance {instance} listening on tcp 127.0.0.1:{4560 + instance} (airframe paper_quad, " \
           "250 Hz exchange, 1000 Hz physics, speed " in line
    return proc


class Controller:
    """The smallest lockstep controller: read a state, answer it with four motor commands."""

    def __init__(self, instance: int, timeout_s: float = 5.0) -> None:
        self.sock = socket.create_connection(("127.0.0.1", 4560 + instance), timeout=timeout_s)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        self.tx = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.pending: list = []
        self.last: dict | None = None  # the latest state received, not yet answered by fly()

    def state(self, timeout_s: float = 5.0) -> dict:
        """Messages of the next state, by type, up to its HIL_STATE_QUATERNION (sent last)."""
        self.sock.settimeout(timeout_s)
        got: dict = {}
        while True:
            while self.pending:
                m = self.pending.pop(0)
                if m.get_type() == "BAD_DATA":
                    continue
                got[m.get_type()] = m
                if m.get_type() == "HIL_STATE_QUATERNION":
                    self.last = got
                    return got
            data = self.sock.recv(65536)
            if not data:
                raise ConnectionError("sitl closed the connection")
            self.pending.extend(self.rx.parse_buffer(data) or [])

    def answer(self, time_usec: int, u) -> None:
        self.sock.sendall(self.tx.hil_actuator_controls_encode(time_usec, list(u) + [0.0] * 12, 128, 1).pack(self.tx))

    def fly(self, n: int, u) -> dict:
        """Answer ``n`` states with ``u``, starting from the latest; returns the state after them."""
        s = self.last or self.state()
        for _ in range(n):
            self.answer(s["HIL_STATE_QUATERNION"].time_usec, u)
            s = self.state()
        return s

    def nothing_arrives(self, wait_s: float) -> bool:
        self.sock.settimeout(wait_s)
        try:
            data = self.sock.recv(65536)
        except TimeoutError:
            return True
        self.pending.extend(self.rx.parse_buffer(data) or [])
        return False

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def sitl_max(processes, instance):
    proc = start_sitl(processes, instance, "--speed", "max")
    yield instance, proc


def test_that_the_first_state_is_at_time_zero_and_the_sensors_agree_with_a_vehicle_at_rest(sitl_max):
    instance, _ = sitl_max
    c = Controller(instance)
    s = c.state()
    imu, hsq, gps = s["HIL_SENSOR"], s["HIL_STATE_QUATERNION"], s["HIL_GPS"]
    assert imu.time_usec == hsq.time_usec == gps.time_usec == 0
    assert (imu.xacc, imu.yacc, imu.zacc) == pytest.approx((0.0, 0.0, -G), abs=1e-5)
    assert (imu.xgyro, imu.ygyro, imu.zgyro) == (0.0, 0.0, 0.0)
    assert imu.pressure_alt == pytest.approx(488.0, abs=0.01)
    assert imu.fields_updated & 0x1FF == 0x1FF  # accel, gyro, mag updated
    assert hsq.attitude_quaternion == [1.0, 0.0, 0.0, 0.0]
    assert (hsq.lat, hsq.lon, hsq.alt) == (473977420, 85455940, HOME_ALT_MM) == (gps.lat, gps.lon, gps.alt)
    assert gps.fix_type == 3 and gps.satellites_visible == 10
    assert (hsq.get_srcSystem(), hsq.get_srcComponent()) == (1 + instance % 255, 51)
    c.close()


def test_that_time_advances_exactly_one_step_per_answer_and_never_without(sitl_max):
    instance, _ = sitl_max
    c = Controller(instance)
    t = c.state()["HIL_STATE_QUATERNION"].time_usec
    c.sock.sendall(c.tx.heartbeat_encode(6, 8, 0, 0, 4).pack(c.tx))  # other messages are ignored
    c.answer(t + PERIOD_US, [1.0] * 4)  # answers a state that was never sent
    assert c.nothing_arrives(0.3)
    for _ in range(50):
        c.answer(t, [0.3] * 4)
        s = c.state()
        assert s["HIL_STATE_QUATERNION"].time_usec == t + PERIOD_US
        assert s["HIL_SENSOR"].time_usec == t + PERIOD_US
        t += PERIOD_US
        c.answer(t - PERIOD_US, [1.0] * 4)  # stale: ignored
    assert c.nothing_arrives(0.2)
    c.close()


def test_that_the_hover_command_holds_vertical_speed_at_the_predicted_spin_up_sink(processes, instance):
    """From rest in the air with stopped rotors, u = hover fraction: the rotors spin up as
    s_h (1 - e^{-t/tau}), the thrust deficit g (1 - (1 - e^{-t/tau})^2) integrates to a sink of
    1.5 g tau, and then thrust = weight holds the vertical speed (and the attitude) constant."""
    start_sitl(processes, instance, "--speed", "max", "--initial-position", "0,0,-20")
    c = Controller(instance)
    s1 = c.fly(250, [HOVER_U] * 4)  # 1 s: 33 time constants
    s2 = c.fly(250, [HOVER_U] * 4)
    h1, h2 = s1["HIL_STATE_QUATERNION"], s2["HIL_STATE_QUATERNION"]
    sink_m_s = 1.5 * G * AF.motor_time_constant_s
    assert h1.vz == h2.vz == round(sink_m_s * 100)
    assert (h1.alt - h2.alt) / 1000.0 == pytest.approx(sink_m_s, abs=0.005)  # m lost in the second second
    assert s2["HIL_SENSOR"].zacc == pytest.approx(-G, abs=1e-3)
    assert h2.attitude_quaternion == [1.0, 0.0, 0.0, 0.0] and (h2.lat, h2.lon) == (473977420, 85455940)
    c.close()


def test_that_full_throttle_climbs_as_the_motor_lag_and_thrust_limit_predict(sitl_max):
    instance, _ = sitl_max
    c = Controller(instance)
    s = c.fly(250, [1.0] * 4)
    # independent prediction: fine Euler integration of T_max (1 - e^{-t/tau})^2 / m - g, on the ground until it lifts
    tmax, tau, m = AF.max_thrust_n, AF.motor_time_constant_s, AF.mass_kg
    _h, up, vz_up, dt = 0.0, 0.0, 0.0, 1e-5
    for k in range(int(1.0 / dt)):
        a = tmax * (1.0 - math.exp(-(k + 0.5) * dt / tau)) ** 2 / m - G
        if up <= 0.0 and a < 0.0:
            continue
        vz_up += a * dt
        up += vz_up * dt
    hsq = s["HIL_STATE_QUATERNION"]
    assert (hsq.alt - HOME_ALT_MM) / 1000.0 == pytest.approx(up, abs=0.01)
    assert -hsq.vz / 100.0 == pytest.approx(vz_up, abs=0.01)
    assert s["HIL_SENSOR"].pressure_alt == pytest.approx(488.0 + up, abs=0.01)
    c.close()


def test_that_a_new_controller_takes_over_where_the_vehicle_is(processes, sitl_max):
    instance, proc = sitl_max
    c = Controller(instance)
    last = c.fly(100, [0.9] * 4)["HIL_STATE_QUATERNION"]
    c.close()  # disconnect without answering
    wait_for_line(processes, proc, f"sitl: controller lost at t={last.time_usec / 1e6:.3f}s")
    c2 = Controller(instance)
    again = c2.state()["HIL_STATE_QUATERNION"]
    assert again.to_dict() == last.to_dict()  # same time, same position, same everything
    # a controller that stops answering is dropped after 1 s and the next one continues too
    t0 = time.monotonic()
    c3 = Controller(instance)  # waits in the backlog behind c2
    s3 = c3.state(timeout_s=5.0)["HIL_STATE_QUATERNION"]
    assert time.monotonic() - t0 == pytest.approx(1.0, abs=0.5)
    assert s3.time_usec == last.time_usec and s3.alt == last.alt
    c3.answer(s3.time_usec, [0.9] * 4)
    assert c3.state()["HIL_STATE_QUATERNION"].time_usec == last.time_usec + PERIOD_US
    assert "no controls for 1 s" in processes.log(proc)
    c2.close()
    c3.close()


def test_that_garbage_bytes_never_kill_it(processes, sitl_max):
    instance, proc = sitl_max
    rng = random.Random(42)
    junk = Controller(instance)
    junk.state()
    junk.sock.sendall(bytes(rng.randrange(256) for _ in range(20000)))
    junk.sock.sendall(b"\xfd\xff" + bytes(100))  # a truncated frame claiming 255 bytes
    junk.close()
    wait_for_line(processes, proc, "controller lost")
    c = Controller(instance)
    s = c.state()
    t = s["HIL_STATE_QUATERNION"].time_usec
    for _ in range(20):
        c.sock.sendall(bytes(rng.randrange(256) for _ in range(300)))
        c.answer(t, [0.5] * 4)
        t = c.state()["HIL_STATE_QUATERNION"].time_usec
    assert t == s["HIL_STATE_QUATERNION"].time_usec + 20 * PERIOD_US
    assert proc.poll() is None
    c.close()


def test_that_speed_1_paces_sim_time_to_wall_time(processes, instance):
    start_sitl(processes, instance, "--speed", "1")
    c = Controller(instance)
    s = c.state()
    t_first, wall0 = s["HIL_STATE_QUATERNION"].time_usec, time.monotonic()
    while time.monotonic() - wall0 < 1.0:
        c.answer(s["HIL_STATE_QUATERNION"].time_usec, [0.0] * 4)
        s = c.state()
    sim_s = (s["HIL_STATE_QUATERNION"].time_usec - t_first) / 1e6
    assert sim_s == pytest.approx(time.monotonic() - wall0, rel=0.2)
    c.close()


def test_that_sigterm_exits_0_and_leaves_the_truth_csv(processes, instance, tmp_path):
    path = tmp_path / "truth.csv"
    proc = start_sitl(processes, instance, "--speed", "max", "--truth-csv", str(path))
    c = Controller(instance)
    c.fly(50, [0.9] * 4)  # 0.2 s of sim time
    assert (tmp_path / "truth.csv.part").exists() and not path.exists()
    os.killpg(proc.pid, signal.SIGTERM)
    assert proc.wait(timeout=10) == 0
    c.close()
    lines = path.read_text().splitlines()
    assert lines[0] == TRUTH_HEADER
    assert len(lines) == 1 + 21  # t = 0.00 .. 0.20 s at 100 Hz
    assert [float(r.split(",")[0]) for r in lines[1:]] == pytest.approx([k / 100 for k in range(21)])
    assert not (tmp_path / "truth.csv.part").exists()


def test_that_a_taken_port_and_bad_arguments_are_one_line_errors(processes, sitl_max):
    instance, _ = sitl_max
    second = processes.mavreact("sitl", "--instance", str(instance))
    assert second.wait(timeout=20) == 2
    out = processes.log(second).strip().splitlines()
    assert out == [f"mavreact sitl: error: tcp 127.0.0.1:{4560 + instance} is already in use "
                   "(is another sitl instance running?)"]
    bad = processes.mavreact("sitl", "--instance", str(instance), "--initial-attitude", "0,0,0,0")
    assert bad.wait(timeout=20) == 2
    assert len(processes.log(bad).strip().splitlines()) == 1 and "--initial-attitude" in processes.log(bad)

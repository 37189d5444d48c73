"""sitl.exchange: lockstep clock, frames of a state, truth log; no sockets involved."""
from __future__ import annotations

import copy
import csv
import math
import random

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl.air import Weather
from sitl.exchange import Exchange, SitlConfig, sanitize_controls
from sitl.geodesy import Home, ned_to_geodetic
from sitl.model import rotor_wrench
from sitl.motor_faults import MAV_CMD_INJECT_FAILURE
from sitl.simulator import Simulator
from sitl.truth_log import TRUTH_HEADER, TruthLog
from sitl.wire import CommandLong, Controls

HOVER_U = math.sqrt(4.34 * 9.81 / (4 * 3.3e-5)) / 800.0


def parse(frames: bytes) -> list:
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    return mav.parse_buffer(frames) or []


def controls(t_us, u):
    return Controls(t_us, tuple(u) + (0.0,) * (16 - len(u)), 128, 1)


def test_that_sim_time_starts_at_zero_and_advances_one_period_per_answer_only():
    ex = Exchange(SitlConfig())
    assert ex.time_usec == 0 and {m.time_usec for m in parse(ex.frames)} == {0}
    assert not ex.answer(controls(4000, [1.0] * 4))  # not the state's time: ignored
    assert ex.time_usec == 0
    assert ex.answer(controls(0, [0.2] * 4))
    assert ex.time_usec == 4000
    assert not ex.answer(controls(0, [1.0] * 4))  # stale
    assert ex.time_usec == 4000
    assert [m.get_type() for m in parse(ex.frames)] == ["HIL_SENSOR", "HIL_STATE_QUATERNION"]


def test_that_the_state_frames_carry_the_state_in_mavlink_units():
    cfg = SitlConfig(initial_pos_ned_m=(3.0, -4.0, -10.0), initial_q_nb=(0.0, 0.0, 0.0, 2.0))  # yaw 180, normalised
    ex = Exchange(cfg)
    gps, hsq = [m for m in parse(ex.frames) if m.get_type() in ("HIL_GPS", "HIL_STATE_QUATERNION")]
    lat, lon, alt = ned_to_geodetic(3.0, -4.0, -10.0, cfg.home)
    assert hsq.attitude_quaternion == pytest.approx([0.0, 0.0, 0.0, 1.0])
    assert (hsq.lat, hsq.lon, hsq.alt) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
    assert (gps.lat, gps.lon, gps.alt, gps.fix_type, gps.satellites_visible) == (hsq.lat, hsq.lon, hsq.alt, 3, 10)
    assert hsq.zacc == 0  # in the air with idle rotors: free fall, the accelerometer reads 0
    assert ex.frames.endswith(hsq.get_msgbuf())  # the ground truth is the last frame of a state


def test_that_gps_comes_at_10_hz_and_everything_else_every_exchange():
    ex = Exchange(SitlConfig())
    counts = {}
    for _ in range(250):  # one sim second at 250 Hz
        for m in parse(ex.frames):
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        ex.answer(controls(ex.time_usec, [0.0] * 4))
    assert counts == {"HIL_SENSOR": 250, "HIL_STATE_QUATERNION": 250, "HIL_GPS": 10}


@pytest.mark.parametrize("offset_us, sensors", [(8000, "ideal"), (108000, "ideal"), (8000, "realistic")])
def test_that_a_gps_offset_moves_the_fixes_within_each_period_and_wraps(offset_us, sensors):
    ex = Exchange(SitlConfig(gps_offset_us=offset_us, sensors=sensors))
    fixes = []
    for _ in range(250):  # one sim second at 250 Hz
        fixes += [m.time_usec for m in parse(ex.frames) if m.get_type() == "HIL_GPS"]
        ex.answer(controls(ex.time_usec, [0.0] * 4))
    period_us = ex.gps_period_us
    assert fixes == [(offset_us % period_us) + k * period_us for k in range(len(fixes))]
    assert len(fixes) == 1_000_000 // period_us


def test_that_the_exchange_steps_exactly_like_the_in_process_motors_simulator():
    ex = Exchange(SitlConfig())
    sim = Simulator(actuators="motors")
    for k in range(500):
        u = (0.9, 0.85, 0.9, 0.86) if k < 300 else (HOVER_U,) * 4
        ex.answer(controls(ex.time_usec, u))
        sim.step(u, 4)
    assert max(abs(a - b) for a, b in zip(ex.x, sim.x)) <= 1e-9  # bit-identical today
    assert ex.x[2] < -1.0  # it flew


def test_that_controls_are_clamped_and_nan_is_zero():
    assert sanitize_controls((float("nan"), -0.5, 1.5, 0.25, 9.0)) == (0.0, 0.0, 1.0, 0.25)
    assert sanitize_controls((float("inf"), float("-inf"))) == (1.0, 0.0, 0.0, 0.0)


def test_that_two_runs_give_identical_bytes_and_noise_never_touches_the_ground_truth(tmp_path):
    def run(noise, name):
        log = TruthLog(tmp_path / name)
        ex = Exchange(SitlConfig(sensor_noise=noise, seed=5), log)
        out = []
        for k in range(300):
            out.append(ex.frames)
            ex.answer(controls(ex.time_usec, [0.8 if k < 150 else 0.6] * 4))
        log.close()
        return out, (tmp_path / name).read_bytes()

    a, log_a = run(True, "a.csv")
    b, log_b = run(True, "b.csv")
    clean, log_clean = run(False, "c.csv")
    assert a == b and log_a == log_b
    truth = lambda frames: [m.to_dict() for f in frames for m in parse(f)  # noqa: E731
                            if m.get_type() == "HIL_STATE_QUATERNION"]
    imu = lambda frames: [m.xacc for f in frames for m in parse(f) if m.get_type() == "HIL_SENSOR"]  # noqa: E731
    assert truth(a) == truth(clean) and log_a == log_clean
    assert imu(a) != imu(clean)


def test_that_the_truth_log_has_the_reproduce_header_and_100_hz_rows_of_the_state(tmp_path):
    path = tmp_path / "truth.csv"
    log = TruthLog(path)
    ex = Exchange(SitlConfig(), log)
    sim = Simulator(actuators="motors")
    states = {0: sim.x}
    for _k in range(250):
        ex.answer(controls(ex.time_usec, [0.9] * 4))
    for ms in range(1, 1001):
        sim.step((0.9,) * 4, 1)
        states[ms] = sim.x
    assert not path.exists() and (tmp_path / "truth.csv.part").exists()
    log.close()
    assert not (tmp_path / "truth.csv.part").exists()
    with open(path) as f:
        assert f.readline().strip() == TRUTH_HEADER
        rows = list(csv.reader(f))
    assert len(rows) == 101
    for i, row in enumerate(rows):
        x = states[10 * i]
        assert float(row[0]) == pytest.approx(i / 100, abs=1e-12)
        assert [float(v) for v in row[1:14]] == list(x[:13])
        assert [float(v) for v in row[14:18]] == pytest.approx(rotor_wrench(*x[13:17], ex.params))
        assert row[18:21] == ["", "", ""]
        assert row[21:] == ["0.0", "0.0", "0.0", "0"]  # still air, no crash


def test_that_the_truth_log_carries_the_wind_and_a_steady_wind_drifts_the_vehicle(tmp_path):
    from sitl.air import Weather

    path = tmp_path / "truth.csv"
    log = TruthLog(path)
    ex = Exchange(SitlConfig(weather=Weather(wind_ned_m_s=(0.0, 6.0, 0.0))), log)
    for _k in range(500):
        ex.answer(controls(ex.time_usec, [0.9] * 4))
    log.close()
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = list(csv.reader(f))
    assert header[-4:] == ["wind_n", "wind_e", "wind_d", "crash"]
    assert all([float(v) for v in row[21:24]] == [0.0, 6.0, 0.0] for row in rows)
    assert ex.x[8] > 0.1 and ex.x[1] > 0.0  # rotor drag carries it east, with the wind


def test_that_odometry_when_enabled_carries_the_state_in_float32_before_the_ground_truth():
    ex = Exchange(SitlConfig(odometry=True, initial_pos_ned_m=(1.0, 2.0, -3.0)))
    for _ in range(101):  # 0.404 s: not a GPS instant
        ex.answer(controls(ex.time_usec, [0.8, 0.75, 0.8, 0.76]))
    msgs = parse(ex.frames)
    assert [m.get_type() for m in msgs] == ["HIL_SENSOR", "ODOMETRY", "HIL_STATE_QUATERNION"]
    odo = msgs[1]
    assert odo.time_usec == ex.time_usec and (odo.frame_id, odo.child_frame_id) == (1, 1)
    assert (odo.x, odo.y, odo.z, odo.vx, odo.vy, odo.vz) == pytest.approx(ex.x[0:3] + ex.x[7:10], rel=1e-6, abs=1e-6)
    assert odo.q == pytest.approx(list(ex.x[3:7]), abs=1e-7)
    assert math.isnan(odo.pose_covariance[0])


@pytest.mark.parametrize("kw", (
    {"sensors": "realistic"},
    {"sensors": "ideal", "odometry": True},
    {"sensors": "realistic", "payload_kg": 0.4, "weather": Weather(wind_ned_m_s=(2.0, -3.0, 0.0), turbulence="moderate")},
    {"sensors": "realistic", "home": Home(-33.9, 179.9999, 20.0), "initial_pos_ned_m": (0.0, 30.0, -2.0)},
), ids=("realistic", "ideal-odometry", "payload-wind", "antimeridian"))
def test_that_the_plain_frames_are_the_general_paths_bytes_and_draws(kw):
    """``_build_frames_plain`` (every exchange off the rig and without white noise) gives the
    general path's bytes and leaves the vehicle's random streams, sequence numbers and GPS
    schedule where the general path leaves them: over a flight with take-off, landing impacts,
    GPS rate boundaries, a payload drop and a motor failure."""
    rng = random.Random(7)
    ex = Exchange(SitlConfig(instance=3, seed=11, **kw))
    for step in range(600):
        u = [0.72 + 0.2 * rng.random() if step < 450 else 0.3 * rng.random() for _ in range(4)] + [0.0] * 12
        if step == 300:
            u[8] = 1.0  # the gripper opens
        if step == 400:
            ex.command(CommandLong((101.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0), MAV_CMD_INJECT_FAILURE, 1, 1, 0))
            assert ex.faults.any  # motor 2 off: the ACK and STATUSTEXT go out in the outbox
        assert ex.answer(Controls(ex.time_usec, tuple(u), 128, 1))
        if step % 3:
            ex.prepare()
        twin = copy.deepcopy(ex)
        assert ex._build_frames_plain() == twin._build_frames_general()
        assert (ex.encoder.seq, ex.next_gps_us) == (twin.encoder.seq, twin.next_gps_us)
        if ex.realistic is not None:
            assert ex.realistic.rng.bit_generator.state == twin.realistic.rng.bit_generator.state
            assert ex.realistic._normals(3) == twin.realistic._normals(3)


def _random_state(rng: random.Random) -> tuple:
    """A state anywhere, some far outside a flight: beyond the geodetic fit's radius, above the
    ISA troposphere's use, faster than an int16 of cm/s, spinning, NaN in places."""
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(v * v for v in q))
    pos = [rng.choice((rng.uniform(-60.0, 60.0), rng.uniform(-9000.0, 9000.0))) for _ in range(2)]
    pos.append(rng.choice((0.0, -0.0, 1e-3, rng.uniform(-50.0, 0.0), rng.uniform(-9000.0, 0.0))))
    v = [rng.choice((rng.uniform(-5.0, 5.0), rng.uniform(-500.0, 500.0), 0.0)) for _ in range(3)]
    w = [rng.uniform(-8.0, 8.0) for _ in range(3)]
    s = [rng.choice((rng.uniform(0.0, 900.0), rng.uniform(0.0, 20000.0))) for _ in range(4)]
    x = pos + [c / n for c in q] + v + w + s
    if rng.random() < 0.1:
        x[rng.choice((7, 8, 9, 10, 11, 12))] = float("nan")
    return tuple(x)


@pytest.mark.parametrize("kw", ({"sensors": "realistic"}, {"sensors": "ideal", "odometry": True},
                                {"sensors": "realistic", "home": Home(-33.9, 179.9999, 20.0)}),
                         ids=("realistic", "ideal-odometry", "antimeridian"))
def test_that_the_plain_frames_are_the_general_paths_bytes_over_random_states(kw):
    """The plain path equals the general one state by state, wherever the state is (the
    integer scalings' saturation, the exact geodetic, NaN): the fast path has no range of its own."""
    rng = random.Random(31)
    ex = Exchange(SitlConfig(instance=7, seed=3, **kw))
    twin = Exchange(SitlConfig(instance=7, seed=3, **kw))
    for k in range(3000):
        x = _random_state(rng)
        v_prev = None if k % 11 == 0 else tuple(rng.uniform(-20.0, 20.0) for _ in range(3))
        exchanges = rng.randrange(0, 10**7)
        for e in (ex, twin):  # the same state in both, whose streams and sequences run in step
            e.x, e._v_prev, e.exchanges = x, v_prev, exchanges
            e.next_gps_us = e.time_usec + (k % 3 - 1) * e.period_us  # GPS due or not
            if k % 5 == 0:
                e.prepare()
        assert ex._build_frames_plain() == twin._build_frames_general(), x
        assert (ex.encoder.seq, ex.next_gps_us) == (twin.encoder.seq, twin.next_gps_us)
    if ex.realistic is not None:
        assert ex.realistic._normals(3) == twin.realistic._normals(3)

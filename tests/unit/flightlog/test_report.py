"""mavreact report: a synthetic flight whose summary numbers are known in closed form."""
from __future__ import annotations

import json
import math

import _dashboard_frames as f
import numpy as np
import pytest

from mavreact.cli import main
from mavreact.flightlog.flight import TRUTH_COLUMNS, load_flight
from mavreact.flightlog.flight_series import flight_series
from mavreact.flightlog.report import summarize, write_report
from mavreact.flightlog.tlog import TlogWriter
from sitl.geodesy import DEFAULT_HOME, Home, ned_to_geodetic

HOME = Home(*DEFAULT_HOME)
DURATION_S = 20 * math.pi  # ten periods of sin(t)
WAYPOINTS_NED = [(0.0, 0.0, -10.0), (10.0, 0.0, -10.0), (0.0, 10.0, -12.0)]
T0 = 1_700_000_000.0


def write_truth(path, with_pd: bool = True) -> None:
    """A circle of 10 m at 10 m height; position off by e(t) = 0.2 + 0.1 sin t along north;
    body rate (0.6 sin t, 0, 0); yaw = 0.2 t."""
    t = np.arange(0, round(DURATION_S * 100) + 1) / 100.0
    pd = np.column_stack([10 * np.cos(0.2 * t), 10 * np.sin(0.2 * t), np.full_like(t, -10.0)])
    p = pd + np.column_stack([0.2 + 0.1 * np.sin(t), 0 * t, 0 * t])
    yaw = 0.2 * t
    q = np.column_stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)])
    w = np.column_stack([0.6 * np.sin(t), 0 * t, 0 * t])
    cols = [t, *p.T, *q.T, *np.zeros((3, len(t))), *w.T, np.full_like(t, 42.6), *np.zeros((3, len(t)))]
    rows = np.column_stack(cols)
    with open(path, "w") as fh:
        fh.write(",".join(TRUTH_COLUMNS) + "\n")
        for row, d in zip(rows, pd):
            tail = ",".join(repr(float(x)) for x in d) if with_pd else ",,"
            fh.write(",".join(repr(float(x)) for x in row) + "," + tail + "\n")


def write_tlog(path, with_err: bool = False) -> None:
    """Parameters alpha = 1, k_omega = 2 (bound 0.5 rad/s); motors at 10 Hz, motor 1 at its top
    from 10 to 12 s and motor 3 at zero from 20 to 21 s (3 s saturated); commanded torque
    (3, 4, 0) with one (6, 8, 0) sample (max 10 N m)."""
    v = f.Vehicle(1)
    with TlogWriter(path) as log:
        def put(msg, t_s):
            log.write_frame(v.frame(msg), T0 + t_s)
        put(f.heartbeat(), 0.0)
        put(f.param_value("RCT_ALPHA", 1.0), 0.0)
        put(f.param_value("RCT_KW", 2.0), 0.0)
        for k in range(int(DURATION_S * 10) + 1):
            t = k / 10
            pwm = [1500, 1500, 1500, 1500]
            if 10.0 <= t < 12.0 - 1e-9:
                pwm[0] = 2000
            if 20.0 <= t < 21.0 - 1e-9:
                pwm[2] = 1000
            put(f.servo(int(t * 1e6), tuple(pwm)), t)
            scale = 2.0 if k == 100 else 1.0
            for name, value in (("RCT_TX", 3.0 * scale), ("RCT_TY", 4.0 * scale), ("RCT_TZ", 0.0), ("RCT_T", 42.0)):
                put(f.named(int(t * 1000), name, value), t)
            if with_err:
                put(f.named(int(t * 1000), "RCT_ERR", 0.5), t)
            if k % 10 == 0:
                put(f.heartbeat(), t)


def write_mission(path) -> None:
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg!r}\t{HOME.lon_deg!r}\t{HOME.alt_m!r}\t1"]
    for i, (n, e, d) in enumerate(WAYPOINTS_NED, start=1):
        lat, lon, _ = ned_to_geodetic(n, e, 0.0, HOME)
        cmd = 22 if i == 1 else 16
        lines.append(f"{i}\t0\t3\t{cmd}\t0\t1\t0\t0\t{lat!r}\t{lon!r}\t{-d!r}\t1")
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def flight_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("flight")
    write_truth(d / "truth.csv")
    write_tlog(d / "flight.tlog")
    write_mission(d / "mission.waypoints")
    return d


@pytest.fixture(scope="module")
def report(flight_dir):
    return write_report(flight_dir)


def test_that_the_summary_matches_the_closed_form(report):
    # e(t) = 0.2 + 0.1 sin t over whole periods: mean e^2 = 0.04 + 0.005
    assert report["error_source"] == "truth.csv p_d"
    assert report["rms_error_m"] == pytest.approx(math.sqrt(0.045), rel=1e-3)
    assert report["max_error_m"] == pytest.approx(0.3, abs=1e-6)
    assert report["duration_s"] == pytest.approx(DURATION_S, abs=0.01)
    # bound alpha / k_omega = 1 / 2 from the parameters in the tlog
    assert report["rate_bound_rad_s"] == pytest.approx(0.5)
    assert report["max_rate_rad_s"] == pytest.approx(0.6, abs=1e-6)
    # 0.6 |sin t| > 0.5 for a fraction 1 - 2 asin(5/6) / pi of the time
    over = DURATION_S * (1 - 2 * math.asin(5 / 6) / math.pi)
    assert report["time_rate_over_bound_s"] == pytest.approx(over, abs=0.05)
    assert report["alpha_nm"] == 1.0
    assert report["max_torque_nm"] == pytest.approx(10.0)
    assert report["torque_source"].startswith("commanded")
    assert report["time_saturated_s"] == pytest.approx(3.0, abs=0.11)
    assert report["max_height_m"] == pytest.approx(10.0)
    # a 10 m circle at 0.2 rad/s for 20 pi s: 10 * 0.2 * 20 pi (plus the small north wobble)
    assert report["distance_flown_m"] == pytest.approx(40 * math.pi, rel=0.02)
    assert report["waypoints"] == 3


def test_that_summary_json_and_every_figure_are_written(flight_dir, report):
    saved = json.loads((flight_dir / "summary.json").read_text())
    assert saved["rms_error_m"] == pytest.approx(report["rms_error_m"])
    names = {"path_top.png", "path_3d.png", "tracking_error.png", "attitude.png", "angular_rate.png",
             "torques.png", "motors.png"}
    assert set(saved["figures"]) == names
    for name in names:
        data = (flight_dir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name


def test_that_the_planned_path_is_the_mission_in_ned(flight_dir):
    flight = load_flight(flight_dir)
    assert flight.waypoints_ned_m == pytest.approx(np.array(WAYPOINTS_NED), abs=0.01)
    assert tuple(flight.planned_ned_m[0]) == (0.0, 0.0, 0.0)  # from home on the ground
    sig = flight_series(flight)
    t_last = round(DURATION_S * 100) / 100
    assert sig.attitude_deg.v[-1, 2] == pytest.approx(math.degrees(0.2 * t_last), abs=1e-6)  # unwrapped yaw
    assert sig.motors.v[0] == pytest.approx([0.5, 0.5, 0.5, 0.5])


def test_that_without_a_desired_position_the_error_comes_from_rct_err(tmp_path):
    write_truth(tmp_path / "truth.csv", with_pd=False)
    write_tlog(tmp_path / "flight.tlog", with_err=True)
    s = summarize(load_flight(tmp_path))
    assert s["error_source"] == "RCT_ERR"
    assert s["rms_error_m"] == pytest.approx(0.5) and s["max_error_m"] == pytest.approx(0.5)


def test_that_a_tlog_alone_is_enough_and_the_cli_prints_json(tmp_path, capsys):
    v = f.Vehicle(1)
    with TlogWriter(tmp_path / "only.tlog") as log:
        log.write_frame(v.frame(f.heartbeat()), T0)
        for k in range(50):
            log.write_frame(v.frame(f.attitude(k * 100, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1 * k)), T0 + k / 10)
            log.write_frame(v.frame(f.local_position(k * 100, 0.0, 0.0, -0.2 * k)), T0 + k / 10)
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "r"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["max_rate_rad_s"] == pytest.approx(4.9, abs=1e-5) and s["rate_source"] == "ATTITUDE"
    assert s["max_height_m"] == pytest.approx(9.8, abs=1e-5)
    assert s["duration_s"] == pytest.approx(4.9)
    assert s["rms_error_m"] is None and s["time_saturated_s"] is None
    assert (tmp_path / "r" / "summary.json").is_file() and (tmp_path / "r" / "motors.png").is_file()


@pytest.mark.parametrize("setup, message", [
    (None, "no such flight directory"),
    ("empty", "not a flight directory: it has neither truth.csv nor a .tlog"),
    ("header", "truth.csv: line 1: missing column(s) wz"),
    ("number", "truth.csv: line 3: not a number"),
])
def test_that_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, setup, message):
    d = tmp_path / "flight"
    if setup is not None:
        d.mkdir()
    header = ",".join(TRUTH_COLUMNS)
    if setup == "header":
        (d / "truth.csv").write_text(header.replace(",wz", "") + "\n")
    elif setup == "number":
        row = ",".join(["0"] * 18 + ["", "", ""])
        (d / "truth.csv").write_text(f"{header}\n{row}\n{row.replace('0', 'x', 1)}\n")
    assert main(["report", str(d)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (setup and (d / "summary.json").exists())


def write_law(path, every_s: float = 0.02, mission=None) -> None:
    """The controller's law.csv of the same circle: reference p_d, the position the law saw
    (off by 1 m, to show it is not the one used when truth is there), commanded torque (0, 0, 0.5);
    ``mission``: (start, end) s of sim time flown in mission mode (item 0), else -1 throughout."""
    from mavreact.vehicle.logger.law_log import LawLog
    log = LawLog(path, rate_hz=1.0 / every_s)
    for k in range(round(DURATION_S / 0.004) + 1):
        t = k * 0.004
        pd = (10 * math.cos(0.2 * t), 10 * math.sin(0.2 * t), -10.0)
        seq = 0 if mission is not None and mission[0] <= t <= mission[1] else -1
        log.record(k * 4000, pd, (pd[0] + 1.0, pd[1], pd[2]), 42.6, (0.0, 0.0, 0.5), seq)
    log.close()


def test_that_the_error_statistics_cover_the_mission_flown_not_the_time_around_it(tmp_path):
    # e(t) = 0.2 + 0.1 sin t; the mission window [pi/2 - 0.5, pi/2 + 0.5] has e near its 0.3 peak
    write_truth(tmp_path / "truth.csv", with_pd=False)
    write_law(tmp_path / "law.csv", mission=(math.pi / 2 - 0.5, math.pi / 2 + 0.5))
    s = summarize(load_flight(tmp_path))
    assert s["error_source"].startswith("law.csv p_d vs truth.csv (mission items flown")
    t = np.arange(0, round(DURATION_S / 0.02) + 1) * 0.02
    t = t[(t >= math.pi / 2 - 0.5) & (t <= math.pi / 2 + 0.5)]
    assert s["rms_error_m"] == pytest.approx(float(np.sqrt(np.mean((0.2 + 0.1 * np.sin(t)) ** 2))), rel=1e-3)
    assert s["rms_error_m"] > 0.29  # the rest of the flight (mean 0.2) is left out


def test_that_the_laws_own_log_gives_the_error_on_sim_time_against_the_truth(tmp_path):
    # truth without p_d (as mavreact sitl writes it), the wall-clock RCT_ERR (0.5 m, wrong on
    # purpose) and the law log: the error is |p_d - p_truth| = 0.2 + 0.1 sin t at 50 Hz of sim time
    write_truth(tmp_path / "truth.csv", with_pd=False)
    write_tlog(tmp_path / "flight.tlog", with_err=True)
    write_law(tmp_path / "law.csv")
    flight = load_flight(tmp_path)
    s = summarize(flight)
    assert s["error_source"] == "law.csv p_d vs truth.csv"
    t = np.arange(0, round(DURATION_S / 0.02) + 1) * 0.02
    t = t[t <= round(DURATION_S * 100) / 100]
    e = 0.2 + 0.1 * np.sin(t)
    assert s["rms_error_m"] == pytest.approx(float(np.sqrt(np.mean(e ** 2))), rel=1e-3)
    assert s["max_error_m"] == pytest.approx(0.3, abs=1e-4)
    assert s["torque_source"] == "commanded (law.csv)" and s["max_torque_nm"] == pytest.approx(0.5)
    (tmp_path / "truth.csv").unlink()
    alone = summarize(load_flight(tmp_path))  # no truth: the position the law saw
    assert alone["error_source"] == "law.csv" and alone["max_error_m"] == pytest.approx(1.0)

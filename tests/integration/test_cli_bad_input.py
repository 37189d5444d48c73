"""Bad input a new user gives the CLI, found by probing it: each is answered in one line naming
the option or file, with a non-zero exit, within seconds, and leaves nothing written. Only
the last test starts a vehicle: every other case is refused before a link opens, or talks to a
port nobody holds."""
from __future__ import annotations

import os
import random
import socket
import subprocess
import sys
import threading

import pytest
from conftest import REPO
from vehicle_helpers import start_pair

pytestmark = pytest.mark.integration
NOBODY = "udpout:127.0.0.1:9"  # the discard port: nothing answers


def _cli(*args, timeout=60, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "mavreact", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL, env=dict(os.environ, PYTHONPATH=str(REPO)))


def _one_line(r, code: int, *words: str) -> str:
    assert r.returncode == code, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mavreact "), r.stderr
    assert all(w in lines[0] for w in words), lines[0]
    return lines[0]


def test_that_a_port_out_of_range_in_connect_is_refused_in_one_line():
    for argv in (["arm", "--connect", "udpout:127.0.0.1:99999", "--wait", "1"],
                 ["mission", "download", "--connect", "udpout:127.0.0.1:65536", "--wait", "1"],
                 ["dashboard", "--connect", "udpout:127.0.0.1:99999", "--duration", "1"],
                 ["arm", "--connect", "tcp:127.0.0.1:x", "--wait", "1"]):
        _one_line(_cli(*argv), 2, "--connect", "HOST:PORT")


def test_that_a_refused_tcp_connect_is_one_line_within_the_wait():
    r = _cli("arm", "--connect", "tcp:127.0.0.1:9", "--wait", "1")  # the discard port: nobody listens on TCP 9
    _one_line(r, 1, "connection refused")
    assert not r.stdout, r.stdout  # was: pymavlink's '[Errno 111] Connection refused sleeping', twice, 2 s


def test_that_an_unknown_argument_is_named_with_the_command_it_was_given_to():
    for argv, prog in ((["arm", "--bogus"], "mavreact arm"), (["mission", "show", "x.plan", "-v"], "mavreact mission show"),
                       (["rig", "hold", "left", "--bogus"], "mavreact rig hold")):
        line = _one_line(_cli(*argv), 2, "unrecognized arguments")
        assert line.startswith(f"{prog}: error:") and f"(see {prog} --help)" in line, line  # was: 'mavreact: error'


def test_that_an_infinite_wait_is_refused_rather_than_waited():
    _one_line(_cli("arm", "--connect", NOBODY, "--wait", "inf", timeout=30), 2, "--wait", "inf")


def test_that_a_file_is_read_by_its_content_for_the_mission_and_its_areas_alike(tmp_path):
    wpl_as_plan = tmp_path / "wpl.plan"  # QGC WPL named .plan: read as WPL, it has no geofence
    wpl_as_plan.write_text((REPO / "mission_files" / "demo.waypoints").read_text())
    r = _cli("mission", "show", str(wpl_as_plan))
    assert r.returncode == 0 and not r.stderr, r.stderr  # was: the table, then 'not valid JSON', exit 2
    assert "8 items" in r.stdout
    plan_as_wpl = tmp_path / "plan.waypoints"  # a plan named .waypoints: its geofence is not dropped
    plan_as_wpl.write_text((REPO / "mission_files" / "fence_rally.plan").read_text())
    r = _cli("mission", "show", str(plan_as_wpl))
    assert r.returncode == 0, r.stderr
    assert "exclusion circle of 8 m" in r.stdout and "rally points: 2" in r.stdout, r.stdout


def test_that_report_with_a_sysid_the_tlog_does_not_hold_says_so(tmp_path):
    from pymavlink.dialects.v20 import common as mavlink

    from mavreact.flightlog.tlog import TlogWriter
    flight = tmp_path / "flight"
    flight.mkdir()
    vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    tlog = TlogWriter(flight / "flight.tlog")
    for k in range(3):
        tlog.write_frame(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3).pack(vehicle), 1.0e9 + k)
        vehicle.seq += 1
    tlog.close()
    _one_line(_cli("report", str(flight), "--sysid", "99"), 2, "nothing from sysid 99", "heard sysid 1", "--sysid")
    assert sorted(p.name for p in flight.iterdir()) == ["flight.tlog"]  # was: a report of nothing, exit 0


def test_that_a_plan_nested_too_deeply_is_a_problem_of_the_file_not_a_traceback(tmp_path):
    deep = tmp_path / "deep.plan"
    deep.write_text("[" * 100_000 + "]" * 100_000)  # was: RecursionError from json
    r = _cli("mission", "show", str(deep))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert str(deep) in r.stderr and "nested too deeply" in r.stderr, r.stderr


def test_that_report_refuses_a_tlog_of_garbage_in_one_line(tmp_path):
    flight = tmp_path / "flight"
    flight.mkdir()
    (flight / "flight.tlog").write_bytes(random.Random(5).randbytes(3000))  # pymavlink's indexer trips on it
    _one_line(_cli("report", str(flight)), 2, "flight.tlog", "not a MAVLink telemetry log")
    assert sorted(p.name for p in flight.iterdir()) == ["flight.tlog"]  # no summary, no figures


def test_that_a_failed_run_leaves_no_empty_out_directory_and_names_the_option(tmp_path):
    cases = {
        "seed": (["reproduce", "case2", "--seed", "-1", "--no-figures"], "--seed: '-1' is out of range"),
        "rate": (["reproduce", "case1", "--actuators", "motors", "--control-rate", "333", "--duration", "1",
                  "--no-figures"], "333 Hz"),  # refused by the simulation, after --out was checked
        "compare": (["compare", "case2", "--seed", "-1", "--duration", "1", "--no-figures"], "--seed: '-1' is out of range"),
    }
    for name, (argv, words) in cases.items():
        out = tmp_path / name / "deeper"
        _one_line(_cli(*argv, "--out", str(out)), 2, words)
        assert not (tmp_path / name).exists(), name  # was: an empty directory (and its parents) left behind


def test_that_mission_show_names_the_speed_option_it_refuses_and_ignores_an_infinite_plan_speed(tmp_path):
    demo = str(REPO / "mission_files" / "demo.waypoints")
    for option in ("--cruise-speed", "--climb-speed", "--descend-speed"):
        _one_line(_cli("mission", "show", demo, option, "0"), 2, option)  # was: cruise_m_s, climb_m_s, ...
    _one_line(_cli("mission", "show", demo, "--cruise-speed", "1e-320"), 2, "--cruise-speed")  # was: OverflowError
    plan = tmp_path / "fast.plan"
    plan.write_text((REPO / "mission_files" / "square.plan").read_text().replace('"hoverSpeed": 5.0',
                                                                                   '"hoverSpeed": 1e999'))
    r = _cli("mission", "show", str(plan))
    assert r.returncode == 0 and "at 5 m/s cruise" in " ".join(r.stdout.split()), r.stderr  # was: ... got inf
    plan.write_text((REPO / "mission_files" / "square.plan").read_text().replace('"hoverSpeed": 5.0',
                                                                                   '"hoverSpeed": 0.001'))
    r = _cli("mission", "show", str(plan))  # a speed the estimate cannot take is the file's, not --cruise-speed
    assert r.returncode == 0 and "at 5 m/s cruise" in " ".join(r.stdout.split()), r.stderr


def test_that_mission_download_keeps_an_existing_file_and_refuses_a_directory(tmp_path):
    kept = tmp_path / "mine.plan"
    kept.write_text("my plan\n")
    _one_line(_cli("mission", "download", str(kept), "--connect", NOBODY, "--wait", "1"), 2, str(kept), "--force")
    assert kept.read_text() == "my plan\n"  # was: overwritten by whatever the vehicle had
    _one_line(_cli("mission", "download", str(tmp_path), "--connect", NOBODY, "--wait", "1"), 2, str(tmp_path),
              "is a directory")  # was: unknown mission file extension '(none)'


def test_that_rig_takes_its_options_after_the_action_and_refuses_in_one_line(tmp_path):
    _one_line(_cli("rig", "hold", "nan,0,0", "--instance", "60"), 2, "values must be finite")  # was: sent, exit 1
    _one_line(_cli("rig", "turn", "z", "inf"), 2, "'inf' is out of range")
    sim = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a simulator whose fixture refuses everything
    sim.bind(("127.0.0.1", 0))
    sim.settimeout(30)

    def refuse():
        try:
            text, peer = sim.recvfrom(512)
            sim.sendto(b"error: not now", peer)
        except OSError:
            pass
    answering = threading.Thread(target=refuse, daemon=True)
    answering.start()
    try:  # --sim after the action: was 'mavreact: error: unrecognized arguments'
        _one_line(_cli("rig", "release", "--sim", f"127.0.0.1:{sim.getsockname()[1]}"), 1, "refused", "not now")
    finally:
        answering.join(5)
        sim.close()


def test_that_sitl_and_controller_refuse_a_directory_or_binary_garbage_for_a_file_before_they_start(tmp_path):
    i = "69"  # refused before any port is bound
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(random.Random(1).randbytes(2000))
    a_dir = tmp_path / "a-dir"
    a_dir.mkdir()
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 30_000 + "]" * 30_000 + "\n")  # under the airframe's 64 kB
    ctl = ["controller", "--instance", i, "--api", "none", "--gcs", "127.0.0.1:18639"]
    cases = [  # each was a traceback at exit (a .part file left beside) or codec's message naming nothing
        (["sitl", "--instance", i, "--truth-csv", str(a_dir)], "--truth-csv", "is a directory"),
        (["sitl", "--instance", i, "--airframe", str(garbage)], "--airframe", "not UTF-8 text"),
        ([*ctl, "--law-csv", str(a_dir)], "--law-csv", "is a directory"),
        ([*ctl, "--captures-csv", str(a_dir)], "--captures-csv", "is a directory"),
        ([*ctl, "--events-csv", str(a_dir)], "--events-csv", "is a directory"),
        ([*ctl, "--timing", str(a_dir)], "--timing", "is a directory"),
        ([*ctl, "--airframe", str(garbage)], "--airframe", "not UTF-8 text"),
        ([*ctl, "--params", str(garbage)], str(garbage), "not UTF-8 text"),
        (["sitl", "--instance", i, "--airframe", str(deep)], "--airframe", "nested too deeply"),  # RecursionError
        ([*ctl, "--airframe", str(deep)], "--airframe", "nested too deeply"),
    ]
    for argv, *words in cases:
        _one_line(_cli(*argv, timeout=30), 2, *words)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-dir", "deep.toml", "garbage.toml"]  # no .part left
    assert not list(a_dir.iterdir())


def test_that_sitl_and_controller_refuse_bad_numbers_naming_the_option_before_they_start():
    i = "69"  # refused before any port is bound
    ctl = ["controller", "--instance", i, "--api", "none", "--gcs", "127.0.0.1:18639"]
    cases = [
        (["sitl", "--instance", i, "--seed", "-1"], "--seed"),  # was: numpy's message once a controller connected
        (["sitl", "--instance", i, "--gps-offset-ms", "-4"], "--gps-offset-ms"),
        (["sitl", "--instance", i, "--gps-offset-ms", "nan"], "--gps-offset-ms"),
        ([*ctl, "--noise-psd", "1e-6", "--noise-seed", "-1"], "--noise-seed"),  # was: numpy's, naming nothing
        ([*ctl, "--exit-after", "nan"], "--exit-after"),  # was: taken, never reached
        ([*ctl, "--exit-after", "-1"], "--exit-after"),
        ([*ctl, "--fly-setpoint", "nan,0,0"], "--fly-setpoint"),  # was: taken
    ]
    for argv, option in cases:
        _one_line(_cli(*argv, timeout=30), 2, option)


def test_that_the_weather_options_are_refused_in_one_line_naming_the_option_by_every_command(tmp_path):
    i = "69"  # refused before any port is bound or anything flies
    bad = [(["--wind", "1,2"], "--wind"), (["--wind", "nan,0,0"], "--wind"), (["--wind", "60,0,0"], "--wind"),
           (["--turbulence", "stormy"], "--turbulence"), (["--gust", "1,0,0,5"], "--gust"),
           (["--gust", "1,0,0,5,0"], "--gust"), (["--drag", "maybe"], "--drag")]
    commands = (["sitl", "--instance", i], ["up", "--instance", i, "--no-bus"],
                ["fly", "--instance", i, "--no-bus", "--out", str(tmp_path / "f")],
                ["compare", "--out", str(tmp_path / "c")], ["reproduce", "case1", "--out", str(tmp_path / "r")])
    for command in commands:
        for argv, option in bad:
            _one_line(_cli(*command, *argv, timeout=60), 2, option)
    assert not list(tmp_path.iterdir())  # nothing written


def test_that_a_bad_motor_failure_is_refused_in_one_line_before_connecting():
    for what, words in ((["5", "off"], "1..4"), (["x", "off"], "1..4"), (["1", "thrust"], "PCT in (0, 100)"),
                        (["1", "thrust", "100"], "PCT in (0, 100)"), (["1", "spin"], "ok|off|stuck|thrust"),
                        (["1", "off", "3"], "takes nothing after it")):
        _one_line(_cli("fault", "inject", "motor", *what, "--connect", NOBODY, "--wait", "1"), 2, "motor", words)


def test_that_up_refuses_bad_options_before_starting_anything(tmp_path):
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(random.Random(1).randbytes(2000))
    blocker = tmp_path / "a-file"
    blocker.write_text("in the way\n")
    up = ["up", "--instance", "69", "--no-bus"]
    cases = [  # each started the children, which failed until up gave up restarting them (exit 1, ~8 s)
        ([*up, "--spacing", "nan"], "--spacing"),
        ([*up, "--airframe", str(garbage)], "--airframe"),
        ([*up, "--storage", str(blocker)], "--storage"),
        ([*up, "--flight-logs", str(blocker / "logs")], "--flight-logs"),
        ([*up, "--log-dir", str(blocker)], "--log-dir"),  # this one was a FileExistsError traceback
    ]
    for argv, option in cases:
        r = _cli(*argv, timeout=60)
        _one_line(r, 2, option)
        assert "stopping" not in r.stdout, r.stdout  # nothing was started
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "garbage.toml"]


def test_that_bench_lockstep_refuses_a_rate_the_simulator_refuses_instead_of_waiting():
    for argv, words in ((["--rate", "300"], "whole number of microseconds"),  # was: no end (the sim exited,
                        (["--rate", "0"], "--rate"),  # its controller waited 120 s + for it)
                        (["--sim-seconds", "nan"], "--sim-seconds")):  # was: cannot convert float NaN to integer
        _one_line(_cli("bench", "lockstep", "--json", *argv, timeout=30), 2, words)


def test_that_log_download_to_a_missing_directory_with_a_slash_writes_no_file_of_that_name(tmp_path):
    meant = f"{tmp_path}/logs/"
    _one_line(_cli("log", "download", "latest", meant, "--connect", NOBODY, "--wait", "1"), 2, meant,
              "is not a directory")  # was: the log written as a file named 'logs'
    assert not list(tmp_path.iterdir())


def test_that_a_dashboard_run_for_a_duration_that_hears_no_vehicle_fails():
    r = _cli("dashboard", "--connect", NOBODY, "--duration", "1")
    _one_line(r, 1, "no vehicle heard within 1 s")  # was: exit 0, as if it had watched one


def test_that_compare_refuses_a_mission_without_items_as_fly_does(tmp_path):
    empty = tmp_path / "empty.waypoints"
    empty.write_text("QGC WPL 110\n")
    for argv in (["compare", str(empty), "--no-figures", "--out", str(tmp_path / "c")],  # was: IndexError traceback
                 ["fly", str(empty), "--no-bus", "--no-dashboard", "--out", str(tmp_path / "f")]):
        _one_line(_cli(*argv), 2, str(empty), "no items to fly")
    do_only = tmp_path / "do-only.waypoints"  # one DO_CHANGE_SPEED: nothing to fly to
    do_only.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
                       "1\t0\t3\t178\t1\t3\t-1\t0\t0\t0\t0\t1\n")
    _one_line(_cli("compare", str(do_only), "--no-figures", "--out", str(tmp_path / "c")), 2, str(do_only),
              "no position to fly to")  # was: the same IndexError
    assert sorted(p.name for p in tmp_path.iterdir()) == ["do-only.waypoints", "empty.waypoints"]


def test_that_a_refused_command_says_the_vehicles_reason(processes, instance):
    start_pair(processes, instance)
    url = ("--connect", f"udpout:127.0.0.1:{18570 + instance}", "--wait", "20")
    for argv, reason in ((["start"], "no mission uploaded"),  # was: the generic 'refused (not allowed ...)'
                         (["fault", "inject", "gyro", "off"], "set SYS_FAILURE_EN to 1"),  # said after the ACK
                         (["mode", "offboard"], "no set-point in the last COM_OF_LOSS_T")):  # 2 chunks, joined
        _one_line(_cli(*argv, *url), 1, "DENIED", reason)


def test_that_a_terminated_analysis_leaves_no_worker_running(tmp_path):
    import signal
    import time
    p = subprocess.Popen([sys.executable, "-m", "mavreact", "analyze", "roa", "--samples", "2000", "--workers", "2",
                          "--out", str(tmp_path / "roa")], cwd=REPO, env=dict(os.environ, PYTHONPATH=str(REPO)),
                         stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[str] = []
    try:
        deadline = time.monotonic() + 60
        while len(workers) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
            workers = subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split()
        assert len(workers) == 2, workers
        p.send_signal(signal.SIGTERM)
        p.wait(timeout=30)
        deadline = time.monotonic() + 10
        alive = workers
        while alive and time.monotonic() < deadline:  # was: both simulating on, orphans of init, for minutes
            time.sleep(0.2)
            alive = [w for w in workers if os.path.exists(f"/proc/{w}")
                     and "Z" not in open(f"/proc/{w}/stat").read().split(")")[-1].split()[0]]
        assert not alive, alive
    finally:
        if p.poll() is None:
            p.kill()
        for w in workers:  # none, but on a regression: leave no orphan behind
            try:
                os.kill(int(w), signal.SIGKILL)
            except ProcessLookupError:
                pass


def test_that_sigterm_stops_a_command_as_ctrl_c_does(tmp_path):
    """SIGTERM (a closed session, ``timeout``, a supervisor) to a command without its own
    handling: its clean-up runs as on Ctrl-C, so the --out directory it made and had not yet
    written to is taken away, and it exits 143, with no traceback."""
    import signal
    import time
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "mavreact", "reproduce", "case1", "--out", str(out)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(REPO)))
    try:
        deadline = time.monotonic() + 60
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
        assert out.exists() and not any(out.iterdir()), "reproduce made no empty --out to be stopped in"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, (proc.returncode, err)
    assert "Traceback" not in err, err
    assert not out.exists()

"""``mavreact fly`` as a user runs it: real simulator and controller processes at ``--speed max``.

A flown mission leaves a complete flight directory (a tlog pymavlink reads, with both
directions of the ground link; the truth CSV with ``reproduce``'s header; the mission as
downloaded back; the report); a broken file starts nothing; SIGTERM mid-flight stops every
process it started and still leaves the log. On the bus (the default) fly starts a zenoh
router when none answers and stops it at the end, or uses the one that runs and leaves it;
a fleet of three flies with every vehicle on the bus. No test here touches port 7447: each
passes ``--zenoh tcp/127.0.0.1:<free port>`` or ``--no-bus``.
"""
from __future__ import annotations

import os
import select
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bus_helpers import free_tcp_port, start_router
from conftest import REPO, allocate_instance
from pymavlink import mavutil

from mavreact.dashboard.priority import DEFAULT_NICE, autogroup_nice
from mavreact.mission.files import load_mission, same_items
from mavreact.reproduce.output import CSV_HEADER

pytestmark = pytest.mark.integration
GCS_SYSID = 255


def processes_of(instance: int) -> list[tuple[int, str]]:
    """(pid, command line) of every process on this machine started with ``--instance I``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        for a, b in zip(argv, argv[1:]):
            if a == b"--instance" and b == str(instance).encode() and any(b"mavreact" in x for x in argv):
                found.append((int(entry.name), b" ".join(argv).decode(errors="replace")))
                break
    return found


def ports_free(instance: int) -> bool:
    """Nothing listens on the instance's sim port or GCS port (TIME_WAIT left by a closed
    connection does not count: the simulator binds with SO_REUSEADDR too)."""
    for kind, port in ((socket.SOCK_STREAM, 4560 + instance), (socket.SOCK_DGRAM, 18570 + instance)):
        s = socket.socket(socket.AF_INET, kind)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        finally:
            s.close()
    return True


def router_processes(endpoint: str) -> list[int]:
    """pids of every ``mavreact router --listen ENDPOINT`` on this machine."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0") if entry.name.isdigit() else []
        except OSError:
            continue
        if b"router" in argv and endpoint.encode() in argv and any(b"mavreact" in x for x in argv):
            found.append(int(entry.name))
    return found


def free_endpoint() -> str:
    return f"tcp/127.0.0.1:{free_tcp_port()}"


def fly(out: Path, instance: int, *extra: str) -> subprocess.Popen:
    """``mavreact fly`` with ``extra``; never on the default router port 7447 (``--no-bus``
    unless ``extra`` names the bus)."""
    if "--zenoh" not in extra and "--no-bus" not in extra:
        extra = (*extra, "--no-bus")
    return subprocess.Popen([sys.executable, "-m", "mavreact", "fly", *extra, "--no-dashboard", "--out", str(out),
                             "--instance", str(instance)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))


def finish(p: subprocess.Popen, timeout_s: float) -> tuple[str, str]:
    try:
        return p.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        raise AssertionError(f"mavreact fly did not end in {timeout_s} s:\n{out}\n{err}") from None


def signed_share(path: Path, sysid: int) -> float:
    """The share of ``sysid``'s frames in the tlog that carry a MAVLink 2 signature."""
    from mavreact.flightlog.tlog import read_tlog
    frames = [f for _, f in read_tlog(path) if f[0] == 0xFD and f[5] == sysid]
    assert frames, f"no frames of sysid {sysid} in {path}"
    return sum(1 for f in frames if f[2] & 0x01) / len(frames)


def tlog_counts(path: Path) -> dict[tuple[int, str], int]:
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    counts: dict[tuple[int, str], int] = {}
    reached = []
    while (msg := conn.recv_msg()) is not None:
        key = (msg.get_srcSystem(), msg.get_type())
        counts[key] = counts.get(key, 0) + 1
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)
    conn.close()
    counts["reached"] = reached  # type: ignore[assignment]
    return counts


@pytest.mark.slow
def test_that_fly_flies_paper_case_1_and_leaves_a_complete_flight_directory(tmp_path):
    """On the bus (a router it starts on a free port, stopped at the end) and signed."""
    instance = allocate_instance(1)
    sysid = 1 + instance % 255
    out = tmp_path / "flight"
    mission = REPO / "mission_files" / "paper_case1.waypoints"
    endpoint = free_endpoint()
    key = tmp_path / "key.bin"
    key.write_bytes(os.urandom(32))
    started = time.monotonic()
    p = fly(out, instance, str(mission.relative_to(REPO)), "--zenoh", endpoint, "--signing-key", str(key))
    stdout, stderr = finish(p, 90)
    wall_s = time.monotonic() - started
    assert p.returncode == 0, f"{stdout}\n{stderr}"
    assert "mission complete" in stdout and "2/2 items reached" in stdout, stdout
    assert f"zenoh router at {endpoint} (started, stopped at the end)" in stdout, stdout
    print(f"mavreact fly paper_case1 --no-dashboard --zenoh (own router) --signing-key: {wall_s:.1f} s wall")
    controller_log = next((out / "logs").glob("controller-*.log")).read_text()
    assert "zenoh" in controller_log and "signing on" in controller_log, controller_log
    assert router_processes(endpoint) == [], "the router fly started outlived it"
    with socket.socket() as s:  # nothing listens there any more
        assert s.connect_ex(("127.0.0.1", int(endpoint.rsplit(":", 1)[1]))) != 0
    assert signed_share(out / "flight.tlog", GCS_SYSID) == 1.0  # fly's own link signs everything it sends

    counts = tlog_counts(out / "flight.tlog")
    assert counts.get((sysid, "HEARTBEAT"), 0) >= 1
    assert counts["reached"][:2] == [0, 1]
    # both directions: what the ground sent (heartbeats, the upload) is in the log too
    assert counts.get((GCS_SYSID, "HEARTBEAT"), 0) >= 1 and counts.get((GCS_SYSID, "MISSION_COUNT"), 0) == 1
    assert counts.get((sysid, "MISSION_REQUEST_INT"), 0) == 2

    header = (out / "truth.csv").read_text().splitlines()[0]
    # reproduce's columns (the same truth, SI, NED/FRD), then the air and the crash flag the simulator adds
    assert header == CSV_HEADER + ",wind_n,wind_e,wind_d,crash" and not (out / "truth.csv.part").exists()
    assert same_items(load_mission(out / "mission.waypoints"), load_mission(mission))
    import json
    summary = json.loads((out / "summary.json").read_text())
    assert summary["duration_s"] > 20 and summary["max_height_m"] == pytest.approx(10.0, abs=0.5)
    assert summary["figures"] and all((out / f).is_file() for f in summary["figures"])
    # the tracking error comes from the controller's own sim-time log, not wall-clock telemetry
    # (at this speed RCT_ERR gives a sample every few seconds of flight, different every run)
    assert summary["error_source"] == "law.csv p_d vs truth.csv (mission items flown, in flight)"
    assert summary["landing"] is None  # this mission ends holding at its waypoint: no landing to report
    assert summary["controller"] == "reactive"
    law = [line.split(",") for line in (out / "law.csv").read_text().splitlines()]
    assert law[0][:4] == ["t", "pdx", "pdy", "pdz"] and not (out / "law.csv.part").exists()
    t = [float(row[0]) for row in law[1:]]
    assert len(t) == pytest.approx((t[-1] - t[0]) / 0.02 + 1, abs=2)  # 50 Hz of sim time throughout
    seq = [int(row[law[0].index("mission_seq")]) for row in law[1:]]
    assert set(seq) >= {0, 1}  # both items of paper_case1 were flown and marked as such
    assert processes_of(instance) == [] and ports_free(instance)


def test_that_a_broken_mission_file_exits_with_the_problem_and_starts_nothing(tmp_path):
    instance = allocate_instance(1)
    endpoint = free_endpoint()
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
                   "1\t0\t3\t16\t0\t0\t0\t0\t95.0\t8.54\t10\t1\n")  # latitude 95
    p = fly(tmp_path / "out", instance, str(bad), "--zenoh", endpoint)
    stdout, stderr = finish(p, 30)
    assert p.returncode == 2
    first = stderr.splitlines()[0]
    assert first.startswith(f"mavreact fly: error: {bad}") and "line 3" in stderr and "atitude" in stderr, stderr
    assert stdout == "" and not (tmp_path / "out").exists()
    assert processes_of(instance) == [] and ports_free(instance) and router_processes(endpoint) == []


@pytest.mark.parametrize("extra, words", [
    (("--no-bus", "--zenoh", "tcp/127.0.0.1:1"), "--no-bus and --zenoh"),
    (("--zenoh", "tcp/192.0.2.1:7"), "no zenoh router answers at tcp/192.0.2.1:7"),
    (("--signing-key", "/nonexistent/key"), "--signing-key /nonexistent/key"),
])
def test_that_bad_bus_or_signing_options_are_refused_before_anything_starts(tmp_path, extra, words):
    instance = allocate_instance(1)
    p = fly(tmp_path / "out", instance, "paper_case1.waypoints", *extra)
    stdout, stderr = finish(p, 30)
    assert p.returncode == 2 and len(stderr.splitlines()) == 1 and words in stderr, stderr
    assert stdout == "" and not (tmp_path / "out").exists() and processes_of(instance) == []


@pytest.mark.slow
def test_that_sigterm_mid_flight_stops_every_process_and_keeps_the_log(tmp_path):
    instance = allocate_instance(1)
    sysid = 1 + instance % 255
    out = tmp_path / "flight"
    endpoint = free_endpoint()
    p = fly(out, instance, "demo.waypoints", "--zenoh", endpoint, "--no-figures")
    deadline = time.monotonic() + 60
    seen = b""
    fd = p.stdout.fileno()
    while b"item 1 of 8 reached" not in seen:  # in flight: taken off, flying the square
        assert time.monotonic() < deadline and p.poll() is None, f"not in flight: {seen.decode()}"
        if select.select([fd], [], [], 0.1)[0]:
            seen += os.read(fd, 65536)
    children = [c for c in processes_of(instance) if c[0] != p.pid]
    assert len(children) == 2, children  # its simulator and its controller
    routers = router_processes(endpoint)
    assert len(routers) == 1, routers  # and its router
    os.kill(p.pid, signal.SIGTERM)  # the fly process only, as a service manager would
    stdout, stderr = finish(p, 30)
    assert p.returncode == 128 + signal.SIGTERM, f"{stdout}\n{stderr}"
    assert "stopped by SIGTERM" in stderr
    assert processes_of(instance) == [] and ports_free(instance)
    assert router_processes(endpoint) == [] and not Path(f"/proc/{routers[0]}").exists()
    for pid, _ in children:
        assert not Path(f"/proc/{pid}").exists()
    counts = tlog_counts(out / "flight.tlog")
    assert counts.get((sysid, "HEARTBEAT"), 0) >= 1 and 0 in counts["reached"]
    assert (out / "truth.csv").read_text().startswith(CSV_HEADER)
    assert (out / "mission.waypoints").is_file() and (out / "summary.json").is_file()


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_that_on_a_terminal_fly_shows_the_dashboard_and_gives_the_terminal_back(tmp_path):
    instance = allocate_instance(1)
    sysid = 1 + instance % 255
    out = tmp_path / "flight"
    base = ["tmux", "-L", f"mavreact-fly-{os.getpid()}-{time.monotonic_ns()}"]
    env = dict(os.environ, LANG="C.UTF-8", LC_ALL="C.UTF-8", TERM="xterm-256color")
    subprocess.run(base + ["-f", "/dev/null", "new-session", "-d", "-s", "t", "-x", "80", "-y", "24",
                           "bash --norc --noprofile"], check=True, env=env, cwd=REPO)

    def screen() -> str:
        return subprocess.run(base + ["capture-pane", "-p", "-t", "t"], capture_output=True, text=True).stdout

    def wait_for(text: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in (s := screen()):
                return s
            time.sleep(0.2)
        raise AssertionError(f"the screen never showed {text!r}:\n{screen()}")

    try:
        # --speed 8: about 3 s of live view (at max speed the flight can end between two captures,
        # and the panel's header then scrolls off under the summary)
        command = (f"{sys.executable} -m mavreact fly paper_case1.waypoints --speed 8 --out {out} "
                   f"--instance {instance} --no-bus; echo \"FLY\"\"EXIT=$?\"; "
                   "printf 'TT''Y:%s:END\\n' \"$(stty -a | grep -oE ' -?icanon' | tr -d ' ')\"")
        subprocess.run(base + ["send-keys", "-t", "t", "-l", command], check=True)
        subprocess.run(base + ["send-keys", "-t", "t", "Enter"], check=True)
        live = wait_for(f"V{sysid} MISSION", 60)  # the rich panel, drawn on the terminal
        assert "q quit" in live and "╭" in live
        # the ground side yields the CPU to the vehicles, whose priority stays the terminal's
        procs = processes_of(instance)
        ground = [pid for pid, cmd in procs if " fly " in cmd]
        vehicles = [pid for pid, cmd in procs if " sitl " in cmd or " controller " in cmd]
        assert ground and len(vehicles) == 2, procs
        assert [os.getpriority(os.PRIO_PROCESS, pid) for pid in ground + vehicles] == [DEFAULT_NICE, 0, 0]
        assert autogroup_nice(Path(f"/proc/{ground[0]}/autogroup")) in (DEFAULT_NICE, None)  # and its session
        end = wait_for("FLYEXIT=", 90)
        assert "FLYEXIT=0" in end and "mission complete" in end, end
        assert "TTY:icanon:END" in wait_for("TTY:", 10)  # the terminal is back in cooked mode
        shell = int(subprocess.run(base + ["display-message", "-p", "-t", "t", "#{pane_pid}"],
                                   capture_output=True, text=True).stdout)
        assert autogroup_nice(Path(f"/proc/{shell}/autogroup")) in (0, None)  # the session's priority back
    finally:
        subprocess.run(base + ["kill-server"], capture_output=True)
    assert (out / "flight.tlog").stat().st_size > 0 and (out / "summary.json").is_file()
    assert processes_of(instance) == []


@pytest.mark.slow
def test_that_a_fleet_of_three_flies_on_a_running_router_and_leaves_it_running(tmp_path, processes):
    """``--vehicles 3`` with a router already there (fly uses it, does not stop it): on two
    CPUs two vehicles share one simulator and one controller process (``--and``) and the third
    has its own; every controller is on the bus (their frames arrive through the router while
    fly flies), the UDP dashboard's lines show all three, all complete, and only the router is
    left."""
    from mavreact.bus.fleet_link import FleetLink

    instance = allocate_instance(3)
    sysids = [1 + (instance + k) % 255 for k in range(3)]
    endpoint, router = start_router(processes)
    out = tmp_path / "fleet"
    seen: set[int] = set()
    with FleetLink.connect(endpoint=endpoint) as link:
        # on the simulator's truth: what is checked is the fleet, its bus and its router, not the estimator
        # (the single-vehicle test above flies fly's default EKF), and three EKFs are most of the CPU
        p = fly(out, instance, "paper_case1.waypoints", "--vehicles", "3", "--zenoh", endpoint, "--no-figures",
                "--estimator", "truth", "--sensors", "ideal")
        deadline = time.monotonic() + 230  # wall: three lockstep pairs on a loaded 2-core machine fly below 1x
        early = b""  # fly's lines, read as they come: a full pipe would block fly mid-flight
        while p.poll() is None and time.monotonic() < deadline:
            msg = link.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
            if msg is not None:
                seen.add(msg.get_srcSystem())
            if select.select([p.stdout], [], [], 0)[0]:
                early += os.read(p.stdout.fileno(), 65536)
    stdout, stderr = finish(p, 50)
    stdout = early.decode() + stdout
    assert p.returncode == 0, f"{stdout}\n{stderr}"
    assert f"zenoh router at {endpoint} (already running, left running)" in stdout, stdout
    assert set(sysids) <= seen, f"heartbeats over the bus from {seen}, expected {sysids}"
    assert "all 3 vehicles completed the mission" in stdout, stdout
    for sysid in sysids:
        assert any(line.startswith(f"V{sysid} ") for line in stdout.splitlines()), stdout
        assert f"vehicle {sysid}: 2/2 items reached" in stdout, stdout
        assert (out / f"vehicle-{sysid}" / "summary.json").is_file()
    assert all(processes_of(instance + k) == [] and ports_free(instance + k) for k in range(3))
    assert router.poll() is None and router_processes(endpoint) == [router.pid]

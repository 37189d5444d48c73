"""The live dashboard on a real 80x24 terminal (tmux) against a real vehicle: it shows the mode
and the height, shows the link as lost when the controller dies and recovers when it comes
back, quits on ``q`` and leaves the terminal as it found it."""
from __future__ import annotations

import math
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, allocate_instance
from pymavlink import mavutil
from vehicle_helpers import Client, start_pair

from mavreact.dashboard.priority import DEFAULT_NICE, autogroup_nice

M = mavutil.mavlink
pytestmark = [pytest.mark.integration, pytest.mark.slow,
              pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")]


class Tmux:
    """One private tmux server (its own socket) with one 80x24 window running a shell."""

    def __init__(self, name: str) -> None:
        self.base = ["tmux", "-L", name]
        env = dict(os.environ, LANG="C.UTF-8", LC_ALL="C.UTF-8", TERM="xterm-256color")
        subprocess.run(self.base + ["-f", "/dev/null", "new-session", "-d", "-s", "t", "-x", "80", "-y", "24",
                                    "bash --norc --noprofile"], check=True, env=env, cwd=REPO)

    def type(self, text: str, enter: bool = True) -> None:
        subprocess.run(self.base + ["send-keys", "-t", "t", "-l", text], check=True)
        if enter:
            subprocess.run(self.base + ["send-keys", "-t", "t", "Enter"], check=True)

    def screen(self) -> str:
        return subprocess.run(self.base + ["capture-pane", "-p", "-t", "t"], check=True,
                              capture_output=True, text=True).stdout

    def wait_for(self, pattern: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        screen = ""
        while time.monotonic() < deadline:
            screen = self.screen()
            if re.search(pattern, screen):
                return screen
            time.sleep(0.2)
        raise AssertionError(f"screen never showed {pattern!r} in {timeout_s} s; last screen:\n{screen}")

    def pane_pid(self) -> int:
        return int(subprocess.run(self.base + ["display-message", "-p", "-t", "t", "#{pane_pid}"], check=True,
                                  capture_output=True, text=True).stdout)

    def kill(self) -> None:
        subprocess.run(self.base + ["kill-server"], capture_output=True)


@pytest.fixture
def tmux():
    t = Tmux(f"mavreact-test-{os.getpid()}-{time.monotonic_ns()}")
    yield t
    t.kill()


FLAGS_CMD = "printf 'FLAGS:%s:END\\n' \"$(stty -a | grep -oE '(^| )-?(icanon|echo)\\b' | tr -d ' \\n')\""


def terminal_flags(tmux: Tmux) -> str:
    """'icanonecho' for a cooked terminal, '-icanon-echo' for one left in cbreak mode."""
    tmux.type("clear; " + FLAGS_CMD)
    return re.search(r"FLAGS:([-a-z]+):END", tmux.wait_for(r"FLAGS:[-a-z]+:END", 10)).group(1)


def autogroup(pid: int) -> int | None:
    return autogroup_nice(Path(f"/proc/{pid}/autogroup"))


def height_on(screen: str) -> float | None:
    m = re.search(r"height (-?\d+\.\d+) m", screen)
    return float(m.group(1)) if m else None


def test_that_the_dashboard_shows_a_flight_loses_and_recovers_the_link_and_quits_on_q(processes, tmux):
    i = allocate_instance()
    sim, ctl = start_pair(processes, i)
    port = 18570 + i
    before = terminal_flags(tmux)
    assert before == "icanonecho"  # a cooked terminal to start with
    tmux.type(f"clear; {shlex.quote(sys.executable)} -m mavreact dashboard --connect udpout:127.0.0.1:{port}")
    screen = tmux.wait_for(r"HOLD\s+disarmed", 30)
    lines = screen.rstrip("\n").split("\n")
    assert len(lines) <= 24 and all(len(line) <= 80 for line in lines)
    # it yields the CPU to the vehicles: its niceness and its session's (the shell's) autogroup
    shell = tmux.pane_pid()
    shell_group = autogroup(shell)
    dash = int(subprocess.run(["pgrep", "-f", f"mavreact dashboard --connect udpout:127.0.0.1:{port}"],
                              capture_output=True, text=True).stdout.split()[0])
    assert os.getpriority(os.PRIO_PROCESS, dash) == DEFAULT_NICE
    if shell_group is not None:
        assert autogroup(dash) == shell_group == DEFAULT_NICE

    gcs = Client(i)
    try:
        gcs.connect()
        home = gcs.wait_type("HOME_POSITION", 10)
        assert gcs.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                           home.altitude / 1000.0 + 10.0) == M.MAV_RESULT_ACCEPTED
        assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        gcs.wait_type("LOCAL_POSITION_NED", 60, lambda m: m.z < -9.8)
    finally:
        gcs.close()
    screen = tmux.wait_for(r"(TAKEOFF|HOLD)\s+ARMED.*\n(.*\n)*.*height (9\.[89]\d|10\.\d\d) m", 20)
    assert 9.8 <= height_on(screen) <= 10.2
    assert "link OK" in screen

    # the controller dies: the link is shown lost after 3 s without heartbeat ...
    os.killpg(ctl.pid, 15)
    ctl.wait(10)
    tmux.wait_for(r"LINK LOST", 10)
    # ... and a new controller brings it back
    processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{port}", "--api", "none")
    tmux.wait_for(r"link OK", 30)

    tmux.type("q", enter=False)
    time.sleep(0.5)
    assert terminal_flags(tmux) == before  # the dashboard left the terminal as it found it
    if shell_group is not None:
        assert autogroup(shell) == 0  # and the shell's session at its priority


def test_that_without_a_terminal_it_prints_one_plain_line_per_second_and_logs_the_traffic(processes, tmp_path):
    i = allocate_instance()
    start_pair(processes, i)
    tlog = tmp_path / "ground.tlog"
    ours = Path("/proc/self/autogroup")  # this test's session, which the dashboard shares
    session = autogroup_nice(ours)
    proc = subprocess.Popen([sys.executable, "-m", "mavreact", "dashboard", "--connect", f"udpout:127.0.0.1:{18570 + i}",
                             "--duration", "4", "--tlog", str(tlog)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=REPO)
    try:
        seen, niceness = set(), set()
        while proc.poll() is None:
            seen.add(autogroup_nice(ours))
            try:
                niceness.add(os.getpriority(os.PRIO_PROCESS, proc.pid))
            except ProcessLookupError:  # it has just ended
                pass
            time.sleep(0.1)
        out = subprocess.CompletedProcess(proc.args, proc.returncode, *proc.communicate(timeout=60))
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert out.returncode == 0, out.stderr
    # without a terminal it leaves the session it shares alone (a run killed before its exit
    # would otherwise leave the whole session lowered)
    assert seen <= {session}
    assert niceness == {0}  # nor its own priority: a script's dashboard keeps the script's
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith(f"V{1 + i % 255} ")]
    assert 2 <= len(lines) <= 5, out.stdout  # about one a second over 4 s (the first ones may be "waiting")
    assert re.match(rf"V{1 + i % 255} HOLD disarmed STANDBY t=\d+\.\ds", lines[-1]) and "link=ok" in lines[-1]
    log = mavutil.mavlink_connection(str(tlog))
    kinds = set()
    while (m := log.recv_match()) is not None:
        kinds.add((m.get_srcSystem(), m.get_type()))
    log.close()
    sysid = 1 + i % 255
    assert {(sysid, "HEARTBEAT"), (sysid, "ATTITUDE"), (sysid, "PARAM_VALUE")} <= kinds  # what the vehicle sent
    assert {(255, "HEARTBEAT"), (255, "PARAM_REQUEST_READ")} <= kinds  # and what we sent

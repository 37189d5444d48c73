"""The dashboard yields the CPU: its niceness goes down, and with autogroups its session's: for
good when the session is its own, while it runs (put back at exit) when it shares a terminal's
session, and neither when it shares a session without a terminal (a script's, a test run's: a
run killed before its exit would leave the whole session lowered, and without autogroups a
lowest-priority process on a busy machine does not even start). Checked in child processes
in a session of their own (a process cannot raise its priority back, and the test runner's
session must stay as it is)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mavreact.dashboard.priority import autogroup_nice, read_autogroup, set_autogroup_nice

REPO = Path(__file__).resolve().parents[3]

MEMBER = """
import json, os
from mavreact.dashboard.priority import autogroup_nice, yield_cpu
before = (os.getpriority(os.PRIO_PROCESS, 0), autogroup_nice())
restore = yield_cpu({nice}, share_session={share})
during = (os.getpriority(os.PRIO_PROCESS, 0), autogroup_nice())
restore()
after = (os.getpriority(os.PRIO_PROCESS, 0), autogroup_nice())
print(json.dumps([before, during, after]))
"""

# a session leader that runs MEMBER as a process of its session (not its leader), as a shell does
LEADER = """
import subprocess, sys
out = subprocess.run([sys.executable, "-c", sys.argv[1]], capture_output=True, text=True, check=True).stdout
print(out, end="")
"""


def own_session(nice: int, share: bool = False) -> list:
    out = subprocess.run([sys.executable, "-c", MEMBER.format(nice=nice, share=share)], capture_output=True,
                         text=True, cwd=REPO, start_new_session=True, timeout=60, check=True)
    return json.loads(out.stdout)


def shared_session(nice: int, share: bool) -> list:
    out = subprocess.run([sys.executable, "-c", LEADER, MEMBER.format(nice=nice, share=share)], capture_output=True,
                         text=True, cwd=REPO, start_new_session=True, timeout=60, check=True)
    return json.loads(out.stdout)


no_autogroups = pytest.mark.skipif(autogroup_nice() is None, reason="no autogroups on this kernel")


def test_the_process_niceness_goes_to_the_asked_value_and_stays():
    (nice0, _), (nice1, _), (nice2, _) = own_session(7)
    assert (nice0, nice1, nice2) == (0, 7, 7)
    (nice0, _), (nice1, _), (nice2, _) = shared_session(7, share=True)
    assert (nice0, nice1, nice2) == (0, 7, 7)  # a process cannot raise its own priority back


def test_a_script_in_a_shared_session_keeps_its_niceness():
    (nice0, _), (nice1, _), (nice2, _) = shared_session(7, share=False)
    assert (nice0, nice1, nice2) == (0, 0, 0)



@no_autogroups
def test_a_session_of_its_own_is_lowered_for_good():
    (_, ag0), (_, ag1), (_, ag2) = own_session(7)
    assert (ag0, ag1, ag2) == (0, 7, 7)


@no_autogroups
def test_a_terminals_shared_session_is_lowered_while_running_and_put_back():
    (_, ag0), (_, ag1), (_, ag2) = shared_session(7, share=True)
    assert (ag0, ag1, ag2) == (0, 7, 0)


@no_autogroups
def test_a_shared_session_without_a_terminal_is_left_alone():
    (_, ag0), (_, ag1), (_, ag2) = shared_session(7, share=False)
    assert (ag0, ag1, ag2) == (0, 0, 0)


# a terminal's dashboard killed with SIGKILL, then the next one started from that terminal
KILLED = """
import os, signal
from mavreact.dashboard.priority import yield_cpu
yield_cpu(7, share_session=True)
os.kill(os.getpid(), signal.SIGKILL)
"""
NEXT = """
import json
from mavreact.dashboard.priority import autogroup_nice, yield_cpu
left = autogroup_nice()
yield_cpu({nice}, share_session={share})
print(json.dumps([left, autogroup_nice()]))
"""
AFTER_A_KILL = """
import subprocess, sys
subprocess.run([sys.executable, "-c", sys.argv[1]])
print(subprocess.run([sys.executable, "-c", sys.argv[2]], capture_output=True, text=True, check=True).stdout, end="")
"""


def after_a_kill(tmp_path, nice: int, share: bool) -> list:
    out = subprocess.run([sys.executable, "-c", AFTER_A_KILL, KILLED, NEXT.format(nice=nice, share=share)],
                         capture_output=True, text=True, cwd=REPO, start_new_session=True, timeout=60, check=True,
                         env={**os.environ, "TMPDIR": str(tmp_path)})
    return json.loads(out.stdout)


@no_autogroups
def test_the_next_start_puts_back_a_session_a_killed_dashboard_left_low(tmp_path):
    assert after_a_kill(tmp_path, 0, share=True) == [7, 0]  # --nice 0 mends it too
    assert list(tmp_path.glob("mavreact-autogroup-*")) == []  # and the marker is gone


@no_autogroups
def test_a_script_started_after_a_killed_dashboard_mends_the_session_too(tmp_path):
    assert after_a_kill(tmp_path, 7, share=False) == [7, 0]


@no_autogroups
def test_a_running_dashboards_lowering_is_not_undone(tmp_path):
    # the first member is alive (the leader waits on it) while the second one starts
    script = """
import json, subprocess, sys
first = subprocess.Popen([sys.executable, "-c", sys.argv[1]], stdout=subprocess.PIPE, text=True)
first.stdout.readline()  # lowered
second = subprocess.run([sys.executable, "-c", sys.argv[2]], capture_output=True, text=True, check=True).stdout
first.kill()
first.wait()
print(second, end="")
"""
    holder = """
import sys, time
from mavreact.dashboard.priority import yield_cpu
yield_cpu(7, share_session=True)
print("lowered", flush=True)
time.sleep(60)
"""
    out = subprocess.run([sys.executable, "-c", script, holder, NEXT.format(nice=0, share=True)],
                         capture_output=True, text=True, cwd=REPO, start_new_session=True, timeout=60, check=True,
                         env={**os.environ, "TMPDIR": str(tmp_path)})
    assert json.loads(out.stdout) == [7, 7]


def test_a_marker_that_is_not_ours_is_ignored(tmp_path, monkeypatch):
    from mavreact.dashboard import priority
    monkeypatch.setattr(priority, "_marker_path", lambda: tmp_path / "m.json")
    for text in ("", "{", '{"pid": "x"}', "[]"):
        (tmp_path / "m.json").write_text(text)
        assert priority.mend_abandoned() is False


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_marker_that_would_raise_the_priority_or_is_a_link_is_not_trusted(tmp_path, monkeypatch):
    from mavreact.dashboard import priority
    marker = tmp_path / "m.json"
    monkeypatch.setattr(priority, "_marker_path", lambda: marker)
    monkeypatch.setattr(priority, "set_autogroup_nice", lambda *a, **k: pytest.fail("priority changed"))
    monkeypatch.setattr(priority, "autogroup_nice", lambda *a, **k: 10)  # still at the value the marker says it set
    dead = {"boot": priority._boot_id(), "pid": _dead_pid(), "ours": 10}
    for before in (-5, 10, 12):  # above the priority it found, or no lowering at all
        marker.write_text(json.dumps({**dead, "before": before}))
        assert priority.mend_abandoned() is False
        assert not marker.exists()  # a dead dashboard's marker goes, used or not
    elsewhere = tmp_path / "planted.json"
    elsewhere.write_text(json.dumps({**dead, "before": 0}))
    marker.symlink_to(elsewhere)
    assert priority.mend_abandoned() is False and elsewhere.exists()


def test_a_marker_is_written_whole_through_a_new_file(tmp_path):
    from mavreact.dashboard import priority
    target = tmp_path / "mavreact-autogroup-0-1.json"
    victim = tmp_path / "victim"
    victim.write_text("keep")
    target.symlink_to(victim)  # a link planted where the marker goes is replaced, not written through
    guessed = tmp_path / f"{target.name}.{os.getpid()}.tmp"  # and one at a name a writer might pick
    guessed.symlink_to(victim)
    priority._write_marker(target, {"pid": 1})
    assert json.loads(target.read_text()) == {"pid": 1} and not target.is_symlink()
    assert victim.read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([target.name, guessed.name, "victim"])


def test_nice_zero_changes_nothing():
    before, during, after = shared_session(0, share=True)
    assert before == during == after and before[0] == 0


def test_a_missing_autogroup_file_reads_as_none_and_refuses_a_write(tmp_path):
    assert autogroup_nice(tmp_path / "autogroup") is None
    assert not set_autogroup_nice(5, tmp_path / "no" / "autogroup", retry_s=0.0)


def test_the_autogroup_line_is_parsed(tmp_path):
    f = tmp_path / "autogroup"
    f.write_text("/autogroup-20203 nice 12\n")
    assert autogroup_nice(f) == 12
    assert read_autogroup(f) == (20203, 12)  # the marker's name takes the number

"""The dashboard yields the CPU: its niceness and its session's autogroup go down while it runs,
and the session's autogroup comes back at exit. Checked in a child process in a session of its
own (a process cannot raise its priority back, and the test runner's session must stay as it is)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mavreact.dashboard.priority import autogroup_nice, set_autogroup_nice

REPO = Path(__file__).resolve().parents[3]

CHILD = """
import json, os
from mavreact.dashboard.priority import autogroup_nice, yield_cpu
before = (os.getpriority(os.PRIO_PROCESS, 0), autogroup_nice())
restore = yield_cpu({nice})
during = (os.getpriority(os.PRIO_PROCESS, 0), autogroup_nice())
restore()
after = (os.getpriority(os.PRIO_PROCESS, 0), autogroup_nice())
print(json.dumps([before, during, after]))
"""


def child(nice: int) -> list:
    out = subprocess.run([sys.executable, "-c", CHILD.format(nice=nice)], capture_output=True, text=True,
                         cwd=REPO, start_new_session=True, timeout=60, check=True)
    return json.loads(out.stdout)


def test_the_process_niceness_goes_to_the_asked_value():
    (nice0, _), (nice1, _), _ = child(7)
    assert nice0 == 0 and nice1 == 7


@pytest.mark.skipif(autogroup_nice() is None, reason="no autogroups on this kernel")
def test_the_session_autogroup_goes_down_while_running_and_back_at_exit():
    (_, ag0), (_, ag1), (nice2, ag2) = child(7)
    assert (ag0, ag1, ag2) == (0, 7, 0)
    assert nice2 == 7  # the process itself stays low to its end: only the session is shared


def test_nice_zero_changes_nothing():
    before, during, after = child(0)
    assert before == during == after and before[0] == 0


def test_a_missing_autogroup_file_reads_as_none_and_refuses_a_write(tmp_path):
    assert autogroup_nice(tmp_path / "autogroup") is None
    assert not set_autogroup_nice(5, tmp_path / "no" / "autogroup", retry_s=0.0)


def test_the_autogroup_line_is_parsed(tmp_path):
    f = tmp_path / "autogroup"
    f.write_text("/autogroup-20203 nice 12\n")
    assert autogroup_nice(f) == 12


"""The one process starter and stopper (``mavreact.processes``): no child outlives the command
that started it, whichever way the command ends."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time

import pytest

from mavreact.processes import Children, spawn, stop_groups

pytestmark = pytest.mark.integration

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited
    except OSError:
        return False


def _wait_gone(pid: int, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not _alive(pid):
            return True
        time.sleep(0.05)
    return False


def _wait_file(path, timeout_s: float = 10.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if os.path.exists(path) and (text := open(path).read().strip()):
            return text
        time.sleep(0.05)
    raise AssertionError(f"{path} was not written")


# a child that starts a grandchild in its own process group and writes both pids
FAMILY = textwrap.dedent("""
    import os, subprocess, sys, time
    g = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    open(sys.argv[1] + ".tmp", "w").write(f"{os.getpid()} {g.pid}")
    os.replace(sys.argv[1] + ".tmp", sys.argv[1])
    time.sleep(60)
""")


def test_that_leaving_a_with_block_by_an_exception_stops_children_and_grandchildren(tmp_path):
    pids = tmp_path / "pids"
    with pytest.raises(RuntimeError), Children(grace_s=2.0) as children:
        children.spawn([sys.executable, "-c", FAMILY, str(pids)])
        _wait_file(pids)
        raise RuntimeError("the command failed")
    child, grandchild = map(int, open(pids).read().split())
    assert _wait_gone(child, 2.0) and _wait_gone(grandchild, 2.0)


def test_that_a_child_ignoring_sigterm_is_killed_after_the_grace(tmp_path):
    ready = tmp_path / "ready"
    code = ("import signal, time, sys; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
            "open(sys.argv[1], 'w').write('x'); time.sleep(60)")
    proc = spawn([sys.executable, "-c", code, str(ready)])
    _wait_file(ready)
    start = time.monotonic()
    stop_groups([proc], grace_s=0.5)
    assert proc.returncode == -9 and time.monotonic() - start < 5.0


def test_that_a_parent_killed_by_sigkill_takes_its_children_with_it(tmp_path):
    pids = tmp_path / "pids"
    parent = textwrap.dedent(f"""
        import os, signal, sys
        sys.path.insert(0, {REPO!r})
        from mavreact.processes import spawn
        child = spawn([sys.executable, "-c", "import time; time.sleep(60)"])
        open(sys.argv[1], "w").write(str(child.pid))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    out = subprocess.run([sys.executable, "-c", parent, str(pids)], timeout=30)
    assert out.returncode == -9
    child = int(_wait_file(pids))
    assert _wait_gone(child, 10.0), "the child outlived its SIGKILLed parent"

"""The dashboard yields the CPU to the vehicles' control loops.

A vehicle's exchange with its simulator is due every 4 ms; the dashboard draws the screen in
one piece (rich renders it in a single call, 2-5 ms), and while it holds a CPU the simulator or
controller that wakes on that CPU waits for it: measured with ``perf sched`` on a 12-vehicle
fleet, the dashboard caused most of the vehicles' scheduling delays over 1.5 ms, and those
delays are the fleet's late control steps (docs/performance.md, Fleets).

So the dashboard lowers its own scheduling priority (``nice``), as a viewer should beside an
autopilot (PX4 runs its logger and MAVLink streams below its control tasks). On Linux with
autogroups (``/proc/sys/kernel/sched_autogroup_enabled``, on in most distributions) the
scheduler shares the CPU between sessions first, and a process's nice value orders it only
within its own session: the dashboard then also lowers its session's autogroup
(``/proc/self/autogroup``, a write any user may make to lower a priority). A session of its own
(a launcher's child, ``setsid``) is lowered for good. A session it shares is lowered only for a
terminal's user (``share_session``: the dashboard on a terminal, started from that terminal's
shell) and put back when it exits; a marker in the temporary directory names the process that
lowered it and the value before, so that a dashboard killed before it could put it back
(SIGKILL) is mended by the next ``yield_cpu`` in that session (the next dashboard, whatever
its ``--nice``, or real-time ``fly`` started from that terminal); a marker is trusted only as
a regular file of this user's that puts back a value between 0 and the one it set. Without a
terminal in a session it shares (a script, a test run, CI) nothing is lowered, the process
neither: a run killed before its exit would leave every other process of that session at the
lowered priority, and on a kernel without autogroups a nice value is machine-wide, so a
script's ``--duration`` dashboard at the lowest priority on a busy machine would not start
within its duration.

The default is 10, not the lowest (19): a process at 19 weighs 15 against a vehicle's 1024 and
gets next to nothing while the machine is busy (its start-up alone, about a second of CPU, took
over 30 s beside a test run), while 10 (weight 110) took most of the waiting off the vehicles:
at 20 vehicles they waited 119, 57 and 40 ms in 6 s behind a dashboard at 0, 10 and 19, and
201, 107 and 138 ms behind everything (docs/performance.md, Fleets).
"""
from __future__ import annotations

import errno
import json
import os
import re
import stat
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

DEFAULT_NICE = 10  # well below the vehicles, not starved by a busy machine (module doc; 0 keeps the priority)
MAX_NICE = 19
AUTOGROUP = Path("/proc/self/autogroup")
# the kernel takes one unprivileged autogroup change per 100 ms machine-wide (EAGAIN meanwhile)
AUTOGROUP_RETRY_S = 0.5
BOOT_ID = Path("/proc/sys/kernel/random/boot_id")


def read_autogroup(path: Path = AUTOGROUP) -> tuple[int, int] | None:
    """This session's autogroup (number, niceness) ("/autogroup-123 nice 0" -> (123, 0)), or
    None without autogroups."""
    try:
        m = re.search(r"autogroup-(\d+)\s+nice\s+(-?\d+)", path.read_text())
    except OSError:
        return None
    return (int(m.group(1)), int(m.group(2))) if m else None


def autogroup_nice(path: Path = AUTOGROUP) -> int | None:
    """This session's autogroup niceness, or None without autogroups."""
    group = read_autogroup(path)
    return None if group is None else group[1]


def set_autogroup_nice(nice: int, path: Path = AUTOGROUP, retry_s: float = AUTOGROUP_RETRY_S) -> bool:
    """Set this session's autogroup niceness; False when the kernel refuses it."""
    deadline = time.monotonic() + retry_s
    while True:
        try:
            path.write_text(str(nice))
            return True
        except OSError as exc:
            if exc.errno != errno.EAGAIN or time.monotonic() >= deadline:
                return False
        time.sleep(0.02)


def yield_cpu(nice: int, share_session: bool = False) -> Callable[[], None]:
    """When this process leads its own session, or ``share_session``: lower it (and its threads
    made from now on) to niceness ``nice`` (0..19) and, with autogroups, its session to at least
    as much (see the module doc); otherwise change nothing. First, whatever ``nice``, a session
    left lowered by a dashboard that died before putting it back is put back. Returns what puts a
    shared session back (call it at exit). Never raises: a refusal leaves the priority as it was."""
    mend_abandoned()
    if nice <= 0:
        return _nothing
    own = _leads_its_session()
    if not (own or share_session):
        return _nothing
    try:
        if os.getpriority(os.PRIO_PROCESS, 0) < nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
    except (AttributeError, OSError):
        pass
    before = autogroup_nice()
    if before is None or before >= nice or not set_autogroup_nice(nice):
        return _nothing
    if own:
        return _nothing
    marker = _marker_path()
    _write_marker(marker, {"boot": _boot_id(), "pid": os.getpid(), "ours": nice, "before": before})
    return lambda: _restore(nice, before, marker)


def mend_abandoned() -> bool:
    """Put this session's autogroup back to the value a dead dashboard found, when that dashboard
    lowered it (its marker) and it is still at the value it set; True when it did."""
    marker = _marker_path()
    if marker is None:
        return False
    try:
        st = os.lstat(marker)
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.getuid():
            return False  # not one of ours: someone else's file in a shared temporary directory
        m = json.loads(marker.read_text())
        pid, ours, before, boot = int(m["pid"]), int(m["ours"]), int(m["before"]), str(m["boot"])
    except (OSError, ValueError, KeyError, TypeError):
        return False
    this_boot = boot == _boot_id()
    if this_boot and _alive(pid):
        return False  # its dashboard is still running, and puts it back itself
    _remove(marker)
    if not (this_boot and 0 <= before < ours <= MAX_NICE):
        return False
    return autogroup_nice() == ours and set_autogroup_nice(before)


def _marker_path() -> Path | None:
    group = read_autogroup()
    if group is None:
        return None
    return Path(tempfile.gettempdir()) / f"mavreact-autogroup-{os.getuid()}-{group[0]}.json"


def _write_marker(path: Path | None, content: dict) -> None:
    """``content`` at ``path``, whole or not at all, through a new file of a random name (never
    one that someone could have put a link at beforehand)."""
    if path is None:
        return
    try:
        fd, tmp = tempfile.mkstemp(prefix=f"{path.name}.", dir=path.parent)
    except OSError:
        return
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(content))
        os.replace(tmp, path)  # a link at ``path`` is replaced, not followed
    except OSError:
        _remove(Path(tmp))


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


def _boot_id() -> str:
    try:
        return BOOT_ID.read_text().strip()
    except OSError:
        return ""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: someone else's process
        return True
    return True


def _leads_its_session() -> bool:
    try:
        return os.getsid(0) == os.getpid()
    except (AttributeError, OSError):
        return False


def _restore(ours: int, before: int, marker: Path | None) -> None:
    if marker is not None:
        _remove(marker)
    if autogroup_nice() == ours:  # nobody else has changed it since
        set_autogroup_nice(before)


def _nothing() -> None:
    pass

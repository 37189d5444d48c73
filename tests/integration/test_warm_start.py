"""Warm starts (``mavreact.warm``): a ``python -m mavreact`` child forked from the warm start
server, or by a warm-started process, is the process a spawned one is (its session,
signal dispositions, descriptors, command line, directory, log, exit on SIGTERM), and nothing
the server forked outlives the process that started the server, even killed by SIGKILL."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from conftest import REPO

from mavreact import warm
from mavreact.processes import spawn, stop_groups, wait_for_line

pytestmark = pytest.mark.integration


def status_fields(pid: int) -> dict:
    out = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        out[key] = value.strip()
    return out


def stat(pid: int) -> list[str]:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()


def alive(pid: int) -> bool:
    try:
        return stat(pid)[0] != "Z"
    except OSError:
        return False


def fd_kinds(pid: int, log: Path) -> list[str]:
    """What each descriptor of ``pid`` is: "0:/dev/null", "1:LOG", a socket's kind, ..."""
    kinds = []
    for n in sorted(os.listdir(f"/proc/{pid}/fd"), key=int):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{n}")
        except OSError:
            continue
        if target == str(log):
            target = "LOG"
        kinds.append(f"{n}:{target.split(':[')[0]}" if ":[" in target else f"{n}:{target}")
    return kinds


def observed(proc, log: Path) -> dict:
    pid = proc.pid
    wait_for_line(proc, log, "listening on", timeout_s=60)
    fields = status_fields(pid)
    s = stat(pid)
    return {"session": int(s[3]), "group": int(s[2]), "pid": pid,
            "signals": {k: fields[k] for k in ("SigIgn", "SigCgt", "SigBlk")},
            "cmdline": Path(f"/proc/{pid}/cmdline").read_bytes().rstrip(b"\0").split(b"\0"),
            "cwd": os.readlink(f"/proc/{pid}/cwd"), "fds": fd_kinds(pid, log),
            "affinity": sorted(os.sched_getaffinity(pid))}


class Nested:
    """A process made warm (``warm.install``) that ``processes.spawn``s ``mavreact ARGS`` (so forks
    it), says the child's pid and what it got, and on a line on its stdin waits for the child
    and says its exit status: ``pid`` and ``wait`` are the child's."""

    SCRIPT = textwrap.dedent("""
        import sys
        from mavreact import warm
        from mavreact.processes import spawn
        warm.install()  # as in every forked child
        p = spawn([sys.executable, "-m", "mavreact", *sys.argv[3:]], log=sys.argv[1], cwd=sys.argv[2])
        print(type(p).__name__, p.pid, flush=True)
        sys.stdin.readline()
        print(p.wait(), flush=True)
    """)

    def __init__(self, args: list[str], log: Path, env: dict, cwd: Path) -> None:
        self.helper = subprocess.Popen([sys.executable, "-c", self.SCRIPT, str(log), str(cwd), *args], env=env,
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=REPO)
        kind, pid = self.helper.stdout.readline().split()
        assert kind == "ForkedProcess"
        self.pid = int(pid)
        self.returncode = None

    def poll(self):
        return self.returncode if self.returncode is not None else (None if alive(self.pid) else -1)

    def wait(self, timeout=None):
        if self.returncode is None:
            self.helper.stdin.write("\n")
            self.helper.stdin.flush()
            self.returncode = int(self.helper.stdout.readline())
            self.helper.wait(timeout=10)
        return self.returncode


def sitl_args(instance: int, tmp: Path) -> list[str]:
    return ["sitl", "--instance", str(instance), "--speed", "max", "--truth-csv", str(tmp / f"truth-{instance}.csv")]


def test_that_a_warm_child_is_the_process_a_spawned_one_is(tmp_path, instance):
    """The same simulator started three ways: spawned (``python -m mavreact sitl``), forked by
    the warm server, forked by ``processes.spawn`` in a warm process: the same session
    and group of its own, signal dispositions, descriptors, command line, directory; the same
    exit on SIGTERM and the same last log line."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    work = tmp_path / "work"
    work.mkdir()
    server = warm.WarmServer(env=env)
    try:
        assert server.failed == []  # every module of PRELOAD imports
        seen, codes, tails = {}, {}, {}
        for how, i in (("spawned", instance), ("server", instance), ("nested", instance)):
            log = tmp_path / f"{how}.log"
            args = sitl_args(i, tmp_path)
            if how == "spawned":
                proc = spawn([sys.executable, "-m", "mavreact", *args], log=log, env=env, cwd=work)
            elif how == "server":
                proc = server.spawn(args, log=log, env=env, cwd=work)
                assert isinstance(proc, warm.ServedProcess)
            else:  # as fly starts its simulator: from a one-thread warm process
                proc = Nested(args, log, env, work)
            try:
                seen[how] = observed(proc, log)
                os.kill(proc.pid, signal.SIGTERM)
                codes[how] = proc.wait(timeout=20)
            finally:
                stop_groups([proc])
            tails[how] = log.read_text().strip().splitlines()[-1]
        for how, o in seen.items():
            assert o["session"] == o["group"] == o["pid"], (how, o)
        first = {k: v for k, v in seen["spawned"].items() if k not in ("session", "group", "pid")}
        assert {k: v for k, v in seen["server"].items() if k not in ("session", "group", "pid")} == first
        # forked from a process with files of its own (fly's): those are /dev/null in the child
        nested = {k: v for k, v in seen["nested"].items() if k not in ("session", "group", "pid", "fds")}
        assert nested == {k: v for k, v in first.items() if k != "fds"}
        kinds = [f.split(":", 1)[1] for f in seen["nested"]["fds"] if f[0] > "2" or len(f.split(":")[0]) > 1]
        assert [k for k in kinds if k != "/dev/null"] == [f.split(":", 1)[1] for f in first["fds"][3:]]
        assert codes["server"] == codes["nested"] == codes["spawned"], codes
        assert tails["server"] == tails["nested"] == tails["spawned"], tails
    finally:
        server.close()


def test_that_a_warm_child_keeps_its_log_and_its_cpu(tmp_path, instance):
    """``append=False`` truncates the log, ``cpu`` pins the child from birth; its exit status
    (2 for a bad argument, with its one line) comes back through the server."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    server = warm.WarmServer(env=env)
    try:
        log = tmp_path / "child.log"
        log.write_text("old line\n")
        cpu = sorted(os.sched_getaffinity(0))[-1]
        proc = server.spawn(sitl_args(instance, tmp_path), log=log, append=False, env=env, cwd=tmp_path, cpu=cpu)
        try:
            wait_for_line(proc, log, "listening on", timeout_s=60)
            assert sorted(os.sched_getaffinity(proc.pid)) == [cpu]
            assert "old line" not in log.read_text()
        finally:
            stop_groups([proc])
        bad = server.spawn(["sitl", "--speed", "nope"], log=tmp_path / "bad.log", env=env, cwd=tmp_path)
        assert bad.wait(timeout=20) == 2
        assert "--speed" in (tmp_path / "bad.log").read_text()
    finally:
        server.close()


def test_that_nothing_the_server_forked_outlives_its_client_killed_by_sigkill(tmp_path, instance):
    """A client (a campaign worker) starts a server, which forks a simulator; the client is
    SIGKILLed: the server sees its stdin close, stops the simulator and exits."""
    client = textwrap.dedent(f"""
        import os, sys, time
        from mavreact import warm
        s = warm.server()
        p = s.spawn({sitl_args(instance, tmp_path)!r}, log={str(tmp_path / 'sitl.log')!r})
        print(s.pid, p.pid, flush=True)
        time.sleep(600)
    """)
    proc = subprocess.Popen([sys.executable, "-c", client], stdout=subprocess.PIPE, text=True, cwd=REPO,
                            env=dict(os.environ, PYTHONPATH=str(REPO)), start_new_session=True)
    try:
        server_pid, child_pid = (int(w) for w in proc.stdout.readline().split())
        deadline = time.monotonic() + 60
        log = tmp_path / "sitl.log"
        while "listening on" not in (log.read_text() if log.exists() else "") and time.monotonic() < deadline:
            time.sleep(0.05)
        assert alive(server_pid) and alive(child_pid)
        assert b"mavreact\0sitl" in Path(f"/proc/{child_pid}/cmdline").read_bytes()  # ps shows what it runs
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + warm.STOP_GRACE_S + 10
        while (alive(server_pid) or alive(child_pid)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not alive(child_pid) and not alive(server_pid)
        assert "sitl instance" in (tmp_path / "sitl.log").read_text()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_that_a_child_of_a_dead_server_is_reported_gone(tmp_path, instance):
    """The server killed under a running child: the child is stopped with it (PR_SET_PDEATHSIG),
    ``wait`` returns, and the next ``server()`` starts a new one."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    server = warm.WarmServer(env=env)
    try:
        log = tmp_path / "sitl.log"
        proc = server.spawn(sitl_args(instance, tmp_path), log=log, env=env)
        wait_for_line(proc, log, "listening on", timeout_s=60)
        os.kill(server.pid, signal.SIGKILL)
        assert proc.wait(timeout=20) is not None
        assert not alive(proc.pid)
        with pytest.raises(warm.ServerGone):
            server.spawn(sitl_args(instance, tmp_path), log=log, env=env)
    finally:
        server.close()


HOP = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
       "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1\n"
       "2\t0\t3\t16\t0\t0\t0\t0\t47.3977690\t8.545594\t3\t1\n"
       "3\t0\t3\t21\t0\t0\t0\t0\t47.3977690\t8.545594\t0\t1\n")


@pytest.mark.slow
def test_that_warm_and_cold_campaigns_fly_the_same_flights(tmp_path):
    """The same two runs warm (the default) and ``--cold``: the same table (every column but the
    wall time, the attempts and the host), and the warm runs' simulator and controller were forked
    (their logs say which modules they imported after the fork: none of note)."""
    import csv

    from mavreact.campaign.table import DETERMINISTIC

    (tmp_path / "hop.waypoints").write_text(HOP)
    spec = tmp_path / "spec.toml"
    spec.write_text('name = "warm-cold"\n[axes]\nmissions = ["hop.waypoints"]\ncontrollers = ["reactive", "se3"]\n'
                    'estimators = ["truth"]\nsensors = ["ideal"]\nseeds = 1\n[flight]\ntimeout_s = 240\n')
    tables = {}
    for how in ("warm", "cold"):
        r = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec), "--out", str(tmp_path / how),
                            "--workers", "1"] + (["--cold"] if how == "cold" else []), cwd=REPO, capture_output=True,
                           text=True, timeout=280, env=dict(os.environ, PYTHONPATH=str(REPO), MAVREACT_WARM_AUDIT="1"))
        assert r.returncode == 0, r.stderr[-3000:]
        with open(tmp_path / how / "runs.csv", newline="") as f:
            tables[how] = list(csv.DictReader(f))
    warm_rows, cold_rows = tables["warm"], tables["cold"]
    assert [[r[c] for c in DETERMINISTIC] for r in warm_rows] == [[r[c] for c in DETERMINISTIC] for r in cold_rows]
    assert all(r["status"] == "complete" for r in warm_rows)
    assert "rms_error_m" in DETERMINISTIC  # every metric, to the last digit (the sim-time gate, fly.gate)
    logs = sorted((tmp_path / "warm" / "runs").glob("*/flight/logs/*.log"))
    assert len(logs) == 4  # a simulator and a controller per run, with their own logs
    for log in logs:
        said = [ln for ln in log.read_text().splitlines() if ln.startswith("warm: ")]
        assert said and said[0].startswith("warm: ") and "numpy" not in said[0] and "pymavlink" not in said[0], log
    assert not list((tmp_path / "cold" / "runs").glob("*/flight/logs/*.log")) or not any(
        "warm: " in p.read_text() for p in (tmp_path / "cold" / "runs").glob("*/flight/logs/*.log"))

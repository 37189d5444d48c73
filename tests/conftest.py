"""Shared fixtures: collision-free instance numbers and real processes that always die."""
from __future__ import annotations

import ctypes  # noqa: F401 - imported here, so a child's die_with_parent imports nothing after the fork
import os
import random
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from mavreact.bench.ports import port_free
from mavreact.processes import die_with_parent

# Property tests assert results, not speed: on a loaded 2-core machine (CI) a first example can
# take longer than Hypothesis' default 200 ms deadline, which would fail a correct test.
settings.register_profile("mavreact", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("mavreact")

REPO = Path(__file__).resolve().parent.parent


def instance_ports(i: int) -> dict:
    """The contract ports of vehicle instance ``i`` (docs/architecture.md)."""
    return {"sim_tcp": 4560 + i, "gcs_udp": 18570 + i, "api_udp": 14580 + i, "api_peer_udp": 14540 + i}


_used: set[int] = set()
_held: list = []  # (instance, lock file) of this process's instances, open (so locked) until released


@pytest.fixture(autouse=True)
def _instances_back_after_the_test():
    """The instances a test (or its function-scoped fixtures) allocated go back to the pool when
    it ends, after its processes are stopped (this fixture is set up first, so torn down last);
    those of module-scoped fixtures, allocated before, stay. Without it the suite's tests take
    the 230 instances and their contiguous blocks one by one until a fleet test finds none."""
    mark = len(_held)
    yield
    while len(_held) > mark:
        i, f = _held.pop()
        _used.discard(i)
        f.close()


def _reserve(i: int) -> bool:
    """Take instance ``i`` for this process across every process on the machine (pytest-xdist
    workers, parallel runs, a campaign's flights): the product's machine-wide lock
    (``mavreact.instances``), held until exit. A port probe alone races: two workers can both
    find ``i`` free before either binds it."""
    from mavreact.instances import try_lock

    f = try_lock(i)
    if f is None:
        return False
    _held.append((i, f))
    return True


def allocate_instance(count: int = 1) -> int:
    """A first instance number ``i`` such that instances i..i+count-1 have all their ports
    free and reserved for this process (``_reserve``). Random in [20, 250 - count) so that the sysid
    1+i fits its byte; from 20 up the API peer port 14540+i never hits QGC's 14550."""
    rng = random.Random(os.getpid() ^ time.monotonic_ns())
    for _ in range(500):
        i = rng.randrange(20, 250 - count)
        block = range(i, i + count)
        if any(j in _used for j in block):
            continue
        ok = all(
            port_free(instance_ports(j)["sim_tcp"], socket.SOCK_STREAM)
            and port_free(instance_ports(j)["gcs_udp"], socket.SOCK_DGRAM)
            and port_free(instance_ports(j)["api_udp"], socket.SOCK_DGRAM)
            and port_free(instance_ports(j)["api_peer_udp"], socket.SOCK_DGRAM)
            for j in block
        )
        if ok and all(_reserve(j) for j in block):
            _used.update(block)
            return i
    raise RuntimeError("no free instance block found")


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def free_tcp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Processes:
    """Starts real processes in their own process groups and kills them all at teardown."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []

    def start(self, *args: str, name: str | None = None, env: dict | None = None, **kw) -> subprocess.Popen:
        name = name or Path(args[0]).name
        log = open(self.tmp / f"{name}-{len(self.procs)}.log", "wb")
        full_env = dict(os.environ, PYTHONUNBUFFERED="1", **(env or {}))
        # a test run that is killed (a timeout, ^C twice) leaves no lockstep pair spinning at --speed max
        p = subprocess.Popen(list(args), stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                             env=full_env, cwd=kw.pop("cwd", REPO), preexec_fn=kw.pop("preexec_fn", die_with_parent),
                             **kw)
        p.log_path = log.name  # type: ignore[attr-defined]
        self.procs.append(p)
        return p

    def mavreact(self, *args: str, **kw) -> subprocess.Popen:
        return self.start(sys.executable, "-m", "mavreact", *args, name=f"mavreact-{args[0]}", **kw)

    def log(self, p: subprocess.Popen) -> str:
        return Path(p.log_path).read_text(errors="replace")  # type: ignore[attr-defined]

    def stop_all(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + 5
        for p in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()


# The longest test files, longest first (seconds of a worker, --durations of a whole run): with
# --dist loadfile a file goes to one worker, and pytest-xdist hands files out in the order
# collected (--no-loadscope-reorder: its own reorder puts the files of most tests first, which
# left the long one-test flights for the end, one worker flying one of them while the other had
# nothing left). Longest first, then the other integration files, then the unit files: the run
# ends on short files and the two workers end together. A file not listed is only placed later.
LONGEST_FIRST = tuple(f"{folder}/test_{name}.py" for folder, name in (
    ("integration", "campaign_cluster"), ("integration", "fly"), ("unit/estimation", "bad_vertical_accel_false_alarms"),
    ("integration", "mavsdk_modes"), ("integration", "cli_sweep"), ("integration", "sim_link_carrier"),
    ("integration", "fly_payload_missions"), ("integration", "mavsdk_survey"), ("integration", "lossy_upload"),
    ("integration", "restart_storage"), ("integration", "weather_failures"), ("integration", "bus_mission"),
    ("integration", "up_supervision"), ("integration", "cli_bad_input"), ("integration", "return_flight"),
    ("integration", "fence_cli"), ("integration", "fleet_identity_controller"), ("integration", "warm_start"),
    ("integration", "no_tracebacks"), ("unit/control", "integral"), ("integration", "bad_input_sweep"),
    ("integration", "geofence_flight"), ("integration", "restart_estimate"), ("integration", "fly_determinism"),
    ("integration", "roa_cluster"), ("integration", "frozen_gps_flight"), ("integration", "onboard_log"),
    ("integration", "motor_failure_flight"),
))


def _file_rank(item) -> tuple[int, int]:
    path = Path(str(item.fspath)).resolve()
    try:
        name = path.relative_to(REPO / "tests").as_posix()
    except ValueError:
        return (3, 0)
    if name in LONGEST_FIRST:
        return (0, LONGEST_FIRST.index(name))
    return (1 if name.startswith("integration/") else 2, 0)


def pytest_collection_modifyitems(config, items):
    """A test that starts real processes runs again, up to twice, if it fails: on a 2-core
    machine its wall-clock waits (telemetry on the wall clock, MAVSDK's own timeouts) can miss
    under load. A real regression fails all three runs; unit tests run once. The files run in
    ``LONGEST_FIRST`` order (a stable sort: the tests of a file keep theirs)."""
    for item in items:
        if item.get_closest_marker("integration") is not None:
            item.add_marker(pytest.mark.flaky(reruns=2, reruns_delay=1))
    items.sort(key=_file_rank)


_RERUN_REASONS: list[tuple[str, str]] = []  # (test, the last lines of its failure), in this (controller) process


def pytest_runtest_logreport(report):
    """Keep why a test failed before it was rerun: pytest-rerunfailures' summary names the test only."""
    if report.outcome == "rerun":
        lines = [line for line in (report.longreprtext or "").splitlines() if line.strip()]
        _RERUN_REASONS.append((report.nodeid, "\n".join(lines[-10:])))


def pytest_terminal_summary(terminalreporter):
    if _RERUN_REASONS:
        terminalreporter.section("why tests were rerun (the last lines of each failure)")
        for nodeid, reason in _RERUN_REASONS:
            terminalreporter.write_line(f"{nodeid}:")
            for line in reason.splitlines():
                terminalreporter.write_line(f"    {line}")


@pytest.fixture
def processes(tmp_path):
    procs = Processes(tmp_path)
    yield procs
    procs.stop_all()


@pytest.fixture
def instance() -> int:
    return allocate_instance(1)

"""``mavreact campaign`` on a real Dask cluster: a ``dask scheduler`` and two ``dask worker``
processes on loopback, an 8-run campaign, one worker SIGKILLed while it flies a run: every run
completes (the killed one flown again elsewhere), no process of the killed worker (its warm
start server, the flight it forked, that flight's simulator and controller) outlives it, the
table equals the one of a single-worker campaign of the same spec, and a campaign run again on
the finished directory flies nothing."""
from __future__ import annotations

import csv
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, free_tcp_port

from mavreact.campaign.table import DETERMINISTIC

pytestmark = [pytest.mark.integration, pytest.mark.slow]

# a short hop: take off to 3 m, 3 m north, land (about 14 s of sim time)
HOP = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
       "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1\n"
       "2\t0\t3\t16\t0\t0\t0\t0\t47.3977690\t8.545594\t3\t1\n"
       "3\t0\t3\t21\t0\t0\t0\t0\t47.3977690\t8.545594\t0\t1\n")
SPEC = """name = "cluster-test"
[axes]
missions = ["hop.waypoints"]
controllers = ["reactive", "se3"]
estimators = ["truth"]
sensors = ["ideal"]
seeds = 4
[flight]
timeout_s = 240
keep = "summary"
"""
RUNS = 8  # a run for w1 to be killed in, with runs on both sides of it: 12 flew the same checks longer


def wait_port(port: int, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"nothing listens on {port} after {timeout_s} s")


def table(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def processes_mentioning(text: str) -> list[str]:
    """Command lines of the live processes (not zombies) whose arguments hold ``text``."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if text in cmd and state != "Z":
            found.append(cmd)
    return found


def descendants(pid: int) -> set[tuple[int, str]]:
    """(pid, start time) of every live process below ``pid`` (sessions of their own included)."""
    parent = {}
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parent[int(p)] = (int(fields[1]), fields[19])
    found, todo = set(), [pid]
    while todo:
        top = todo.pop()
        for child, (ppid, start) in parent.items():
            if ppid == top:
                found.add((child, start))
                todo.append(child)
    return found


def still_alive(procs: set[tuple[int, str]]) -> list[str]:
    """The command lines of those of ``procs`` (pid, start time) that are still alive."""
    out = []
    for pid, start in procs:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
        if fields[19] == start and fields[0] != "Z":
            out.append(f"{pid}: {cmd[:200]}")
    return out


def results_in(out: Path) -> int:
    d = out / "results"
    return len(list(d.glob("*.json"))) if d.is_dir() else 0


@pytest.mark.timeout(600)  # 16 flights and one flown again, on a loaded 2-core machine
def test_that_a_campaign_survives_a_killed_worker_and_matches_one_worker(tmp_path, processes):
    from distributed import Client

    (tmp_path / "hop.waypoints").write_text(HOP)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    port = free_tcp_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {"PYTHONPATH": str(REPO)}
    processes.start(sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                    "--no-dashboard", name="dask-scheduler", env=env)
    wait_port(port)
    workers = {name: processes.start(sys.executable, "-m", "dask", "worker", address, "--nthreads", "1",
                                     "--nworkers", "1", "--no-dashboard", "--name", name, name=f"dask-{name}", env=env)
               for name in ("w1", "w2")}
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=90)

        two, one = tmp_path / "two", tmp_path / "one"
        t0 = time.monotonic()
        camp = processes.mavreact("campaign", str(spec), "--out", str(two), "--scheduler", address)
        # the single-worker campaign meanwhile (its own local cluster): the two cores kept busy
        solo = processes.mavreact("campaign", str(spec), "--out", str(one), "--workers", "1")
        # wait until w1 flies a run with runs still to come, then SIGKILL it (nanny, worker and all)
        victim_keys: list[str] = []
        tree: set = set()
        deadline = time.monotonic() + 150
        while time.monotonic() < deadline and camp.poll() is None:
            info = client.scheduler_info(n_workers=-1)["workers"]
            w1 = next((a for a, w in info.items() if w.get("name") == "w1"), None)
            busy = client.processing().get(w1, ()) if w1 else ()
            flying = [k for k in busy if (two / "runs" / str(k).removeprefix("campaign-") / "fly.log").exists()]
            tree = descendants(workers["w1"].pid) if flying else set()  # nanny, worker, warm server, fly...
            lines = " ".join(still_alive(tree))
            if flying and 1 <= results_in(two) <= RUNS - 2 and "mavreact sitl" in lines and "mavreact controller" in lines:
                victim_keys = [str(k).removeprefix("campaign-") for k in flying]
                os.killpg(workers["w1"].pid, signal.SIGKILL)
                break
            time.sleep(0.2)
        assert victim_keys, f"w1 never flew a run mid-campaign: {processes.log(camp)[-2000:]}"
        deadline = time.monotonic() + 20  # the server's stop: SIGTERM, 5 s, SIGKILL
        while still_alive(tree) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert still_alive(tree) == [], "the SIGKILLed worker left processes behind"
        assert camp.wait(timeout=240) == 0, processes.log(camp)[-3000:]
        two_s = time.monotonic() - t0
    rows = table(two / "runs.csv")
    assert len(rows) == RUNS
    assert all(r["status"] == "complete" for r in rows), [(r["index"], r["reason"]) for r in rows]
    attempts = {r["run_id"]: r["attempts"] for r in rows}
    assert all(attempts[k] == "2" for k in victim_keys), attempts  # the killed worker's run, flown again on w2
    assert processes_mentioning(str(two)) == []  # the killed worker's flight stopped with it
    assert (two / "runs.parquet").is_file() and "Worst runs" in (two / "report.md").read_text()

    assert solo.wait(timeout=300) == 0, processes.log(solo)[-3000:]
    all_s = time.monotonic() - t0
    alone = table(one / "runs.csv")
    # every column but the wall time, the attempts and the host: the metrics to the last digit
    assert [[r[c] for c in DETERMINISTIC] for r in alone] == [[r[c] for c in DETERMINISTIC] for r in rows]
    assert {"rms_error_m", "max_error_m", "duration_s", "rotor_energy_j", "sim_time_s"} <= set(DETERMINISTIC)

    before = {p.name: p.stat().st_mtime_ns for p in (two / "results").iterdir()}
    again = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec), "--out", str(two)], cwd=REPO,
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 0, again.stderr
    assert f"{RUNS} runs: {RUNS} complete" in again.stdout and "0 flown now" in again.stdout
    assert {p.name: p.stat().st_mtime_ns for p in (two / "results").iterdir()} == before
    assert table(two / "runs.csv") == rows
    print(f"two workers with one killed: {two_s:.1f} s for {RUNS} runs; with the single worker's: {all_s:.1f} s")


EKF_SPEC = """name = "workers-test"
[axes]
missions = ["hop.waypoints"]
controllers = ["reactive"]
estimators = ["ekf"]
sensors = ["realistic"]
seeds = 2
faults = ["", "3:motor:1:thrust:90"]
params = [{RCT_KP = 2.5}]
[flight]
timeout_s = 240
keep = "summary"
"""


@pytest.mark.timeout(600)
def test_that_one_worker_and_two_give_the_same_table_on_the_ekf_with_faults(tmp_path):
    """The sensor noise of each seed, a parameter and a fault at its sim time: bit-equal tables."""
    (tmp_path / "hop.waypoints").write_text(HOP)
    spec = tmp_path / "spec.toml"
    spec.write_text(EKF_SPEC)
    tables = {}
    for workers in ("1", "2"):
        r = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec), "--out", str(tmp_path / workers),
                            "--workers", workers], cwd=REPO, capture_output=True, text=True, timeout=500,
                           env=dict(os.environ, PYTHONPATH=str(REPO)))
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        tables[workers] = table(tmp_path / workers / "runs.csv")
    one, two = tables["1"], tables["2"]
    assert len(one) == 4 and all(r["status"] == "complete" for r in one), [r["reason"] for r in one]
    assert [[r[c] for c in DETERMINISTIC] for r in one] == [[r[c] for c in DETERMINISTIC] for r in two]
    assert one[0]["rms_error_m"] != one[1]["rms_error_m"]  # the seeds' noise differs: the check means something


def spec_with(tmp_path: Path, missions: list[str], seeds: int = 1) -> Path:
    (tmp_path / "hop.waypoints").write_text(HOP)
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('missions = ["hop.waypoints"]', f"missions = {missions!r}".replace("'", '"'))
                    .replace("seeds = 4", f"seeds = {seeds}").replace('controllers = ["reactive", "se3"]',
                                                                      'controllers = ["reactive"]'))
    return spec


def test_that_a_run_that_cannot_fly_is_tried_twice_recorded_and_the_campaign_goes_on(tmp_path):
    from mavreact.campaign.engine import run_campaign
    from mavreact.campaign.spec import load_spec

    (tmp_path / "gone.waypoints").write_text(HOP)
    spec = load_spec(spec_with(tmp_path, ["gone.waypoints", "hop.waypoints"]))
    (tmp_path / "gone.waypoints").unlink()  # checked, then taken away: fly refuses it
    rows, tally = run_campaign(spec, tmp_path / "out", workers=1)
    assert [r["status"] for r in rows] == ["error", "complete"]
    assert "fly exited with code 2 before flying" in rows[0]["reason"] and "gone.waypoints" in rows[0]["reason"]
    assert rows[0]["attempts"] == 2 and rows[1]["attempts"] == 1
    assert (tally.done, tally.failed) == (2, 1)


@pytest.mark.parametrize("how", ["sigterm", "ctrl-c"])
def test_that_a_stop_signal_stops_the_campaign_and_keeps_what_was_done(tmp_path, processes, how):
    """SIGTERM to the campaign, or SIGINT to its whole process group as a terminal's Ctrl-C
    sends it (the Dask workers get it too): one line, no traceback, what was done kept."""
    spec = spec_with(tmp_path, ["hop.waypoints"], seeds=4)
    out = tmp_path / "out"
    camp = processes.mavreact("campaign", str(spec), "--out", str(out), "--workers", "1")
    deadline = time.monotonic() + 120
    while results_in(out) < 1 and time.monotonic() < deadline and camp.poll() is None:
        time.sleep(0.1)
    assert results_in(out) >= 1, processes.log(camp)[-2000:]
    t0 = time.monotonic()
    if how == "sigterm":
        os.kill(camp.pid, signal.SIGTERM)
    else:
        os.killpg(camp.pid, signal.SIGINT)
    assert camp.wait(timeout=60) == (143 if how == "sigterm" else 130), processes.log(camp)[-2000:]
    assert "Traceback" not in processes.log(camp), processes.log(camp)[-3000:]
    stop_s = time.monotonic() - t0
    kept = results_in(out)
    assert 1 <= kept < 4
    assert f"{kept} of 4 runs done are kept" in processes.log(camp)
    assert processes_mentioning(str(out)) == []  # workers and their flights stopped
    assert len(table(out / "runs.csv")) == kept
    rest = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec), "--out", str(out), "--workers",
                           "1"], cwd=REPO, capture_output=True, text=True, timeout=200)
    assert rest.returncode == 0, rest.stderr[-2000:]
    assert f"{4 - kept} flown now" in rest.stdout and f"{kept} already done" in rest.stdout
    assert [r["status"] for r in table(out / "runs.csv")] == ["complete"] * 4
    print(f"stopped in {stop_s:.1f} s")


def test_that_no_scheduler_at_the_address_is_one_line_and_nothing_flown(tmp_path):
    spec = spec_with(tmp_path, ["hop.waypoints"])
    r = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec), "--out", str(tmp_path / "out"),
                        "--scheduler", f"tcp://127.0.0.1:{free_tcp_port()}"], cwd=REPO, capture_output=True,
                       text=True, timeout=90)
    assert r.returncode == 1, r.stderr
    assert "no Dask scheduler answers there" in r.stderr and "Traceback" not in r.stderr
    assert results_in(tmp_path / "out") == 0

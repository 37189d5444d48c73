"""One run of a campaign, on whatever worker is given it: a real ``mavreact fly`` and its row.

:func:`fly_run` reserves a vehicle instance machine-wide (``mavreact.instances``: concurrent
runs of any campaign, worker or test on the machine never share a port), starts ``mavreact fly``
in its own process (its own session, stopped with the worker: ``processes.spawn``) at
``--speed max`` off the bus, waits for it, and reads the flight's ``summary.json`` (the report
``fly`` wrote, the same scoring as ``fly`` and ``compare``) into one flat row.

Warm (the default, ``warm=True``): ``fly`` and the simulator and controller it starts are
forked from this worker's warm start server (``mavreact.warm``), which has imported them once,
instead of three fresh interpreters each paying its imports; they are the same processes in
every other respect (sessions, signals, logs, sockets), with a new simulation each run. Cold:
``python -m mavreact fly`` afresh, as a user's ``fly``.

A flight that flew and failed (a stall, a failsafe) or crashed is a result (``status`` "failed"
or "crashed", with fly's reason). A run that could not be flown (fly exited without a report: a process that
did not start, a timeout, a signal) raises :class:`RunError`: the engine runs it again once, then
records it as an error.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from mavreact.instances import reserve, reserve_cpu
from mavreact.processes import spawn, stop_groups

from .spec import Run

# instances of campaign runs: above the test suite's [20, 250), and only those i with
# (i // 40) even: instance i sends its API link to 14540 + i, which is the API port 14580 + j of
# j = i - 40; with this rule j is never another campaign run
INSTANCE_LOW, INSTANCE_HIGH = 320, 2320
ITEMS_RE = re.compile(r"vehicle \d+: (\d+)/(\d+) items reached(?:, ([\d.]+) s sim)?")
SYSID_RE = re.compile(r"\bvehicle \d+: ")  # "vehicle 109: ": the sysid of the instance the run got
# the columns every row has, in this order (the table's columns)
COLUMNS = ("run_id", "index", "mission", "controller", "estimator", "sensors", "wind", "turbulence", "gusts", "faults",
           "params", "seed", "status", "completed",
           "reason", "items_reached", "items_total", "sim_time_s", "duration_s", "rms_error_m", "max_error_m",
           "final_error_m", "max_rate_rad_s", "time_rate_over_bound_s", "max_torque_nm", "time_saturated_s",
           "rotor_energy_j", "distance_flown_m", "touchdown_speed_m_s", "landing_error_m", "est_pos_err_m_rms", "failsafes",
           "warnings", "wall_s", "attempts", "host", "command")


ATTEMPTS = "attempts.txt"
# fly's exit status of a flight that flew (mavreact.fly.summary.Outcome): its row's status
STATUS = {0: "complete", 1: "failed", 3: "crashed"}


class RunError(RuntimeError):
    """The run could not be flown (the message says why)."""


def campaign_instance_ok(i: int) -> bool:
    return (i // 40) % 2 == 0


def run_dir(campaign_dir: Path, run: Run) -> Path:
    return Path(campaign_dir) / "runs" / run.run_id


def fly_run(run: Run, campaign_dir: str, timeout_s: float = 600.0, keep: str = "all", figures: bool = False,
            pin: bool = True, warm: bool = True) -> dict:
    """Fly ``run`` (see the module doc) into ``campaign_dir/runs/<run_id>/``; its row."""
    directory = run_dir(Path(campaign_dir), run)
    flight = directory / "flight"
    log = directory / "fly.log"
    shutil.rmtree(flight, ignore_errors=True)  # a run cut short before (a killed worker): afresh
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / ATTEMPTS, "a") as f:  # one line per attempt, wherever it runs
        f.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {os.uname().nodename} pid {os.getpid()}\n")
    t0 = time.monotonic()
    with reserve(1, INSTANCE_LOW, INSTANCE_HIGH, ok=campaign_instance_ok) as reservation:
        argv = [sys.executable, "-m", "mavreact", "fly", *run.fly_argv(), "--out", str(flight),
                "--instance", str(reservation.first)] + ([] if figures else ["--no-figures"])
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])  # the mavreact this worker runs, for the child too
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        proc = (start_warm if warm else spawn_pinned)(argv, pin, log=log, append=False, env=env, cwd=directory)
        try:
            code = proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise RunError(f"fly took more than {timeout_s:g} s wall (log {log})") from None
        finally:
            if proc.poll() is None:
                stop_groups([proc])
            lock = getattr(proc, "cpu_lock", None)
            if lock is not None:
                lock.close()
    wall_s = time.monotonic() - t0
    text = log.read_text(errors="replace") if log.exists() else ""
    summary_path = flight / "summary.json"
    if code not in STATUS or not summary_path.is_file() or "mission started" not in text:
        raise RunError(f"fly exited with code {code} before flying: {last_line(text)} (log {log})")
    row = row_from(run, json.loads(summary_path.read_text()), text, code, wall_s)
    row["failsafes"], row["warnings"] = vehicle_warnings(flight / "flight.tlog")
    row["attempts"] = attempts_of(Path(campaign_dir), run) or 1
    if keep == "summary":
        for p in flight.iterdir():
            if p.name != "summary.json":
                shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    return row


def spawn_pinned(argv: list[str], pin: bool, **options) -> subprocess.Popen:
    """``processes.spawn`` with, if ``pin`` and a CPU of this machine is free of other flights
    (``instances.reserve_cpu``), the child and all it starts pinned to that CPU from birth (the
    calling thread's affinity is inherited across fork; it is set back at once). The CPU stays
    taken while the child runs."""
    taken = reserve_cpu() if pin else None
    if taken is None:
        return spawn(argv, **options)
    cpu, lock = taken
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})  # this thread only (Linux): the child is forked from it
    try:
        proc = spawn(argv, **options)
    finally:
        os.sched_setaffinity(0, before)
    proc.cpu_lock = lock  # type: ignore[attr-defined]  # dropped with the Popen, after the wait
    return proc


def start_warm(argv: list[str], pin: bool, *, log: Path, append: bool, env: dict, cwd: Path):
    """``argv`` (``python -m mavreact fly ...``) forked by this worker's warm start server
    (started the first time, or again if it has exited), pinned as :func:`spawn_pinned` pins."""
    from mavreact import warm
    try:
        server = warm.server()
    except warm.ServerGone as exc:
        raise RunError(str(exc)) from None
    taken = reserve_cpu() if pin else None
    try:
        proc = server.spawn(argv[3:], log=log, append=append, env=env, cwd=cwd,
                            cpu=None if taken is None else taken[0])
    except warm.ServerGone as exc:
        if taken is not None:
            taken[1].close()
        raise RunError(str(exc)) from None
    proc.cpu_lock = None if taken is None else taken[1]  # type: ignore[attr-defined]
    return proc


def attempts_of(campaign_dir: Path, run: Run) -> int:
    """How many times ``run`` has been started (its ``attempts.txt``), 0 when never."""
    try:
        return len((run_dir(campaign_dir, run) / ATTEMPTS).read_text().splitlines())
    except OSError:
        return 0


def last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    said = [ln for ln in lines if ln.startswith("mavreact fly: ")]
    return (said or lines or ["(no output)"])[-1].removeprefix("mavreact fly: ")


def row_from(run: Run, summary: dict, text: str, code: int, wall_s: float) -> dict:
    """One row of the table from fly's ``summary.json`` and its output (pure)."""
    m = ITEMS_RE.findall(text)
    reached, total, sim = m[-1] if m else ("", "", "")
    landing = summary.get("landing") or {}
    est = summary.get("estimator") or {}
    verdict = next((ln for ln in text.splitlines() if ln.startswith("mission complete")), None)
    row = {
        "run_id": run.run_id, "index": run.index, "mission": Path(run.mission).name, "controller": run.controller,
        "estimator": run.estimator, "sensors": run.sensors, "wind": run.wind, "turbulence": run.turbulence,
        "gusts": run.gusts_text, "faults": run.faults_text, "params": run.params_text,
        "seed": run.seed, "status": STATUS.get(code, "failed"), "completed": code == 0,
        "reason": SYSID_RE.sub("", (verdict or "") if code == 0 else last_line(text).removeprefix("flight failed: ")),
        "items_reached": int(reached) if reached else None, "items_total": int(total) if total else None,
        # the sim time from the arm to the flight's end, by the logs (fly's line reads telemetry)
        "sim_time_s": summary.get("flown_s", float(sim) if sim else None), "duration_s": summary.get("duration_s"),
        "rms_error_m": summary.get("rms_error_m"), "max_error_m": summary.get("max_error_m"),
        "final_error_m": summary.get("final_error_m"), "max_rate_rad_s": summary.get("max_rate_rad_s"),
        "time_rate_over_bound_s": summary.get("time_rate_over_bound_s"),
        "max_torque_nm": summary.get("max_torque_nm"), "time_saturated_s": summary.get("time_saturated_s"),
        "rotor_energy_j": summary.get("rotor_energy_j"), "distance_flown_m": summary.get("distance_flown_m"),
        "touchdown_speed_m_s": landing.get("touchdown_speed_m_s"),
        "landing_error_m": landing.get("distance_from_target_m"), "est_pos_err_m_rms": est.get("pos_err_m_rms"),
        "failsafes": 0, "warnings": 0, "wall_s": round(wall_s, 3), "attempts": 1, "host": os.uname().nodename,
        "command": run.command(),
    }
    return row


def error_row(run: Run, error: str, attempts: int) -> dict:
    """The row of a run that could not be flown."""
    row = dict.fromkeys(COLUMNS)
    row.update({"run_id": run.run_id, "index": run.index, "mission": Path(run.mission).name,
                "controller": run.controller, "estimator": run.estimator, "sensors": run.sensors, "wind": run.wind,
                "turbulence": run.turbulence, "gusts": run.gusts_text, "faults": run.faults_text,
                "params": run.params_text, "seed": run.seed,
                "status": "error", "completed": False, "reason": error, "attempts": attempts,
                "command": run.command()})
    return row


def vehicle_warnings(tlog: Path) -> tuple[int, int]:
    """(failsafes, warnings): the vehicle's STATUSTEXTs in the flight log that announce a failsafe,
    and all of severity WARNING or worse; (0, 0) without a log."""
    if not tlog.is_file():
        return 0, 0
    from pymavlink import mavutil
    failsafes = warnings = 0
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    try:
        while True:
            msg = log.recv_match(type="STATUSTEXT")
            if msg is None:
                break
            if msg.get_srcSystem() == 255:
                continue
            text = msg.text.lower() if isinstance(msg.text, str) else ""
            failsafes += "failsafe" in text
            warnings += msg.severity <= 4  # MAV_SEVERITY_WARNING
    except Exception:  # noqa: BLE001 - a cut log counts what it holds
        pass
    finally:
        log.close()
    return failsafes, warnings

"""The campaign's engine: the spec's runs on a Dask cluster, each result kept as it comes.

- No ``--scheduler``: a ``distributed.LocalCluster`` of ``--workers`` (default one per core)
  worker *processes* of one thread each, so one worker flies one flight at a time.
  ``--scheduler tcp://HOST:PORT``: the cluster there (``dask scheduler`` / ``dask worker``);
  its workers must import this mavreact.
- Each run's lockstep pair is pinned to a CPU no other flight of the machine holds, when one is
  free (``run.spawn_pinned``; ``--no-pin``: left free to spin on two CPUs, as a lone ``fly``
  does). Pinned was faster in every arrangement measured (docs/performance.md, Campaigns).
- Each run's processes are forked from a warm start server per worker (``mavreact.warm``: its
  imports paid once; ``warm=False``, ``campaign --cold``: a fresh ``python -m mavreact fly``).
  Warm was the fastest arrangement measured (docs/performance.md, Campaigns).
- Each run is one task (``run.fly_run``), submitted with ``retries=1``: a run that raises
  (could not be flown) is run once more, possibly elsewhere; if it fails again its row is an
  error with the reason, and the campaign goes on. A worker that dies mid-run has its tasks
  rescheduled by the scheduler on the others (``distributed.scheduler.allowed-failures``,
  default 3; past it, ``KilledWorker``, recorded as that run's error).
- Each result is written to ``DIR/results/<run_id>.json`` (atomically) as soon as it arrives;
  a campaign run again on the same directory skips the runs that have one.
- Ctrl-C or SIGTERM: the tasks are cancelled, the cluster (a local one) stopped, with its
  workers and their flights; what was written stays.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mavreact.atomic_file import write_atomic
from mavreact.errors import OperationFailed, UserError

from .run import attempts_of, error_row, fly_run
from .spec import Run, Spec

RETRIES = 1  # a run is tried twice in all
POLL_S = 0.25


@dataclass
class Tally:
    total: int
    done: int = 0
    failed: int = 0  # flights that flew and failed, and runs that could not be flown
    running: int = 0
    skipped: int = 0  # results already in the directory
    started_s: float = 0.0


def results_dir(out: Path) -> Path:
    return out / "results"


def load_results(out: Path, runs: tuple[Run, ...]) -> dict[str, dict]:
    """The rows already written for ``runs`` (by run id); unreadable files count as missing."""
    found = {}
    d = results_dir(out)
    for run in runs:
        p = d / f"{run.run_id}.json"
        try:
            found[run.run_id] = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
    return found


def save_result(out: Path, row: dict) -> None:
    results_dir(out).mkdir(parents=True, exist_ok=True)
    write_atomic(results_dir(out) / f"{row['run_id']}.json", json.dumps(row, indent=1, sort_keys=True) + "\n",
                 new_mode=0o644)


def workers_default() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def open_client(scheduler: str | None, workers: int | None):
    """(client, cluster or None): the cluster at ``scheduler``, or a new local one."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        if "://" not in scheduler:
            raise UserError(f"--scheduler {scheduler}: an address like tcp://HOST:8786")
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise OperationFailed(f"--scheduler {scheduler}: no Dask scheduler answers there ({exc})") from None
    n = workers or workers_default()
    root = str(Path(__file__).resolve().parents[2])
    if root not in os.environ.get("PYTHONPATH", "").split(os.pathsep):  # the workers import this mavreact
        os.environ["PYTHONPATH"] = root + (os.pathsep + os.environ["PYTHONPATH"] if os.environ.get("PYTHONPATH") else "")
    with _sigint_ignored():  # the workers and their nannies inherit it (see _sigint_ignored)
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.CRITICAL, scheduler_port=0)  # our own line says why a run failed
    return Client(cluster), cluster


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while the local cluster's processes start, so that they inherit it: a
    terminal's Ctrl-C reaches the whole process group, and this process alone answers it
    (stops the tasks and the cluster, keeps what was done), where each Dask worker printed a
    KeyboardInterrupt traceback of its own."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def run_campaign(spec: Spec, out: Path, scheduler: str | None = None, workers: int | None = None,
                 retry_errors: bool = False, pin: bool = True, warm: bool = True,
                 on_update: Callable[[Tally, dict | None], None] | None = None) -> tuple[list[dict], Tally]:
    """Fly the runs of ``spec`` that ``out`` has no result for; every row of the spec, in spec order."""
    have = load_results(out, spec.runs)
    if retry_errors:
        have = {k: v for k, v in have.items() if v.get("status") != "error"}
    todo = [r for r in spec.runs if r.run_id not in have]
    tally = Tally(total=len(spec.runs), done=len(have), skipped=len(have),
                  failed=sum(1 for v in have.values() if v.get("status") != "complete"), started_s=time.monotonic())
    if todo:
        fly_all(spec, out, todo, have, tally, scheduler, workers, pin, on_update or (lambda t, row: None), warm)
    rows = [have[r.run_id] for r in spec.runs if r.run_id in have]
    return rows, tally


def fly_all(spec: Spec, out: Path, todo: list[Run], have: dict, tally: Tally, scheduler, workers, pin: bool,
            on_update, warm: bool = True) -> None:
    from distributed import as_completed

    client, cluster = open_client(scheduler, workers)
    futures: dict = {}
    try:
        on_update(tally, None)
        by_key = {}
        for run in todo:
            f = client.submit(fly_run, run, str(out.resolve()), spec.timeout_s, spec.keep, spec.figures, pin, warm,
                              key=f"campaign-{run.run_id}", retries=RETRIES, pure=False)
            futures[f.key] = f
            by_key[f.key] = run
        pending = as_completed(list(futures.values()))
        while not pending.is_empty():
            batch = pending.next_batch(block=False)
            for f in batch:
                run = by_key[f.key]
                if f.status == "finished":
                    row = f.result()
                else:
                    exc = f.exception()
                    row = error_row(run, f"{type(exc).__name__}: {exc}".strip(),
                                    attempts_of(out, run) or RETRIES + 1)
                save_result(out, row)
                have[run.run_id] = row
                tally.done += 1
                tally.failed += row["status"] != "complete"
                futures.pop(f.key, None)
                f.release()
                on_update(tally, row)
            tally.running = running_count(client, set(futures)) if futures else 0
            on_update(tally, None)
            if not batch:
                time.sleep(POLL_S)
    finally:
        if futures:
            try:
                client.cancel(list(futures.values()), force=True)
            except Exception:  # noqa: BLE001 - stopping anyway
                pass
        client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=20)


def running_count(client, keys: set) -> int:
    """Tasks of ours that a worker is working on now (at most the cluster's threads)."""
    try:
        processing = client.processing()
        threads = sum(client.nthreads().values())
    except Exception:  # noqa: BLE001 - a display figure only
        return 0
    busy = sum(1 for ks in processing.values() for k in ks if k in keys)
    return min(busy, threads)


def write_meta(out: Path, spec: Spec) -> None:
    meta = {"name": spec.name, "spec": str(spec.path.resolve()), "runs": len(spec.runs),
            "python": sys.executable}
    write_atomic(out / "campaign.json", json.dumps(meta, indent=1) + "\n", new_mode=0o644)

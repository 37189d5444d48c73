"""``mavreact campaign SPEC.toml [--out DIR] [--scheduler ADDRESS] [--workers N] [--mode lockstep|batch] [--retry-errors]``."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser(
        "campaign", help="fly many real flights (missions x controllers x seeds ...) on a Dask cluster: one table, one report",
        description="Flies every run of SPEC.toml (the product of its axes: mission files, controllers, estimators, "
                    "sensors, seeds; or its [[runs]]) as `mavreact fly` flies it, at --speed max, scored by fly's "
                    "report. The spec is checked whole first (one line per problem, exit 2). Each result is written to "
                    "DIR/results/ as it finishes; run again on the same DIR, only the runs without a result are flown. "
                    "At the end: DIR/runs.csv (and runs.parquet with pyarrow) and DIR/report.md.")
    p.add_argument("spec", metavar="SPEC.toml", help="the campaign's spec (see mavreact/campaign/spec.py)")
    p.add_argument("--out", metavar="DIR", help="campaign directory (default ./campaigns/<spec name>/)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, tcp://HOST:8786 (`dask scheduler`, `dask worker ADDRESS`); "
                        "default: a local cluster of --workers processes")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local cluster, one flight each at a time (default: one per core)")
    p.add_argument("--no-pin", action="store_true",
                   help="leave each flight's simulator and controller free to busy-poll on two CPUs (default: each "
                        "flight pinned to a CPU of its own while one is free, the pair blocking in turn there)")
    p.add_argument("--mode", choices=("lockstep", "batch"),
                   help="lockstep (default, or the spec's [campaign] mode): each run a real `fly`; batch: the runs "
                        "flown in-process by the vectorised simulator and mission sequencer, many at once (no "
                        "protocol, sensors, estimator, air or faults: the spec may name none; docs/campaigns.md says "
                        "which metrics the two share)")
    p.add_argument("--cold", action="store_true",
                   help="start each run's fly, simulator and controller as fresh interpreters (default: forked from "
                        "a warm start server per worker that has imported them once: the same processes, without "
                        "seconds of imports each run)")
    p.add_argument("--retry-errors", action="store_true",
                   help="fly again the runs recorded as errors (could not be flown) in DIR")
    p.set_defaults(func=run)


def run(args) -> int:
    import signal
    import sys
    import time
    from pathlib import Path

    from mavreact.campaign.engine import load_results, run_campaign, write_meta
    from mavreact.campaign.spec import load_spec
    from mavreact.errors import UserError
    from mavreact.fly.interrupts import Interrupted, StopSignals
    from mavreact.out_dir import writable_dir

    spec = load_spec(args.spec, args.mode)  # every problem of the spec, before anything runs
    if spec.mode == "batch" and args.scheduler:
        raise UserError("--scheduler: batch mode flies in-process, on --workers processes of this machine")
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise UserError(f"--workers must be in [1, 256], got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers is for the local cluster; a --scheduler's cluster has its own workers")
    out = writable_dir(Path(args.out) if args.out else Path("campaigns") / spec.path.stem, "--out")
    write_meta(out, spec)
    t0 = time.monotonic()
    view = ProgressView(len(spec.runs), sys.stderr)
    with StopSignals():  # Ctrl-C, SIGTERM, SIGHUP: Interrupted once, then ignored while the cluster stops
        try:
            with view:
                if spec.mode == "batch":
                    from mavreact.campaign.batch import run_batch
                    rows, tally = run_batch(spec, out, args.workers, view.update)
                else:
                    rows, tally = run_campaign(spec, out, args.scheduler, args.workers, args.retry_errors,
                                               not args.no_pin, not args.cold, view.update)
        except Interrupted as exc:  # the cluster is stopped already (its workers and their flights)
            view.close()
            kept = load_results(out, spec.runs)
            rows = [kept[r.run_id] for r in spec.runs if r.run_id in kept]
            write_outputs(out, spec, rows, None, "")
            print(f"mavreact campaign: {exc}; {len(rows)} of {len(spec.runs)} runs done are kept in {out}/ "
                  "(the same command again flies the rest)", file=sys.stderr, flush=True)
            return 128 + (exc.signum or signal.SIGINT)
    wall_s = time.monotonic() - t0
    flown = tally.done - tally.skipped
    where = f" on {args.scheduler}" if args.scheduler else f" on {args.workers or 'one per core'} local worker(s)"
    if spec.mode == "batch":
        where = f" in batch mode on {args.workers or 'one per core'} process(es)"
    write_outputs(out, spec, rows, wall_s if flown else None, where if flown else "")
    print_table(rows)
    print(f"{len(rows)} runs: {sum(r.get('status') == 'complete' for r in rows)} complete, "
          f"{sum(r.get('status') in ('failed', 'crashed') for r in rows)} failed or crashed, "
          f"{sum(r.get('status') == 'error' for r in rows)} "
          f"errors; {flown} flown now in {wall_s:.1f} s"
          + (f" ({3600 * flown / wall_s:.0f} runs/h)" if flown and wall_s > 0 else "")
          + f", {tally.skipped} already done; {out}/runs.csv, {out}/report.md", flush=True)
    return 0


def write_outputs(out, spec, rows: list[dict], wall_s: float | None, where: str) -> None:
    """``runs.csv`` (``runs.parquet``) and ``report.md`` of ``rows``."""
    from mavreact.atomic_file import write_atomic
    from mavreact.campaign.report import report_text
    from mavreact.campaign.table import write_tables

    write_tables(out, rows)
    write_atomic(out / "report.md", report_text(spec.name, rows, wall_s, where, spec.mode), new_mode=0o644)


def print_table(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(box=None, pad_edge=False)
    for col, just in (("#", "right"), ("mission", "left"), ("controller", "left"), ("est", "left"),
                      ("seed", "right"), ("status", "left"), ("RMS m", "right"), ("max m", "right"), ("wall s", "right")):
        t.add_column(col, justify=just)  # type: ignore[arg-type]

    def f(v, spec=".3f"):
        return "-" if v is None or v == "" else format(float(v), spec)
    for r in rows:
        t.add_row(str(r.get("index")), str(r.get("mission")), str(r.get("controller")), str(r.get("estimator")),
                  str(r.get("seed")), str(r.get("status")), f(r.get("rms_error_m")), f(r.get("max_error_m")),
                  f(r.get("wall_s"), ".1f"))
    Console(width=120).print(t)


class ProgressView:
    """A rich progress bar on a terminal (done, failed, running, time left); one plain line per
    finished run elsewhere."""

    def __init__(self, total: int, stream) -> None:
        self.total = total
        self.stream = stream
        self.live = bool(getattr(stream, "isatty", lambda: False)())
        self.progress = None
        self.task = None

    def __enter__(self) -> ProgressView:
        if self.live:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
            self.progress = Progress(TextColumn("campaign"), BarColumn(), MofNCompleteColumn(),
                                     TextColumn("{task.fields[failed]} failed, {task.fields[running]} running"),
                                     TimeRemainingColumn(), console=Console(file=self.stream))
            self.progress.start()
            self.task = self.progress.add_task("runs", total=self.total, failed=0, running=0)
        return self

    def update(self, tally, row: dict | None) -> None:
        if self.progress is not None:
            self.progress.update(self.task, completed=tally.done, failed=tally.failed, running=tally.running)
        elif row is not None:
            rms = row.get("rms_error_m")
            print(f"run {row['index']} {row['mission']} {row['controller']} seed {row['seed']}: {row['status']}"
                  + (f", RMS {rms:.3f} m" if isinstance(rms, float) else "")
                  + (f" ({row['reason']})" if row["status"] != "complete" else "")
                  + f" [{tally.done}/{tally.total} done, {tally.failed} failed]", file=self.stream, flush=True)

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None

    def __exit__(self, *_exc) -> None:
        self.close()

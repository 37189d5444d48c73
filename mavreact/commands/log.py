"""``mavreact log list|download``: the vehicle's on-board flight logs (ULog), over the log
protocol (LOG_REQUEST_*, as QGroundControl's log download) or MAVLink FTP (``--ftp``)."""
from __future__ import annotations

import datetime as _dt
import os
import sys
from pathlib import Path


def register(sub) -> None:
    from mavreact.ground.connection import add_connect_arguments

    p = sub.add_parser("log", help="list and download the vehicle's on-board flight logs (ULog)",
                       description="The vehicle's on-board flight logs (one ULog file per arming, in the "
                                   "controller's --log-dir), listed and fetched over MAVLink: the log protocol "
                                   "(LOG_REQUEST_LIST/DATA) by default, MAVLink FTP with --ftp.")
    lsub = p.add_subparsers(dest="log_command", metavar="ACTION", required=True)
    ls = lsub.add_parser("list", help="list the vehicle's logs: id, UTC date, size")
    ls.add_argument("--ftp", action="store_true", help="list over MAVLink FTP (/fs/microsd/log) instead")
    add_connect_arguments(ls)
    ls.set_defaults(func=run_list)
    dl = lsub.add_parser("download", help="download log ID (or 'latest') to OUT")
    dl.add_argument("id", metavar="ID|latest", help="the log's id as 'log list' shows it, or 'latest'")
    dl.add_argument("out", nargs="?", metavar="OUT",
                    help="file or directory to write (default: ./log_<ID>_<date>.ulg)")
    dl.add_argument("--ftp", action="store_true", help="download over MAVLink FTP (burst read) instead")
    dl.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    add_connect_arguments(dl)
    dl.set_defaults(func=run_download)


def _date(t: int) -> str:
    return _dt.datetime.fromtimestamp(t, _dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ") if t else "-"


def _entries(conn, use_ftp: bool):
    """[(id, utc seconds, size, ftp path or None)], oldest first."""
    from mavreact.ground.log_client import FtpClient, ftp_logs, list_logs
    if use_ftp:
        from mavreact.vehicle.services.log_store import _time_of
        return [(i, _time_of(Path(path)), size, path) for i, (path, size) in enumerate(ftp_logs(FtpClient(conn)))]
    return [(e.id, e.time_utc_s, e.size, None) for e in list_logs(conn)]


def run_list(args) -> int:
    from mavreact.ground.connection import connect_from_args
    conn = connect_from_args(args)
    try:
        entries = _entries(conn, args.ftp)
    finally:
        conn.close()
    if not entries:
        print("no logs on the vehicle")
        return 0
    print(f"{'id':>4}  {'date (UTC)':20}  {'size':>10}" + ("  path" if args.ftp else ""))
    for i, t, size, path in entries:
        print(f"{i:>4}  {_date(t):20}  {size:>10}" + (f"  {path}" if path else ""))
    return 0


def run_download(args) -> int:
    from mavreact.errors import UserError
    from mavreact.ground.connection import connect_from_args
    from mavreact.ground.log_client import FtpClient, LogEntry, download_log

    if args.id != "latest":
        try:
            wanted = int(args.id)
        except ValueError:
            raise UserError(f"log download: ID must be a number or 'latest', got {args.id!r}") from None
        if wanted < 0:
            raise UserError(f"log download: ID must be >= 0, got {wanted}")
    out_arg = Path(args.out) if args.out else None
    if out_arg is not None and args.out.endswith(("/", os.sep)) and not out_arg.is_dir():
        raise UserError(f"log download: {args.out} is not a directory")  # a directory was meant, not a file 'sub'
    if out_arg is not None and not out_arg.is_dir() and not out_arg.parent.is_dir():
        raise UserError(f"log download: {out_arg.parent} is not a directory")
    from mavreact.out_dir import probe_writable
    probe_writable(out_arg if out_arg is not None and out_arg.is_dir() else  # before anything is downloaded
                   (out_arg.parent if out_arg is not None else Path(".")), "log download: OUT")
    conn = connect_from_args(args)
    try:
        entries = _entries(conn, args.ftp)
        if not entries:
            raise UserError("log download: the vehicle has no logs")
        if args.id == "latest":
            entry = entries[-1]
        else:
            entry = next((e for e in entries if e[0] == wanted), None)
            if entry is None:
                raise UserError(f"log download: no log {wanted} (the vehicle has ids 0..{len(entries) - 1})")
        i, t, size, path = entry
        name = f"log_{i}_{_dt.datetime.fromtimestamp(t, _dt.UTC).strftime('%Y-%m-%d-%H-%M-%S')}.ulg"
        out = out_arg / name if out_arg is not None and out_arg.is_dir() else (out_arg or Path(name))
        if out.exists() and not args.force:
            raise UserError(f"log download: {out} exists (--force to overwrite)")
        progress = _Progress(size) if sys.stderr.isatty() else None
        try:
            if args.ftp:
                n = FtpClient(conn).download(path, out, progress)
            else:
                n = download_log(conn, LogEntry(i, t, size), out, progress)
        except OSError as exc:  # a full disk or a directory gone read-only: nothing half-written (_write_whole)
            raise UserError(f"log download: {out}: cannot write the log ({exc.strerror})") from None
        finally:
            if progress is not None:
                progress.done()
    finally:
        conn.close()
    print(f"log {i} ({n} bytes) -> {out}")
    return 0


class _Progress:
    def __init__(self, total: int) -> None:
        self.total = max(1, total)
        self.shown = -1

    def __call__(self, done: int, total: int) -> None:
        pct = int(100 * done / self.total)
        if pct != self.shown:
            self.shown = pct
            print(f"\r{pct:3d}% of {self.total} bytes", end="", file=sys.stderr, flush=True)

    def done(self) -> None:
        print(file=sys.stderr)

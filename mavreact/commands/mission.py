"""``mavreact mission show|upload|download|clear|set-current``: mission files and the mission protocol."""
from __future__ import annotations

import sys

PROGRESS_FROM_ITEMS = 50  # a progress bar for missions at least this long (on a terminal)


def register(sub) -> None:
    from mavreact.ground.connection import add_connect_arguments

    p = sub.add_parser("mission", help="show mission files; upload, download, clear missions on a vehicle",
                       description="Mission files (QGC WPL 110 .waypoints, QGroundControl .plan) and the "
                                   "MAVLink mission protocol. A .waypoints file's line 0 is home and is not "
                                   "uploaded, as QGroundControl does for PX4.")
    msub = p.add_subparsers(dest="mission_command", metavar="ACTION", required=True)

    show = msub.add_parser("show", help="print a mission file as a table with distances and flight time")
    show.add_argument("file", metavar="FILE")
    show.add_argument("--cruise-speed", type=float, metavar="M/S",
                      help="horizontal speed of the estimate (default: the .plan's hover speed, else 5)")
    show.add_argument("--climb-speed", type=float, default=3.0, metavar="M/S", help="default 3 (PX4's)")
    show.add_argument("--descend-speed", type=float, default=1.0, metavar="M/S", help="default 1 (PX4's)")
    show.set_defaults(func=run_show)

    up = msub.add_parser("upload", help="upload a mission file to the vehicle (replaces its mission)")
    up.add_argument("file", metavar="FILE")
    add_connect_arguments(up)
    up.set_defaults(func=run_upload)

    down = msub.add_parser("download", help="download the vehicle's mission to OUT (.waypoints/.plan) or print it")
    down.add_argument("out", nargs="?", metavar="OUT")
    add_connect_arguments(down)
    down.set_defaults(func=run_download)

    clr = msub.add_parser("clear", help="delete the vehicle's mission")
    add_connect_arguments(clr)
    clr.set_defaults(func=run_clear)

    cur = msub.add_parser("set-current", help="make item N the next one flown")
    cur.add_argument("seq", type=int, metavar="N")
    add_connect_arguments(cur)
    cur.set_defaults(func=run_set_current)


def _limits(args, file_speed):
    from mavreact.errors import UserError
    from mavreact.mission.summary import FlightLimits
    cruise = args.cruise_speed if args.cruise_speed is not None else (file_speed or 5.0)
    try:
        return FlightLimits(cruise, args.climb_speed, args.descend_speed)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def run_show(args) -> int:
    from mavreact.mission.files import read_mission_file
    from mavreact.mission.summary import render_summary, summarize

    mf = read_mission_file(args.file)
    _console().print(render_summary(summarize(mf.items, mf.home, _limits(args, mf.speed_m_s)), args.file))
    return 0


def _console():
    """A console at least 110 columns wide: the table stays readable in pipes and logs."""
    from rich.console import Console
    return Console(width=max(Console().width, 110))


class _Bar:
    """A rich progress bar on stderr for long transfers (only on a terminal)."""

    def __init__(self, label: str, total: int) -> None:
        self.progress = None
        if total >= PROGRESS_FROM_ITEMS and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn
            self.progress = Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                                     TimeElapsedColumn(), console=Console(stderr=True), transient=True)
            self.task = self.progress.add_task(label, total=total)

    def __enter__(self):
        if self.progress:
            self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.progress:
            self.progress.stop()

    def update(self, done: int, total: int) -> None:
        if self.progress:
            self.progress.update(self.task, completed=done, total=total)


def _finish(outcome, what: str) -> int:
    from mavreact.errors import OperationFailed
    if not outcome.ok:
        raise OperationFailed(f"{what} failed: {outcome.message()}")
    return 0


def run_upload(args) -> int:
    from mavreact.ground import mission_client
    from mavreact.ground.connection import connect_from_args
    from mavreact.mission.files import load_mission

    items = load_mission(args.file)  # every problem of the file, before any link is opened
    conn = connect_from_args(args)
    try:
        with _Bar("uploading", len(items)) as bar:
            outcome = mission_client.upload(conn, items, progress=bar.update)
    finally:
        conn.close()
    _finish(outcome, f"upload of {args.file}")
    print(f"uploaded {len(items)} items from {args.file} to vehicle {conn.target_system} "
          f"in {outcome.elapsed_s:.2f} s ({outcome.resent} resent)")
    return 0


def run_download(args) -> int:
    from mavreact.ground import commands, mission_client
    from mavreact.ground.connection import connect_from_args
    from mavreact.mission.files import file_format, save_mission
    from mavreact.mission.summary import render_summary, summarize

    if args.out:
        file_format(args.out)  # a bad extension is refused before anything is fetched
    conn = connect_from_args(args)
    try:
        with _Bar("downloading", 0) as bar:
            outcome = mission_client.download(conn, progress=bar.update)
        home = commands.request_home(conn, retries=1) if outcome.ok else None
    finally:
        conn.close()
    _finish(outcome, "download")
    if args.out:
        save_mission(args.out, outcome.items, home)
        print(f"downloaded {len(outcome.items)} items from vehicle {conn.target_system} to {args.out} "
              f"in {outcome.elapsed_s:.2f} s")
    else:
        _console().print(render_summary(summarize(outcome.items, home), f"mission of vehicle {conn.target_system}"))
    return 0


def run_clear(args) -> int:
    from mavreact.ground import mission_client
    from mavreact.ground.connection import connect_from_args

    conn = connect_from_args(args)
    try:
        outcome = mission_client.clear(conn)
    finally:
        conn.close()
    _finish(outcome, "clear")
    print(f"cleared the mission of vehicle {conn.target_system}")
    return 0


def run_set_current(args) -> int:
    from mavreact.errors import UserError
    from mavreact.ground import commands
    from mavreact.ground.connection import connect_from_args

    if not 0 <= args.seq <= 65535:
        raise UserError(f"item number must be in 0..65535, got {args.seq}")
    conn = connect_from_args(args)
    try:
        outcome = commands.set_mission_current(conn, args.seq)
    finally:
        conn.close()
    _finish(outcome, f"set-current {args.seq}")
    print(f"item {args.seq} is now current on vehicle {conn.target_system}")
    return 0

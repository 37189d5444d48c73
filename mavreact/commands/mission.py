"""``mavreact mission show|upload|download|clear|set-current``: mission files and the mission protocol."""
from __future__ import annotations

import sys

PROGRESS_FROM_ITEMS = 50  # a progress bar for missions at least this long (on a terminal)
CLEAR_TYPES = {"mission": 0, "fence": 1, "rally": 2, "all": 255}  # MAV_MISSION_TYPE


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
    show.add_argument("--json", action="store_true",
                      help="print the parsed mission as one JSON object (docs/mission-file-rules.md): items, home, "
                           "geofence, rally points, warnings and refusals; a refused file exits 2")
    show.set_defaults(func=run_show)

    up = msub.add_parser("upload", help="upload a mission file to the vehicle (replaces its mission; a .plan "
                                        "also replaces its geofence and rally points)")
    up.add_argument("file", metavar="FILE")
    add_connect_arguments(up)
    up.set_defaults(func=run_upload)

    down = msub.add_parser("download", help="download the vehicle's mission, geofence and rally points to OUT "
                                            "(.plan keeps all three, .waypoints the mission only) or print them")
    down.add_argument("out", nargs="?", metavar="OUT")
    down.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    add_connect_arguments(down)
    down.set_defaults(func=run_download)

    clr = msub.add_parser("clear", help="delete the vehicle's mission (or its geofence, rally points, all)")
    clr.add_argument("--type", choices=sorted(CLEAR_TYPES), default="mission", dest="mission_type",
                     help="what to delete: mission (default), fence, rally, or all three")
    add_connect_arguments(clr)
    clr.set_defaults(func=run_clear)

    cur = msub.add_parser("set-current", help="make item N the next one flown")
    cur.add_argument("seq", type=int, metavar="N")
    add_connect_arguments(cur)
    cur.set_defaults(func=run_set_current)


SPEED_OPTIONS = {"cruise_m_s": "--cruise-speed", "climb_m_s": "--climb-speed", "descend_m_s": "--descend-speed"}


def _limits(args, file_speed):
    from mavreact.errors import UserError
    from mavreact.mission.summary import SPEED_RANGE_M_S, FlightLimits
    usable = file_speed is not None and SPEED_RANGE_M_S[0] <= file_speed <= SPEED_RANGE_M_S[1]
    cruise = args.cruise_speed if args.cruise_speed is not None else (file_speed if usable else 5.0)
    try:
        return FlightLimits(cruise, args.climb_speed, args.descend_speed)
    except ValueError as exc:
        message = str(exc)
        for field, option in SPEED_OPTIONS.items():  # the option the user gave, not the field's name
            message = message.replace(field, option)
        raise UserError(message) from None


def run_show(args) -> int:
    from mavreact.mission.files import read_mission_file
    from mavreact.mission.summary import render_summary, summarize

    if args.json:
        return _show_json(args)
    area = _area_file(args.file)
    if area is not None:
        kind, items = area
        print(_areas_summary(items if kind == 1 else [], items if kind == 2 else []))
        return 0
    mf = read_mission_file(args.file)
    summary = summarize(mf.items, mf.home, _limits(args, mf.speed_m_s))
    _console().print(render_summary(summary, args.file))
    areas = _plan_areas(args.file)
    if areas:
        print(_areas_summary(areas[0][2], areas[1][2]))
    for line in _warning_lines(mf.warnings, summary.warnings):
        print(line)
    return 0


def _warning_lines(file_warnings, flight_warnings) -> list[str]:
    """``warning: WHERE: WHAT`` for the file's warnings, then the flight's (PX4's feasibility
    rules, ArduCopter's differences: ``validate.start_warnings``)."""
    return [f"warning: {w}" for w in file_warnings] + [f"warning: {w}" for w in flight_warnings]


def _show_json(args) -> int:
    import json

    from mavreact.mission.files import MissionFileError, file_format, read_mission_file
    from mavreact.mission.files.show_json import mission_document, refusal_document
    from mavreact.mission.summary import summarize

    area = _area_file(args.file)
    if area is not None:
        kind, items = area
        doc = mission_document(args.file, "waypoints", None, None, fence=items if kind == 1 else [],
                               rally=items if kind == 2 else [])
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    try:
        mf = read_mission_file(args.file)
    except MissionFileError as exc:
        print(json.dumps(refusal_document(args.file, file_format(args.file), exc), indent=2, allow_nan=False))
        return 2
    summary = summarize(mf.items, mf.home, _limits(args, mf.speed_m_s))
    areas = _plan_areas(args.file)
    doc = mission_document(args.file, mf.read_as, mf, summary, fence=areas[0][2] if areas else [],
                           rally=areas[1][2] if areas else [])
    print(json.dumps(doc, indent=2, allow_nan=False))
    return 0


def _area_file(path):
    """(mission type, items) of an ArduPilot/MAVProxy fence or rally file, None for a mission."""

    from mavreact.mission.files import file_format
    from mavreact.mission.files.area_files import read_area_file
    if file_format(path) != "waypoints":
        return None
    from mavreact import input_file
    from mavreact.errors import UserError
    try:
        text = input_file.read_bytes(path, "mission").decode("utf-8-sig")
    except (UserError, UnicodeDecodeError):
        return None  # the mission reader says what is wrong
    return read_area_file(text, str(path))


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
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TimeElapsedColumn,
            )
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
    from mavreact.mission.files import read_mission_file

    area = _area_file(args.file)
    if area is not None:  # a fence or rally file: that type only
        return _upload_area(args, *area)
    mf = read_mission_file(args.file)  # every problem of the file, before any link is opened
    items = mf.items
    from mavreact.mission.count_limits import check_capacity
    check_capacity(len(items), args.file)
    areas = _plan_areas(args.file)
    conn = connect_from_args(args)
    try:
        with _Bar("uploading", len(items)) as bar:
            outcome = mission_client.upload(conn, items, progress=bar.update)
        _finish(outcome, f"upload of {args.file}")
        sent = []
        for name, kind, area in areas:
            extra = mission_client.upload(conn, area, mission_type=kind)
            if not area and extra.result == mission_client.MissionResult.UNSUPPORTED:
                continue  # a vehicle without this mission type, and nothing of it to send
            _finish(extra, f"upload of the {name} of {args.file} (the mission was uploaded)")
            sent.append(f"{len(area)} {name} items")
    finally:
        conn.close()
    also = f" and {', '.join(sent)}" if sent else ""
    print(f"uploaded {len(items)} items{also} from {args.file} to vehicle {conn.target_system} "
          f"in {outcome.elapsed_s:.2f} s ({outcome.resent} resent)")
    for line in _warning_lines(mf.warnings, ()):  # what the file was loaded with (show lists the flight's too)
        print(line, file=sys.stderr)
    return 0


def _upload_area(args, kind: int, items) -> int:
    from mavreact.ground import mission_client
    from mavreact.ground.connection import connect_from_args
    name = "geofence" if kind == 1 else "rally point"
    conn = connect_from_args(args)
    try:
        outcome = mission_client.upload(conn, items, mission_type=kind)
    finally:
        conn.close()
    _finish(outcome, f"upload of {args.file}")
    print(f"uploaded {len(items)} {name} items from {args.file} to vehicle {conn.target_system} "
          f"in {outcome.elapsed_s:.2f} s ({outcome.resent} resent)")
    return 0


def _plan_areas(path) -> list:
    """(name, mission type, items) of a plan's geofence and rally points ([] for a WPL file):
    uploaded even when empty, as QGroundControl does, so the plan replaces what the vehicle had."""
    from mavreact.mission.files import read_plan_areas_of
    areas = read_plan_areas_of(path)
    if areas is None:
        return []
    fence, rally = areas
    return [("geofence", 1, fence), ("rally point", 2, rally)]


def run_download(args) -> int:
    from mavreact.ground import command_client, mission_client
    from mavreact.ground.connection import connect_from_args
    from mavreact.mission.files import file_format, save_mission
    from mavreact.mission.summary import render_summary, summarize

    if args.out:  # a bad OUT is refused before anything is fetched
        _check_download_out(args.out, args.force)
    conn = connect_from_args(args)
    try:
        with _Bar("downloading", 0) as bar:
            outcome = mission_client.download(conn, progress=bar.update)
        _finish(outcome, "download")
        fence = _download_area(conn, 1, "geofence")
        rally = _download_area(conn, 2, "rally points")
        home = command_client.request_home(conn, retries=1)
    finally:
        conn.close()
    areas = f", {len(fence.items)} geofence items and {len(rally.items)} rally points"
    if args.out:
        if file_format(args.out) == "plan":
            from pathlib import Path

            from mavreact.mission.files import atomic_write_text, format_mission
            from mavreact.mission.files.plan_areas import with_areas
            text = with_areas(format_mission(outcome.items, "plan", home), fence.items, rally.items)
            atomic_write_text(Path(args.out), text)
        else:
            save_mission(args.out, outcome.items, home)
            if fence.items or rally.items:
                areas += " (not written: a .waypoints file holds a mission only; download to a .plan to keep them)"
        print(f"downloaded {len(outcome.items)} mission items{areas} from vehicle {conn.target_system} "
              f"to {args.out} in {outcome.elapsed_s:.2f} s")
    else:
        _console().print(render_summary(summarize(outcome.items, home), f"mission of vehicle {conn.target_system}"))
        print(_areas_summary(fence.items, rally.items))
    return 0


def _check_download_out(out: str, force: bool) -> None:
    """``mission download``'s OUT: a mission file name, not a directory, and not one that
    exists unless ``force`` (as ``log download``)."""
    from pathlib import Path

    from mavreact.errors import UserError
    from mavreact.mission.files import file_format
    if Path(out).is_dir():
        raise UserError(f"mission download: {out} is a directory; give a file name ending in .plan or .waypoints")
    file_format(out)
    if Path(out).exists() and not force:
        raise UserError(f"mission download: {out} exists (--force to overwrite)")


def _download_area(conn, kind: int, name: str):
    """The vehicle's fence or rally items; none from a vehicle that does not keep that type."""
    from mavreact.ground import mission_client
    outcome = mission_client.download(conn, mission_type=kind)
    if outcome.result == mission_client.MissionResult.UNSUPPORTED:
        return mission_client.TransferOutcome(mission_client.MissionResult.ACCEPTED, [])
    _finish(outcome, f"download of the {name}")
    return outcome


def _areas_summary(fence, rally) -> str:
    from mavreact.mission.files.plan_areas import format_fence
    doc = format_fence(fence)
    shapes = [f"{'inclusion' if p['inclusion'] else 'exclusion'} polygon of {len(p['polygon'])} vertices"
              for p in doc["polygons"]]
    shapes += [f"{'inclusion' if c['inclusion'] else 'exclusion'} circle of {c['circle']['radius']:g} m"
               for c in doc["circles"]]
    fence_text = "geofence: " + ("; ".join(shapes) if shapes else "none")
    return f"{fence_text}\nrally points: {len(rally)}"


def run_clear(args) -> int:
    from mavreact.ground import mission_client
    from mavreact.ground.connection import connect_from_args

    conn = connect_from_args(args)
    try:
        outcome = mission_client.clear(conn, mission_type=CLEAR_TYPES[args.mission_type])
    finally:
        conn.close()
    _finish(outcome, "clear")
    what = {"mission": "the mission", "fence": "the geofence", "rally": "the rally points",
            "all": "the mission, geofence and rally points"}[args.mission_type]
    print(f"cleared {what} of vehicle {conn.target_system}")
    return 0


def run_set_current(args) -> int:
    from mavreact.errors import UserError
    from mavreact.ground import command_client
    from mavreact.ground.connection import connect_from_args

    if not 0 <= args.seq <= 65535:
        raise UserError(f"item number must be in 0..65535, got {args.seq}")
    conn = connect_from_args(args)
    try:
        outcome = command_client.set_mission_current(conn, args.seq)
    finally:
        conn.close()
    _finish(outcome, f"set-current {args.seq}")
    print(f"item {args.seq} is now current on vehicle {conn.target_system}")
    return 0

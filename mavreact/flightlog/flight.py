"""A flight directory, loaded: the simulator's ground truth, the ground traffic, the mission.

A flight directory holds ``truth.csv`` (100 Hz sim-time ground truth, the columns of
``mavreact reproduce``; ``truth.csv.part`` of an interrupted run is accepted), the
controller's ``law.csv`` (50 Hz sim-time reference and commands, ``mavreact.vehicle.logger.law_log``), a ``.tlog``
of the ground link and ``mission.waypoints`` (or any mission file) as flown. Any of them may
be missing; what needs it is then left out. Everything is SI, NED, on **sim time** (s): the
vehicle stamps its telemetry with ``time_boot_ms`` / ``time_usec`` of the sim clock.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mavreact.contract import GCS_SYSID
from mavreact.errors import UserError
from mavreact.protocol.param_wire import decode_wire_value
from mavreact.protocol.statustext import reassemble
from sitl.units import e7_to_deg, mm_to_m

TRUTH_COLUMNS = ["t", "px", "py", "pz", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz",
                 "thrust", "tau_x", "tau_y", "tau_z", "pdx", "pdy", "pdz"]
TRUTH_OPTIONAL = ("wind_n", "wind_e", "wind_d", "crash")  # the simulator's air and crash (sitl.air, motor_faults)
TRUTH_NAMES = ("truth.csv", "truth.csv.part")
LAW_COLUMNS = ["t", "pdx", "pdy", "pdz", "px", "py", "pz", "thrust", "tau_x", "tau_y", "tau_z"]
LAW_OPTIONAL = ("mission_seq", "landing", "ctrl")  # columns later logs added
LAW_NAMES = ("law.csv", "law.csv.part")
MISSION_NAMES = ("mission.waypoints", "mission.plan")
PWM_MIN_US, PWM_MAX_US = 1000.0, 2000.0
_NAMED_SERIES = ("RCT_ERR", "RCT_T", "RCT_TX", "RCT_TY", "RCT_TZ")


@dataclass
class Series:
    """Samples ``t`` (sim s, increasing) of values ``v`` (one row per sample)."""

    t: np.ndarray
    v: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class TlogData:
    """What the vehicle told the ground, on sim time."""

    named: dict[str, Series] = field(default_factory=dict)  # RCT_ERR, RCT_T, RCT_TX.. (NAMED_VALUE_FLOAT)
    motors: Series | None = None  # SERVO_OUTPUT_RAW 1..4 as [0, 1]
    attitude: Series | None = None  # ATTITUDE roll, pitch, yaw, p, q, r (rad, rad/s)
    position: Series | None = None  # LOCAL_POSITION_NED x, y, z (m)
    target: Series | None = None  # POSITION_TARGET_LOCAL_NED x, y, z (m)
    params: dict[str, float] = field(default_factory=dict)
    home: tuple[float, float, float] | None = None  # lat deg, lon deg, alt m AMSL
    sysid: int | None = None
    statustext: list[tuple[float, str]] = field(default_factory=list)  # (unix time, text)


@dataclass
class FlightRecord:
    directory: Path
    truth: dict[str, np.ndarray] | None
    tlog: TlogData | None
    tlog_path: Path | None
    mission_path: Path | None
    waypoints_ned_m: np.ndarray  # (n, 3) the mission's positions in order
    planned_ned_m: np.ndarray  # (m, 3) the planned path (waypoints joined, loiter circles drawn)
    warnings: list[str] = field(default_factory=list)
    law: dict[str, np.ndarray] | None = None  # the controller's law.csv, on sim time
    payload: object = None  # payload_log.PayloadLogs of captures.csv / payload_events.csv, or None
    areas: object = None  # areas.FlightAreas: the geofence and rally points, or None


def load_truth(path: Path) -> dict[str, np.ndarray]:
    """Columns of a ground-truth CSV by name; a wrong header or a non-number is a UserError."""
    return load_columns(path, TRUTH_COLUMNS, optional=TRUTH_OPTIONAL)


def load_law(path: Path) -> dict[str, np.ndarray]:
    """Columns of the controller's ``law.csv`` (``mavreact.vehicle.logger.law_log``) by name
    (``mission_seq``, ``landing``, ``ctrl`` only when the file has them)."""
    return load_columns(path, LAW_COLUMNS, optional=LAW_OPTIONAL)


def load_columns(path: Path, columns, optional=()) -> dict[str, np.ndarray]:
    """The named ``columns`` (and those of ``optional`` that are there) of a numeric CSV with a
    header line (empty cells are NaN); a missing column or a non-number is a UserError naming
    the line. A last line cut off by an interrupted writer is ignored."""
    try:
        with open(path, encoding="ascii", errors="replace") as fh:
            header = fh.readline().strip().split(",")
            missing = [c for c in columns if c not in header]
            if missing:
                raise UserError(f"{path}: line 1: missing column(s) {', '.join(missing)}; "
                                f"expected the header {','.join(columns)}")
            rows = []
            for lineno, line in enumerate(fh, start=2):
                cells = line.rstrip("\n").split(",")
                if len(cells) != len(header):
                    if not line.endswith("\n"):
                        break  # a last line cut off by an interrupted writer
                    raise UserError(f"{path}: line {lineno}: {len(cells)} columns, expected {len(header)}")
                try:
                    rows.append([float(c) if c else math.nan for c in cells])
                except ValueError:
                    raise UserError(f"{path}: line {lineno}: not a number in {line.strip()[:60]!r}") from None
    except OSError as exc:
        raise UserError(f"{path}: cannot read: {exc.strerror}") from None
    table = np.array(rows, dtype=float).reshape(-1, len(header))
    names = list(columns) + [c for c in optional if c in header]
    return {name: table[:, header.index(name)] for name in names}


def load_tlog(path: Path, sysid: int | None = None, required: bool = False) -> TlogData:
    """The vehicle's messages in a ``.tlog`` (the first vehicle's, or ``sysid``'s); ``required``:
    a UserError naming the sysids heard when ``sysid`` sent nothing (a user's wrong --sysid)."""
    from pymavlink import mavutil

    data = TlogData(sysid=sysid)
    named: dict[str, list] = {n: [] for n in _NAMED_SERIES}
    motors, att, pos, tgt = [], [], [], []
    text_parts: dict[int, dict[int, str]] = {}  # long STATUSTEXTs being joined
    matched, others = False, set()
    try:
        log = mavutil.mavlink_connection(str(path), dialect="common")
    except OSError as exc:
        raise UserError(f"{path}: cannot read: {exc.strerror}") from None
    except Exception as exc:  # pymavlink indexes the whole file here and trips on garbage (AttributeError, ...)
        raise UserError(f"{path}: not a MAVLink telemetry log ({type(exc).__name__} in pymavlink)") from None
    try:
        while True:
            try:
                msg = log.recv_match()
            except Exception as exc:  # as above, on a record it cannot parse
                raise UserError(f"{path}: not a MAVLink telemetry log ({type(exc).__name__} in pymavlink)") from None
            if msg is None:
                break
            mtype = msg.get_type()
            src = msg.get_srcSystem()
            if mtype == "BAD_DATA" or src in (0, GCS_SYSID):
                continue
            if data.sysid is None:
                if mtype != "HEARTBEAT" or msg.type == 6:
                    continue
                data.sysid = src
            if src != data.sysid:
                others.add(src)
                continue
            matched = True
            if mtype == "NAMED_VALUE_FLOAT" and msg.name in named:
                named[msg.name].append((msg.time_boot_ms * 1e-3, msg.value))
            elif mtype == "SERVO_OUTPUT_RAW":
                motors.append((msg.time_usec * 1e-6, msg.servo1_raw, msg.servo2_raw, msg.servo3_raw, msg.servo4_raw))
            elif mtype == "ATTITUDE":
                att.append((msg.time_boot_ms * 1e-3, msg.roll, msg.pitch, msg.yaw,
                            msg.rollspeed, msg.pitchspeed, msg.yawspeed))
            elif mtype == "LOCAL_POSITION_NED":
                pos.append((msg.time_boot_ms * 1e-3, msg.x, msg.y, msg.z))
            elif mtype == "POSITION_TARGET_LOCAL_NED" and not msg.type_mask & 0b111:
                tgt.append((msg.time_boot_ms * 1e-3, msg.x, msg.y, msg.z))
            elif mtype == "PARAM_VALUE":
                data.params[msg.param_id] = float(decode_wire_value(msg.param_value, msg.param_type))
            elif mtype == "HOME_POSITION":
                data.home = (e7_to_deg(msg.latitude), e7_to_deg(msg.longitude), mm_to_m(msg.altitude))
            elif mtype == "STATUSTEXT":
                text = reassemble(text_parts, msg)  # a long text is one line of the report
                if text is not None:
                    data.statustext.append((getattr(msg, "_timestamp", 0.0), text))
    finally:
        log.close()
    if required and sysid is not None and not matched:
        heard = f"heard sysid {', '.join(map(str, sorted(others)))}" if others else "no vehicle in it"
        raise UserError(f"{path}: nothing from sysid {sysid} ({heard}); check --sysid")
    data.named = {n: _series(rows) for n, rows in named.items() if rows}
    if motors:
        m = _series(motors)
        m.v = np.clip((m.v - PWM_MIN_US) / (PWM_MAX_US - PWM_MIN_US), 0.0, 1.0)
        data.motors = m
    data.attitude = _series(att) if att else None
    data.position = _series(pos) if pos else None
    data.target = _series(tgt) if tgt else None
    return data


def _series(rows: list) -> Series:
    a = np.array(rows, dtype=float)
    order = np.argsort(a[:, 0], kind="stable")
    a = a[order]
    return Series(a[:, 0], a[:, 1:] if a.shape[1] > 2 else a[:, 1])


def mission_path_ned(mission_path: Path, home_hint: tuple[float, float, float] | None, limits=None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(waypoints, planned path) in NED m around home: the file's home, else the vehicle's,
    else PX4's default. How each item is drawn is the command table's ``draw``: a point, a
    circle (loiter turns), home (a return); items without one (DO, delays) are not drawn.
    Spline items are drawn as the curve the executor flies (``mavreact.mission.spline``, with
    ``limits``: the flight's ``mission.limits.Limits``, PX4's defaults when None)."""
    from mavreact.mission import commands, geo, spline
    from mavreact.mission.files import read_mission_file
    from mavreact.mission.items import NAV_SPLINE_WAYPOINT
    from mavreact.mission.limits import Limits
    from sitl.geodesy import DEFAULT_HOME, Home

    limits = limits or Limits()
    mission = read_mission_file(mission_path)
    home = Home(*home_hint) if home_hint is not None else (mission.home or Home(*DEFAULT_HOME))
    points: list[tuple[float, float, float]] = []
    path: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)]  # from home, on the ground
    last, last_vel = (0.0, 0.0, 0.0), spline.ZERO

    def point_of(item, last):
        horizontal = geo.horizontal_ned(item, home)
        down = geo.down_m(item, home)
        if down is None:
            return None  # a DO_ item: no position
        return (*(horizontal if horizontal is not None else last[:2]), down)
    for item in mission.items:
        spec = commands.get(item.command)
        draw = spec.draw if spec is not None else ""
        if not draw:
            continue  # a DO item, a delay, a turn: no point of the path
        if draw == "home":
            p = (0.0, 0.0, last[2])
        else:
            try:
                p = point_of(item, last)
            except ValueError:
                continue
            if p is None:
                continue
        points.append(p)
        if item.command == NAV_SPLINE_WAYPOINT:  # the curve the vehicle flies, not the straight leg
            following = commands.next_position_item(mission.items, item.seq, geo.has_horizontal)
            try:
                p2 = point_of(following, p) if spline.flown_through(item, following) else None
            except ValueError:
                p2 = None
            leg = spline.leg(last, last_vel, p, p2, 0.0, limits)
            path.extend(spline.leg_points(leg))
            last_vel = leg.end_vel
        else:
            path.append(p)
            last_vel = spline.ZERO
        if draw == "circle" and item.param3:
            r = abs(float(item.param3))
            turns = max(1.0, abs(float(item.param1)))
            a = np.linspace(0.0, 2 * math.pi * turns, int(72 * turns) + 1)
            # the paper's case 2 form, as the executor flies it: from east of the centre,
            # counter-clockwise seen from above for a negative radius, clockwise for a positive one
            sense = 1.0 if float(item.param3) < 0 else -1.0
            path.extend((p[0] + sense * r * math.sin(x), p[1] + r * math.cos(x), p[2]) for x in a)
            path.append(p)
        last = p
    if len(path) == 1:
        path = []
    return np.array(points, dtype=float).reshape(-1, 3), np.array(path, dtype=float).reshape(-1, 3)


def _limits(tlog):
    """The flight's trajectory limits from the parameters its log holds (None: PX4's defaults)."""
    from mavreact.mission.limits import Limits
    try:
        return Limits.from_params(tlog.params) if tlog is not None else None
    except (KeyError, TypeError, ValueError):
        return None


def load_flight(directory: str | Path, sysid: int | None = None, sysid_required: bool = False) -> FlightRecord:
    """Everything in a flight directory; a directory with neither truth nor tlog is a UserError,
    and so is, with ``sysid_required``, a tlog without ``sysid`` (see ``load_tlog``)."""
    d = Path(directory)
    if not d.is_dir():
        raise UserError(f"{d}: no such flight directory")
    truth_path = next((d / n for n in TRUTH_NAMES if (d / n).is_file()), None)
    tlogs = sorted(d.glob("*.tlog"))
    if truth_path is None and not tlogs:
        raise UserError(f"{d}: not a flight directory: it has neither truth.csv nor a .tlog")
    truth = load_truth(truth_path) if truth_path is not None else None
    law_path = next((d / n for n in LAW_NAMES if (d / n).is_file()), None)
    law = load_law(law_path) if law_path is not None else None
    tlog = load_tlog(tlogs[0], sysid, sysid_required) if tlogs else None
    mission_path = next((d / n for n in MISSION_NAMES if (d / n).is_file()), None)
    waypoints = planned = np.zeros((0, 3))
    warnings = []
    if mission_path is not None:
        try:
            waypoints, planned = mission_path_ned(mission_path, tlog.home if tlog else None, _limits(tlog))
        except UserError as exc:  # a broken mission file costs the planned path, not the report
            warnings.append(f"planned path left out: {str(exc).splitlines()[0]}")
    if tlog is not None and tlog.sysid is None:
        warnings.append(f"{tlogs[0].name}: no vehicle heartbeat in the log; its data is left out")
    from .payload_log import load_payload_logs
    payload = load_payload_logs(d)
    from .areas import load_areas
    areas, why = load_areas(d, tlog.home if tlog else None)
    if why:
        warnings.append(why)
    return FlightRecord(d, truth, tlog, tlogs[0] if tlogs else None, mission_path, waypoints, planned, warnings, law,
                  payload, areas)

"""A mission as a table: where each item goes, leg distances and an estimated flight time.

The estimate flies the items in order from home on the ground, DO_JUMPs repeated as their
counts say, straight lines between positions at the cruise speed horizontally and the
climb/descent speeds vertically (the slower of the two sets a leg's time), plus hold,
loiter and landing times. Acceleration is not counted, so real flights take a little longer.
Takeoff and land with latitude/longitude 0 act at the current position, as PX4 does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from mavreact.mission import commands
from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem
from sitl.geodesy import DEFAULT_HOME, Home, geodetic_to_ned

Vec3 = tuple[float, float, float]
MAX_STEPS = 200_000  # bound on items flown through DO_JUMPs
SPEED_RANGE_M_S = (0.01, 1000.0)  # the speeds an estimate takes
FRAME_SHORT = {mi.FRAME_GLOBAL: "amsl", mi.FRAME_GLOBAL_INT: "amsl", mi.FRAME_GLOBAL_RELATIVE_ALT: "home",
               mi.FRAME_GLOBAL_RELATIVE_ALT_INT: "home", mi.FRAME_GLOBAL_TERRAIN_ALT: "terrain",
               mi.FRAME_GLOBAL_TERRAIN_ALT_INT: "terrain", mi.FRAME_LOCAL_NED: "ned", mi.FRAME_MISSION: ""}


@dataclass(frozen=True)
class FlightLimits:
    """Speeds of the estimate (PX4 defaults: MPC_XY_CRUISE, MPC_Z_V_AUTO_UP, MPC_Z_V_AUTO_DN)."""

    cruise_m_s: float = 5.0
    climb_m_s: float = 3.0
    descend_m_s: float = 1.0

    def __post_init__(self) -> None:
        lo, hi = SPEED_RANGE_M_S
        for name in ("cruise_m_s", "climb_m_s", "descend_m_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and lo <= v <= hi):  # 1e-320 m/s made the time infinite: a traceback
                raise ValueError(f"{name} must be a number of m/s in [{lo:g}, {hi:g}], got {v!r}")


@dataclass(frozen=True)
class Leg:
    """One item: its target (NED metres from home, None for DO_ items), the distance flown to
    and at it (m) and the time spent (s) on its first visit, and how often it is flown."""

    item: MissionItem
    target_ned_m: Vec3 | None
    distance_m: float
    time_s: float
    visits: int


@dataclass(frozen=True)
class MissionSummary:
    """``speeds``: the horizontal speeds flown, (item that set it or None for the cruise speed,
    m/s) in the order first used; ``home_known``: False when the file names no home (the
    estimate then starts on the ground below the first position and counts no leg from home);
    ``warnings``: ``validate.start_warnings`` of the mission from this home."""

    legs: list[Leg]
    total_distance_m: float
    total_time_s: float
    home: Home
    limits: FlightLimits
    notes: list[str] = field(default_factory=list)
    speeds: list[tuple[int | None, float]] = field(default_factory=list)
    home_known: bool = True
    warnings: list[str] = field(default_factory=list)


def item_position_ned(item: MissionItem, home: Home) -> Vec3 | None:
    """NED metres of an item's position relative to ``home`` (None for MISSION-frame items)."""
    if item.frame == mi.FRAME_LOCAL_NED:
        return (float(item.x), float(item.y), float(item.z))
    if item.frame in mi.GLOBAL_FRAMES:
        relative = item.frame in mi.RELATIVE_ALT_FRAMES | mi.TERRAIN_FRAMES  # terrain: flat at home's altitude
        alt_amsl = home.alt_m + item.z if relative else item.z
        return geodetic_to_ned(item.lat_deg, item.lon_deg, alt_amsl, home)
    return None


def _move_time(a: Vec3, b: Vec3, speed: float, limits: FlightLimits) -> tuple[float, float]:
    h = math.hypot(b[0] - a[0], b[1] - a[1])
    dz = b[2] - a[2]
    vertical = (-dz / limits.climb_m_s) if dz < 0 else (dz / limits.descend_m_s)
    return math.sqrt(h * h + dz * dz), max(h / speed, vertical)


def _no_position(item: MissionItem) -> bool:
    return item.is_global and item.x == 0 and item.y == 0


def _fly(item: MissionItem, cur: Vec3, speed: float, home: Home, limits: FlightLimits) -> tuple[Vec3, float, float, float]:
    """(new position, distance m, time s, new speed) of flying one item from ``cur``."""
    c = item.command
    spec = commands.get(c)
    if c == mi.DO_CHANGE_SPEED:
        return cur, 0.0, 0.0, float(item.param2) if item.param2 > 0 and int(item.param1) in (0, 1) else speed
    if spec is None or spec.fly is None:
        return cur, 0.0, 0.0, speed
    if spec.position is commands.Position.NONE and c != mi.NAV_RETURN_TO_LAUNCH:
        waits = spec.fly is commands.flight.delay and math.isfinite(item.param1)
        return cur, 0.0, max(float(item.param1), 0.0) if waits else 0.0, speed  # a delay, a turn: here
    if c == mi.NAV_RETURN_TO_LAUNCH:
        over_home = (0.0, 0.0, cur[2])
        d1, t1 = _move_time(cur, over_home, speed, limits)
        d2, t2 = _move_time(over_home, (0.0, 0.0, 0.0), speed, limits)
        return (0.0, 0.0, 0.0), d1 + d2, t1 + t2, speed
    pos = item_position_ned(item, home) or cur
    if spec.position is commands.Position.OPTIONAL and (_no_position(item) or item.frame == mi.FRAME_MISSION):
        pos = (cur[0], cur[1], pos[2])  # lat/lon 0, 0: here, as the executor flies it
    if spec.fly is commands.flight.land:
        pos = (pos[0], pos[1], 0.0)
    if c == mi.NAV_LOITER_TURNS:
        r = abs(float(item.param3)) or 1.0
        dn, de = cur[0] - pos[0], cur[1] - pos[1]
        h = math.hypot(dn, de)
        un, ue = (dn / h, de / h) if h > 1e-9 else (0.0, 1.0)
        entry = (pos[0] + r * un, pos[1] + r * ue, pos[2])
        d, t = _move_time(cur, entry, speed, limits)
        arc = max(float(item.param1), 0.0) * 2.0 * math.pi * r
        return entry, d + arc, t + arc / speed, speed
    d, t = _move_time(cur, pos, speed, limits)
    if c in (mi.NAV_WAYPOINT, mi.NAV_LOITER_TIME, mi.NAV_SPLINE_WAYPOINT):
        t += max(float(item.param1), 0.0)
    return pos, d, t, speed


def summarize(items: list[MissionItem], home: Home | None = None, limits: FlightLimits = FlightLimits()) -> MissionSummary:
    """Fly ``items`` on paper from ``home`` and tabulate each leg. Without a home (a WPL home
    line of 0, 0, a plan without one) the vehicle's home is not known: positions are placed
    around the first global position, the flight starts on the ground below it and no leg from
    home is counted (a local-only mission uses PX4's default home: local positions need none).
    A home without altitude (NaN) counts AMSL altitudes from 0 m."""
    from .validate import start_warnings
    notes: list[str] = []
    warnings = start_warnings(items, home)
    terrain = next((it for it in items if it.frame in mi.TERRAIN_FRAMES), None)
    if terrain is not None:
        warnings.append(f"item {terrain.seq}: altitudes above terrain: the vehicle flies them over its terrain "
                        "(controller --terrain, SRTM tiles); without it, and in this estimate, the ground is flat "
                        "at home's altitude")
    home_known = home is not None
    cur: Vec3 = (0.0, 0.0, 0.0)
    if home is None:
        anchor = next((it for it in items if it.is_global and (it.x or it.y) and (spec := commands.get(it.command))
                       is not None and spec.position is not commands.Position.NONE), None)
        if anchor is None:
            home = Home(*DEFAULT_HOME)
        else:
            home = Home(anchor.lat_deg, anchor.lon_deg, 0.0)
            notes.append(f"counted from the ground below item {anchor.seq}")
    elif not math.isfinite(home.alt_m):
        home = Home(home.lat_deg, home.lon_deg, 0.0)
        notes.append("home has no altitude: AMSL altitudes counted from 0 m")
    first: dict[int, tuple[float, float]] = {}
    visits = [0] * len(items)
    jumps_left: dict[int, int] = {}
    speed = limits.cruise_m_s
    speeds: list[tuple[int | None, float]] = []
    total_d = total_t = 0.0
    i = steps = 0
    while 0 <= i < len(items) and steps < MAX_STEPS:
        steps += 1
        item = items[i]
        visits[i] += 1
        if item.command == mi.DO_JUMP:
            first.setdefault(i, (0.0, 0.0))
            count = int(item.param2)
            if count < 0:
                if i not in jumps_left:
                    notes.append(f"item {i} jumps for ever: the total counts one pass")
                jumps_left[i] = 0
            left = jumps_left.setdefault(i, max(count, 0))
            if left > 0:
                jumps_left[i] = left - 1
                i = int(item.param1)
            else:
                i += 1
            continue
        before = speed
        cur, d, t, speed = _fly(item, cur, speed, home, limits)
        if d > 0 and not any(v == before for _, v in speeds):
            speeds.append((None if not speeds and before == limits.cruise_m_s else _speed_setter(items, i), before))
        first.setdefault(i, (d, t))
        total_d += d
        total_t += t
        i += 1
    if steps >= MAX_STEPS:
        notes.append(f"stopped counting after {MAX_STEPS} items flown")
    legs = [Leg(it, item_position_ned(it, home), *first.get(k, (0.0, 0.0)), visits[k]) for k, it in enumerate(items)]
    return MissionSummary(legs, total_d, total_t, home, limits, notes, speeds, home_known, warnings)


def _speed_setter(items: list[MissionItem], before: int) -> int | None:
    """The DO_CHANGE_SPEED item that set the speed flown at item ``before`` (the last one
    before it in the file that sets a ground speed), None if none did."""
    for it in reversed(items[:before]):
        if it.command == mi.DO_CHANGE_SPEED and it.param2 > 0 and int(it.param1) in (0, 1):
            return it.seq
    return None


def format_speeds(summary: MissionSummary) -> str:
    """``5 m/s cruise`` or ``5 m/s cruise, 8 m/s from item 3 (DO_CHANGE_SPEED)``: the speeds used."""
    parts = []
    for seq, v in summary.speeds or [(None, summary.limits.cruise_m_s)]:
        parts.append(f"{v:g} m/s cruise" if seq is None else f"{v:g} m/s from item {seq} (DO_CHANGE_SPEED)")
    return ", ".join(parts)


def describe_params(item: MissionItem) -> str:
    """The meaningful params of an item, in words (the command table's ``describe``)."""
    spec = commands.get(item.command)
    if spec is None or spec.describe is None:
        return "" if spec is None or spec.loadable else "refused: " + spec.note
    return spec.describe(item)


def format_duration(seconds: float) -> str:
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    if h:
        return f"{h} h {m:02d} min"
    return f"{m} min {s:02d} s" if m else f"{s} s"


def render_summary(summary: MissionSummary, title: str = "mission"):
    """A rich Table of the summary (one row per item, totals in the caption)."""
    from rich import box
    from rich.table import Table

    from mavreact.mission.files.checks import command_name, format_deg_e7, frame_name

    table = Table(title=title, title_justify="left", caption_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    for name, justify, wrap in (("#", "right", False), ("command", "left", False), ("lat / N m", "right", False),
                                ("lon / E m", "right", False), ("alt m", "right", False),
                                ("ref", "left", False), ("what", "left", True), ("leg m", "right", False),
                                ("time s", "right", False)):
        table.add_column(name, justify=justify, no_wrap=not wrap)  # type: ignore[arg-type]
    for leg in summary.legs:
        it = leg.item
        spec = commands.get(it.command)
        if spec is not None and spec.position is commands.Position.NONE and it.command != mi.NAV_RETURN_TO_LAUNCH:
            x = y = z = ""  # a DO or condition item: its x/y/z are no position
        elif it.is_global:
            x, y, z = format_deg_e7(int(it.x)), format_deg_e7(int(it.y)), f"{it.z:g}"
        elif it.frame == mi.FRAME_LOCAL_NED:
            x, y, z = f"{it.x:g}", f"{it.y:g}", f"{it.z:g}"
        else:
            x = y = z = ""
        what = describe_params(it)
        if it.autocontinue == 0 and spec is not None and spec.kind is commands.Kind.NAV:
            what = (what + ", " if what else "") + "holds until continued (autocontinue 0)"
        if leg.visits > 1:
            what = (what + ", " if what else "") + f"flown {leg.visits} times"
        elif leg.visits == 0:
            what = (what + ", " if what else "") + "never reached"
        spec = commands.get(it.command)
        nav = spec is not None and spec.kind is commands.Kind.NAV
        ref = FRAME_SHORT.get(it.frame, frame_name(it.frame)) if x else ""
        table.add_row(str(it.seq), command_name(it.command), x, y, z, ref, what,
                      f"{leg.distance_m:.1f}" if nav else "", f"{leg.time_s:.1f}" if nav else "")
    lim = summary.limits
    caption = ("ref: alt above home, amsl, or local NED (N, E, down). "
               f"{len(summary.legs)} items, {summary.total_distance_m:.1f} m, about "
               f"{format_duration(summary.total_time_s)} at {format_speeds(summary)} "
               f"(climb {lim.climb_m_s:g}, descend {lim.descend_m_s:g} m/s, acceleration not counted); "
               + (f"home {summary.home.lat_deg:.7f}, {summary.home.lon_deg:.7f}, {summary.home.alt_m:g} m"
                  if summary.home_known else "home: the vehicle's"))
    for note in summary.notes:
        caption += f"; {note}"
    table.caption = caption
    return table

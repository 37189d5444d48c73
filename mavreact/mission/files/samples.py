"""The sample missions of ``mission_files/``, generated (``python -m mavreact.mission.files.samples DIR``).

All are global, altitudes relative to home (``GLOBAL_RELATIVE_ALT``): that is what PX4,
QGroundControl and MAVProxy all fly and display, and it places the mission around wherever
the vehicle's home is set. Points are given in metres north/east of PX4's default home
(47.397742 N, 8.545594 E, 488 m) and converted with ``sitl.geodesy`` to degE7. Each degE7 value
is one whose decimal text MAVProxy's ``wp load`` (which truncates ``lat * 1e7``) reads back
unchanged, so that the MAVProxy round trip is exact too; the nudge is at most 1e-7 deg (1 cm).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem
from sitl.geodesy import DEFAULT_HOME, Home, ned_to_geodetic
from sitl.units import deg_to_e7, deg_to_e7_truncated

from . import save_mission
from .checks import format_deg_e7, to_float32

HOME = Home(*DEFAULT_HOME)
REL = mi.FRAME_GLOBAL_RELATIVE_ALT


def mavproxy_safe_e7(value_e7: int) -> int:
    """The degE7 integer nearest ``value_e7`` that MAVProxy's int(float(text) * 1e7) keeps."""
    for delta in (0, 1, -1, 2, -2, 3, -3):
        v = value_e7 + delta
        if deg_to_e7_truncated(float(format_deg_e7(v))) == v:
            return v
    return value_e7


def offset_e7(north_m: float, east_m: float, home: Home = HOME) -> tuple[int, int]:
    """degE7 latitude/longitude of a point ``north_m``/``east_m`` of ``home``."""
    lat, lon, _ = ned_to_geodetic(north_m, east_m, 0.0, home)
    return mavproxy_safe_e7(deg_to_e7(lat)), mavproxy_safe_e7(deg_to_e7(lon))


def _nav(command: int, north_m: float, east_m: float, alt_m: float, *params: float) -> MissionItem:
    lat, lon = offset_e7(north_m, east_m)
    p = [to_float32(v) for v in (list(params) + [0.0] * 4)[:4]]
    return MissionItem(0, REL, command, param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=lat, y=lon,
                       z=to_float32(alt_m))


def _speed(speed_m_s: float) -> MissionItem:
    """DO_CHANGE_SPEED: ground speed (param1 = 1) ``speed_m_s``, throttle unchanged (-1)."""
    return MissionItem(0, mi.FRAME_MISSION, mi.DO_CHANGE_SPEED, param1=1.0, param2=to_float32(speed_m_s), param3=-1.0)


def _numbered(items: list[MissionItem]) -> list[MissionItem]:
    return [it.replace(seq=i) for i, it in enumerate(items)]


def paper_case1() -> list[MissionItem]:
    """Take off to 10 m, then the paper's set-point p_d = [5, 5, -10] NED; hold 10 s there."""
    return _numbered([
        _nav(mi.NAV_TAKEOFF, 0.0, 0.0, 10.0),
        _nav(mi.NAV_WAYPOINT, 5.0, 5.0, 10.0, 10.0, 0.5, 0.0, 0.0),  # hold 10 s, accept 0.5 m, yaw 0 (north)
    ])


def paper_case2() -> list[MissionItem]:
    """The paper's circle: radius c1 = 10 m at 10 m height around home at c2 = 0.15 rad/s
    (1.5 m/s), counter-clockwise seen from above as p_d = [c1 sin c2t, c1 cos c2t, c3] turns
    (MAVLink: negative radius = counter-clockwise), two turns, then land at home."""
    return _numbered([
        _nav(mi.NAV_TAKEOFF, 0.0, 0.0, 10.0),
        _speed(1.5),
        _nav(mi.NAV_LOITER_TURNS, 0.0, 0.0, 10.0, 2.0, 0.0, -10.0, 0.0),
        _nav(mi.NAV_LAND, 0.0, 0.0, 0.0),
    ])


def square(side_m: float = 20.0, alt_m: float = 10.0) -> list[MissionItem]:
    """Take off, fly a square of ``side_m`` centred on home (NE, SE, SW, NW, NE), return home."""
    h = side_m / 2.0
    corners = [(h, h), (-h, h), (-h, -h), (h, -h), (h, h)]
    return _numbered([_nav(mi.NAV_TAKEOFF, 0.0, 0.0, alt_m)]
                     + [_nav(mi.NAV_WAYPOINT, n, e, alt_m, 0.0, 1.0) for n, e in corners]
                     + [MissionItem(0, REL, mi.NAV_RETURN_TO_LAUNCH)])


def demo() -> list[MissionItem]:
    """About a minute of flying: take off, three waypoints, a loiter circle, land at home."""
    return _numbered([
        _nav(mi.NAV_TAKEOFF, 0.0, 0.0, 10.0),
        _nav(mi.NAV_WAYPOINT, 20.0, 0.0, 10.0, 1.0, 1.0),
        _nav(mi.NAV_WAYPOINT, 20.0, 20.0, 15.0, 1.0, 1.0),
        _nav(mi.NAV_WAYPOINT, 0.0, 20.0, 10.0, 1.0, 1.0),
        _speed(3.0),
        _nav(mi.NAV_LOITER_TURNS, 10.0, 10.0, 10.0, 1.0, 0.0, 8.0, 0.0),
        _speed(5.0),
        _nav(mi.NAV_LAND, 0.0, 0.0, 0.0),
    ])


def stress(count: int = 1000) -> list[MissionItem]:
    """``count`` items: take off, a lawn-mower pattern of waypoints 10 m apart over 200 m x 200 m
    with a speed change every 100 items and a 2 s loiter every 50, then land at home."""
    body: list[MissionItem] = []
    k = 0
    while len(body) < count - 2:
        i = len(body) + 1
        if i % 100 == 0:
            body.append(_speed(3.0 + (i // 100) % 5))
        elif i % 50 == 0:
            row, col = divmod(k, 21)
            body.append(_nav(mi.NAV_LOITER_TIME, -100.0 + 10.0 * (row % 21), _col(row, col), 20.0, 2.0))
        else:
            row, col = divmod(k, 21)
            alt = 15.0 + 5.0 * math.sin(k / 10.0)
            body.append(_nav(mi.NAV_WAYPOINT, -100.0 + 10.0 * (row % 21), _col(row, col), round(alt, 2), 0.0, 1.0))
            k += 1
    return _numbered([_nav(mi.NAV_TAKEOFF, 0.0, 0.0, 15.0)] + body + [_nav(mi.NAV_LAND, 0.0, 0.0, 0.0)])


def _col(row: int, col: int) -> float:
    east = -100.0 + 10.0 * col
    return east if row % 2 == 0 else -east


SAMPLES = {
    "paper_case1.waypoints": paper_case1,
    "paper_case2.waypoints": paper_case2,
    "square.waypoints": square,
    "square.plan": square,
    "stress_1000.waypoints": stress,
    "demo.waypoints": demo,
}


def write_samples(directory: str | Path) -> list[Path]:
    out = []
    for name, make in SAMPLES.items():
        path = Path(directory) / name
        save_mission(path, make(), HOME)
        out.append(path)
    return out


if __name__ == "__main__":  # pragma: no cover
    for p in write_samples(sys.argv[1] if len(sys.argv) > 1 else "mission_files"):
        print(p)

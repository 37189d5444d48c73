"""Checks and conversions shared by the file readers and writers.

A reader turns each row of numbers (``frame, command, param1..4, x, y, z``) into a
:class:`MissionItem` with :func:`build_item`, recording every problem it finds. Values are
kept at exactly the precision MAVLink's ``MISSION_ITEM_INT`` carries, so that a file, its
upload and its download hold identical items: params and ``z`` as float32, latitude and
longitude as degE7 integers, local x/y on the 0.1 mm grid (metres x 1e4 as int32).
Writers print the shortest text that reads back to the same value (degE7 as an exact
decimal, float32 values with at most 9 significant digits).
"""
from __future__ import annotations

import math
import struct
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem

from .problems import Problems

INT32_MAX = 2**31 - 1
FLOAT32_MAX = 3.4028234663852886e38

FRAME_NAMES = {
    mi.FRAME_GLOBAL: "GLOBAL",
    mi.FRAME_LOCAL_NED: "LOCAL_NED",
    mi.FRAME_MISSION: "MISSION",
    mi.FRAME_GLOBAL_RELATIVE_ALT: "GLOBAL_RELATIVE_ALT",
    mi.FRAME_GLOBAL_INT: "GLOBAL_INT",
    mi.FRAME_GLOBAL_RELATIVE_ALT_INT: "GLOBAL_RELATIVE_ALT_INT",
}

# MAVLink allows NaN in param4 (yaw) of these: "NaN to use the current system yaw heading mode".
# QGroundControl writes such yaws as null in .plan files and MAVProxy as "nan".
YAW_NAN_ALLOWED = frozenset({mi.NAV_WAYPOINT, mi.NAV_TAKEOFF, mi.NAV_LAND})

FIELDS = ("param1", "param2", "param3", "param4", "x", "y", "z")


def field_label(name: str, frame: int | None) -> str:
    """A field's name as a user knows it for the item's frame (``latitude`` for global x)."""
    if frame in mi.GLOBAL_FRAMES:
        return {"x": "latitude", "y": "longitude", "z": "altitude"}.get(name, name)
    if frame == mi.FRAME_LOCAL_NED:
        return {"x": "north (x)", "y": "east (y)", "z": "down (z)"}.get(name, name)
    return {"x": "param5 (x)", "y": "param6 (y)", "z": "param7 (z)"}.get(name, name)


def frame_name(frame: int) -> str:
    return FRAME_NAMES.get(frame) or _enum_name("MAV_FRAME", frame, "MAV_FRAME_")


def command_name(command: int) -> str:
    return mi.COMMAND_NAMES.get(command) or _enum_name("MAV_CMD", command, "MAV_CMD_")


def _enum_name(enum: str, value: int, prefix: str) -> str:
    entry = mavlink.enums.get(enum, {}).get(value)
    if entry is None or entry.name.endswith("_ENUM_END"):
        return "not a MAVLink value"
    return entry.name.removeprefix(prefix)


def to_float32(value: float) -> float:
    """The float32 nearest ``value``, as a Python float (NaN stays NaN)."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def is_float32(value: float) -> bool:
    return math.isnan(value) or to_float32(value) == value


def format_real(value: float) -> str:
    """Shortest text for ``value``: integers without a point, float32 values with the fewest
    digits that read back to the same float32, anything else as Python's ``repr``."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value == int(value) and abs(value) < 1e15:
        return str(int(value))
    if is_float32(value):
        for digits in range(1, 10):
            text = f"{value:.{digits}g}"
            if to_float32(float(text)) == value:
                return text
    return repr(value)


def format_deg_e7(value: int) -> str:
    """Exact decimal degrees of a degE7 integer: ``473977420`` -> ``47.397742``."""
    sign = "-" if value < 0 else ""
    whole, frac = divmod(abs(int(value)), 10**7)
    text = f"{frac:07d}".rstrip("0")
    return f"{sign}{whole}.{text or '0'}"


def deg_to_e7(deg: float) -> int:
    return int(round(deg * 1e7))


def item_values(item: MissionItem) -> tuple[float, ...]:
    """param1..4, x, y, z of an item in file units (degrees for global x/y)."""
    if item.is_global:
        x, y = item.x / 1e7, item.y / 1e7
    else:
        x, y = item.x, item.y
    return (item.param1, item.param2, item.param3, item.param4, x, y, item.z)


def formatted_values(item: MissionItem) -> list[str]:
    """param1..4, x, y, z as text, exact at wire precision."""
    if item.is_global:
        xs, ys = format_deg_e7(int(item.x)), format_deg_e7(int(item.y))
    elif item.frame == mi.FRAME_MISSION:
        xs, ys = str(int(item.x)), str(int(item.y))
    else:
        xs, ys = format_real(item.x), format_real(item.y)
    return [format_real(p) for p in (item.param1, item.param2, item.param3, item.param4)] + [xs, ys, format_real(item.z)]


def build_item(seq: int, frame: int, command: int, current: int, autocontinue: int,
               values: dict[str, float], where: Callable[[str], str], problems: Problems) -> MissionItem | None:
    """Check one item's raw values and build it at wire precision.

    ``values`` maps ``param1..param4, x, y, z`` to floats (x/y in degrees for global frames,
    metres for LOCAL_NED); ``where(field)`` names the location of a field (or of the whole
    item for ``""``). Returns None (and records problems) if anything is wrong.
    """
    before = len(problems.found)
    if frame not in mi.SUPPORTED_FRAMES:
        problems.add(where("frame"), f"unknown frame {frame} ({frame_name(frame)}); supported frames are "
                     + ", ".join(f"{k} {v}" for k, v in sorted(FRAME_NAMES.items())))
    if command not in mi.SUPPORTED_COMMANDS:
        problems.add(where("command"), f"unknown command {command} ({command_name(command)}); supported commands are "
                     + ", ".join(f"{k} {v}" for k, v in sorted(mi.COMMAND_NAMES.items())))
    for name in FIELDS:
        v = values[name]
        label = field_label(name, frame)
        if math.isnan(v):
            if not (name == "param4" and command in YAW_NAN_ALLOWED):
                problems.add(where(name), f"{label} is NaN (not a number); only the yaw (param4) of "
                             "WAYPOINT, TAKEOFF and LAND may be NaN")
        elif math.isinf(v):
            problems.add(where(name), f"{label} is infinite")
        elif name not in ("x", "y") and abs(v) > FLOAT32_MAX:
            problems.add(where(name), f"{label} = {v!r} is too large for MAVLink (float32)")
    x, y = values["x"], values["y"]
    if frame in mi.GLOBAL_FRAMES:
        if math.isfinite(x) and not -90.0 <= x <= 90.0:
            problems.add(where("x"), f"latitude {x!r} is out of range [-90, 90]")
        if math.isfinite(y) and not -180.0 <= y <= 180.0:
            problems.add(where("y"), f"longitude {y!r} is out of range [-180, 180]")
    elif frame == mi.FRAME_LOCAL_NED:
        for name, v in (("x", x), ("y", y)):
            if math.isfinite(v) and abs(v * mi.LOCAL_SCALE) > INT32_MAX:
                problems.add(where(name), f"{field_label(name, frame)} = {v!r} m is beyond MAVLink's "
                             f"local range of +-{INT32_MAX / mi.LOCAL_SCALE:.0f} m")
    elif frame == mi.FRAME_MISSION:
        for name, v in (("x", x), ("y", y)):
            if math.isfinite(v) and (v != int(v) or abs(v) > INT32_MAX):
                problems.add(where(name), f"{field_label(name, frame)} = {v!r} must be a whole number "
                             "in a MISSION-frame item (it is sent as an int32)")
    if len(problems.found) > before:
        return None
    if frame in mi.GLOBAL_FRAMES:
        wx, wy = deg_to_e7(x), deg_to_e7(y)
    elif frame == mi.FRAME_LOCAL_NED:
        wx, wy = round(x * mi.LOCAL_SCALE) / mi.LOCAL_SCALE, round(y * mi.LOCAL_SCALE) / mi.LOCAL_SCALE
    else:
        wx, wy = int(x), int(y)
    p = [to_float32(values[f"param{i}"]) for i in range(1, 5)]
    return MissionItem(seq=seq, frame=frame, command=command, current=current, autocontinue=autocontinue,
                       param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=wx, y=wy,
                       z=to_float32(values["z"]))


def check_jumps(items: list[MissionItem], where_item: Callable[[int], str], problems: Problems,
                shown_seq: Callable[[int], int] = lambda s: s) -> None:
    """DO_JUMP targets (param1, mission numbering) must be whole numbers naming an item."""
    for it in items:
        if it.command != mi.DO_JUMP:
            continue
        target = it.param1
        if target != int(target) or not 0 <= int(target) < len(items):
            problems.add(where_item(it.seq), f"DO_JUMP to item {format_real(shown_seq(target))}, "
                         "which is not an item of this mission")
        if it.param2 != int(it.param2) or it.param2 < -1:
            problems.add(where_item(it.seq), f"DO_JUMP repeat count {format_real(it.param2)} must be a "
                         "whole number >= 0 (or -1 for ever)")


def same_items(a: list[MissionItem], b: list[MissionItem], *, compare_current: bool = False) -> bool:
    """True if two missions hold the same items (NaN equals NaN; ``current`` ignored by default,
    since a vehicle reports its own current item on download)."""
    if len(a) != len(b):
        return False
    return all(item_key(p, compare_current) == item_key(q, compare_current) for p, q in zip(a, b))


def item_key(it: MissionItem, compare_current: bool = False) -> tuple:
    def f(v: float):
        return "nan" if isinstance(v, float) and math.isnan(v) else v
    return (it.seq, it.frame, it.command, it.current if compare_current else 0, it.autocontinue,
            f(it.param1), f(it.param2), f(it.param3), f(it.param4), f(it.x), f(it.y), f(it.z), it.mission_type)

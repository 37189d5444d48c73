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

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavreact.mission import commands
from mavreact.mission import items as mi
from mavreact.mission.commands import command_name  # noqa: F401  (the name every file reader uses)
from mavreact.mission.items import MissionItem
from mavreact.mission.validate import frame_label, jump_tags, validate_item
from sitl.units import DEG_E7_PER_DEG, deg_to_e7, e7_to_deg

from .problems import Problems

INT32_MAX = 2**31 - 1
FLOAT32_MAX = 3.4028234663852886e38

FIELDS = ("param1", "param2", "param3", "param4", "x", "y", "z")


def field_label(name: str, frame: int | None) -> str:
    """A field's name as a user knows it for the item's frame (``latitude`` for global x)."""
    if frame in mi.GLOBAL_FRAMES:
        return {"x": "latitude", "y": "longitude", "z": "altitude"}.get(name, name)
    if frame in mi.LOCAL_FRAMES:
        return {"x": "north (x)", "y": "east (y)", "z": "down (z)"}.get(name, name)
    return {"x": "param5 (x)", "y": "param6 (y)", "z": "param7 (z)"}.get(name, name)


def frame_name(frame: int) -> str:
    return frame_label(frame)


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
    whole, frac = divmod(abs(int(value)), DEG_E7_PER_DEG)
    text = f"{frac:07d}".rstrip("0")
    return f"{sign}{whole}.{text or '0'}"


def item_values(item: MissionItem) -> tuple[float, ...]:
    """param1..4, x, y, z of an item in file units (degrees for global x/y)."""
    if item.is_global:
        x, y = e7_to_deg(item.x), e7_to_deg(item.y)
    else:
        x, y = item.x, item.y
    return (item.param1, item.param2, item.param3, item.param4, x, y, item.z)


def formatted_values(item: MissionItem) -> list[str]:
    """param1..4, x, y, z as text, exact at wire precision."""
    if item.is_global:
        xs, ys = format_deg_e7(int(item.x)), format_deg_e7(int(item.y))
    elif item.frame in mi.LOCAL_FRAMES:
        xs, ys = format_real(item.x), format_real(item.y)
    else:
        xs, ys = str(int(item.x)), str(int(item.y))
    return [format_real(p) for p in (item.param1, item.param2, item.param3, item.param4)] + [xs, ys, format_real(item.z)]


def build_item(seq: int, frame: int, command: int, current: int, autocontinue: int,
               values: dict[str, float], where: Callable[[str], str], problems: Problems) -> MissionItem | None:
    """Check one item's raw values and build it at wire precision; at most one problem per item.

    ``values`` maps ``param1..param4, x, y, z`` to floats (x/y in degrees for global frames,
    metres for local frames; NaN x/y of other frames become 0, as MAVSDK and QGroundControl
    send them); ``where(field)`` names the location of a field (or of the whole item for
    ``""``). Returns None (and records the problem) if the command is refused or a value cannot
    be carried; ``check_items`` then checks the items as the vehicle does.
    """
    reason = commands.refusal(command)
    if reason:
        problems.add(where("command"), f"command {reason}")
        return None
    problem = _representable(frame, values, command)
    if problem:
        problems.add(where(problem[0]), problem[1])
        return None
    x, y = values["x"], values["y"]
    if frame not in mi.GLOBAL_FRAMES and frame not in mi.LOCAL_FRAMES:
        stray = [(n, v) for n, v in (("x", x), ("y", y)) if math.isfinite(v) and not _int32(v)]
        if stray:  # the command never reads them (MAVLink: "Empty"/"Reserved"); as the autopilots: ignored
            problems.warn(where(stray[0][0]), f"{command_name(command)} does not read param5/param6; their "
                          f"values ({', '.join(format_real(v) for _, v in stray)}) are ignored and sent as 0")
            x, y = (0.0 if (math.isfinite(v) and not _int32(v)) else v for v in (x, y))
    if frame in mi.GLOBAL_FRAMES:
        wx, wy = deg_to_e7(x), deg_to_e7(y)
    elif frame in mi.LOCAL_FRAMES:
        wx, wy = round(x * mi.LOCAL_SCALE) / mi.LOCAL_SCALE, round(y * mi.LOCAL_SCALE) / mi.LOCAL_SCALE
    else:
        wx, wy = (int(v) if math.isfinite(v) else 0 for v in (x, y))
    p = [to_float32(values[f"param{i}"]) for i in range(1, 5)]
    return MissionItem(seq=seq, frame=frame, command=command, current=current, autocontinue=autocontinue,
                       param1=p[0], param2=p[1], param3=p[2], param4=p[3], x=wx, y=wy, z=to_float32(values["z"]))


def check_items(items: list[MissionItem], wheres: dict, problems: Problems, skip: set[int] = frozenset()) -> None:
    """The vehicle's own check of every item (``validate.validate_item``, as on upload), one
    problem per item at the field it names; ``wheres[seq](field)`` locates a field."""
    count = len(items)
    for it in items:
        if it.seq in skip:
            continue
        verdict = validate_item(it, count)
        if not verdict.ok:
            text = verdict.reason.split(": ", 1)[1] if verdict.reason.startswith("item ") else verdict.reason
            if verdict.field:
                text = text.removeprefix(f"{verdict.field}: ")
            problems.add(wheres[it.seq](verdict.field), _file_words(text, verdict.field, it.frame))
    verdict = jump_tags(items)
    if not verdict.ok and not skip:
        seq = int(verdict.reason.split()[1])
        problems.add(wheres[seq]("param1"), verdict.reason.split(": ", 1)[1])


def _file_words(text: str, field: str, frame: int) -> str:
    """The vehicle's reason, with the field named as the file's reader knows it."""
    return text  # the location already names the field


def _int32(v: float) -> bool:
    return v == int(v) and abs(v) <= INT32_MAX


def _positional(command: int) -> bool:
    """A command that flies to a position: in a frame without one it is refused for its frame
    (``validate_item``), which is the reason to give, not its x/y."""
    spec = commands.get(command)
    return spec is not None and spec.position is not commands.Position.NONE


def reads_xy(command: int) -> bool:
    """Whether a command reads param5/param6 (x/y): not when MAVLink's definition of both is
    "Empty" or "Reserved" (DO_CHANGE_SPEED, DO_JUMP, DO_SET_SERVO, CONDITION_DELAY, ...)."""
    entry = mavlink.enums["MAV_CMD"].get(int(command))
    if entry is None:
        return True
    texts = [str(entry.param.get(k, "")).strip().lower() for k in (5, 6)]
    return not all(t == "" or t.startswith(("empty", "reserved")) for t in texts)


def _representable(frame: int, values: dict[str, float], command: int | None = None) -> tuple[str, str] | None:
    """(field, problem) of the first value MISSION_ITEM_INT cannot carry, or None."""
    if frame not in mi.SUPPORTED_FRAMES and frame not in mi.LOCAL_FRAMES and frame_label(frame) == "not a MAVLink value":
        return "frame", f"unknown frame {frame} (not a MAVLink value)"
    x, y = values["x"], values["y"]
    for name in FIELDS:
        v = values[name]
        label = field_label(name, frame)
        if math.isinf(v):
            return name, f"{label} is infinite"
        if name not in ("x", "y") and math.isfinite(v) and abs(v) > FLOAT32_MAX:
            return name, f"{label} = {v!r} is too large for MAVLink (float32)"
    if frame in mi.GLOBAL_FRAMES:
        if math.isnan(x) or math.isnan(y):
            return ("x" if math.isnan(x) else "y"), f"{field_label('x' if math.isnan(x) else 'y', frame)} is NaN (not a number)"
        if not -90.0 <= x <= 90.0:
            return "x", f"latitude {x!r} is out of range [-90, 90]"
        if not -180.0 <= y <= 180.0:
            return "y", f"longitude {y!r} is out of range [-180, 180]"
    elif frame in mi.LOCAL_FRAMES:
        for name, v in (("x", x), ("y", y)):
            if math.isnan(v):
                return name, f"{field_label(name, frame)} is NaN (not a number)"
            if abs(v * mi.LOCAL_SCALE) > INT32_MAX:
                return name, (f"{field_label(name, frame)} = {v!r} m is beyond MAVLink's "
                              f"local range of +-{INT32_MAX / mi.LOCAL_SCALE:.0f} m")
    elif command is None or (reads_xy(command) and not _positional(command)):
        for name, v in (("x", x), ("y", y)):
            if math.isfinite(v) and (v != int(v) or abs(v) > INT32_MAX):
                return name, (f"{field_label(name, frame)} = {v!r} must be a whole number "
                              "in a MISSION-frame item (it is sent as an int32)")
    return None


def check_jumps(items: list[MissionItem], where_item: Callable[[int], str], problems: Problems,
                shown_seq: Callable[[int], int] = lambda s: s) -> set[int]:
    """DO_JUMP targets (param1, mission numbering) must be whole numbers naming an item; the
    items with a problem are returned."""
    before = len(problems.found)
    bad: set[int] = set()
    for it in items:
        if it.command != mi.DO_JUMP:
            continue
        target = it.param1
        if not math.isfinite(target) or target != int(target) or not 0 <= int(target) < len(items):
            problems.add(where_item(it.seq), f"DO_JUMP to item {format_real(shown_seq(target))}, "
                         "which is not an item of this mission")
        elif not math.isfinite(it.param2) or it.param2 != int(it.param2) or it.param2 < -1:
            problems.add(where_item(it.seq), f"DO_JUMP repeat count {format_real(it.param2)} must be a "
                         "whole number >= 0 (or -1 for ever)")
        if len(problems.found) > before:
            bad.add(it.seq)
            before = len(problems.found)
    return bad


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

"""QGroundControl ``.plan`` files (JSON, plan file version 1, mission version 2).

Read: ``mission.items`` of type ``SimpleItem`` (``command``, ``frame``, ``params`` = 7 values
param1..4, lat/x, lon/y, alt/z with ``null`` for NaN, ``autoContinue``, ``doJumpId``) and the
older form with 4 ``params`` plus ``coordinate``. ``DO_JUMP`` param1 names the target's
``doJumpId`` (as QGroundControl writes it) and becomes the target's mission index.
``mission.plannedHomePosition`` is home. Complex items (surveys, corridor and structure
scans, landing patterns) are refused: mavreact flies simple items only, and silently dropping
part of a plan would fly something else than planned. ``geoFence`` and ``rallyPoints`` are
read by ``plan_areas`` (their problems are reported with the mission's).

Write: the same layout as QGroundControl (``doJumpId`` = index + 1), firmware PX4, vehicle
type quadrotor.
"""
from __future__ import annotations

import json
import math

from mavreact.mission import items as mi
from mavreact.mission.items import MissionItem
from sitl.geodesy import Home

from .checks import build_item, check_jumps, format_real, item_values
from .problems import Problems

FIRMWARE_PX4 = 12  # MAV_AUTOPILOT_PX4
VEHICLE_QUADROTOR = 2  # MAV_TYPE_QUADROTOR
DEFAULT_HOVER_SPEED_M_S = 5.0
DEFAULT_CRUISE_SPEED_M_S = 15.0


def read_plan(text: str, source: str) -> tuple[list[MissionItem], Home | None, float | None]:
    """Parse a .plan JSON text: (mission items, planned home or None, hover speed m/s or None).

    Raises :class:`MissionFileError` listing every problem with its JSON path.
    """
    problems = Problems(source)
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        line = getattr(exc, "lineno", None)
        where = f"line {line} column {exc.colno}" if line is not None else "file"  # type: ignore[attr-defined]
        problems.add(where, f"not valid JSON: {getattr(exc, 'msg', exc)}")
        problems.raise_if_any()
    if not isinstance(doc, dict):
        problems.add("(top)", "a .plan file is a JSON object")
        problems.raise_if_any()
    if doc.get("fileType") != "Plan":
        problems.add("fileType", f"is {doc.get('fileType')!r}, a QGroundControl plan has \"Plan\"")
    _refuse_fence_and_rally(doc, problems)
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        problems.add("mission.items", "missing: a plan needs a mission object with an items list")
        problems.raise_if_any()
    home = _read_home(mission.get("plannedHomePosition"), problems)
    speed = mission.get("hoverSpeed")
    speed = float(speed) if isinstance(speed, (int, float)) and not isinstance(speed, bool) and speed > 0 else None
    items: list[MissionItem] = []
    jump_ids: dict[int, int] = {}
    jumps: list[tuple[int, int | None]] = []
    for i, raw in enumerate(mission["items"]):
        path = f"mission.items[{i}]"
        item = _read_item(len(items), raw, path, problems)
        if item is None:
            items.append(None)  # type: ignore[arg-type]  # keep indices; an error is raised below
            continue
        if isinstance(raw.get("doJumpId"), int):
            jump_ids[raw["doJumpId"]] = item.seq
        if item.command == mi.DO_JUMP:
            jumps.append((item.seq, i))
        items.append(item)
    if not problems:
        for seq, i in jumps:
            target_id = items[seq].param1
            if target_id == int(target_id) and int(target_id) in jump_ids:
                items[seq] = items[seq].replace(param1=float(jump_ids[int(target_id)]))
            else:
                problems.add(f"mission.items[{i}].params[0]", f"DO_JUMP to doJumpId {format_real(target_id)}, "
                             "which no item of this plan has")
        if not problems:
            check_jumps(items, lambda s: f"mission.items[{s}]", problems)
    problems.raise_if_any()
    return items, home, speed


def _reject_constant(name: str):
    raise ValueError(f"{name} is not allowed in JSON (write null for NaN)")


def _refuse_fence_and_rally(doc: dict, problems: Problems) -> None:
    """``geoFence`` and ``rallyPoints`` are read by ``plan_areas.read_plan_areas``; their
    problems are reported here with the mission's."""
    from .plan_areas import check_areas
    check_areas(doc, problems)


def _read_home(value, problems: Problems) -> Home | None:
    if value is None:
        return None
    if (not isinstance(value, list) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        problems.add("mission.plannedHomePosition", "must be [latitude, longitude, altitude]")
        return None
    lat, lon, alt = (float(v) for v in value)
    if not -90 <= lat <= 90:
        problems.add("mission.plannedHomePosition[0]", f"latitude {lat!r} is out of range [-90, 90]")
    if not -180 <= lon <= 180:
        problems.add("mission.plannedHomePosition[1]", f"longitude {lon!r} is out of range [-180, 180]")
    return Home(lat, lon, alt)


def _number(value, path: str, problems: Problems, *, null_is_nan: bool = False) -> float | None:
    if value is None and null_is_nan:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        problems.add(path, f"{json.dumps(value)} is not a number")
        return None
    return float(value)


def _whole(value, path: str, problems: Problems) -> int | None:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value == int(value):
            return int(value)
        problems.add(path, f"{json.dumps(value)} is not a whole number")
        return None
    return value


def _read_item(seq: int, raw, path: str, problems: Problems) -> MissionItem | None:
    if not isinstance(raw, dict):
        problems.add(path, "a mission item must be a JSON object")
        return None
    kind = raw.get("type")
    if kind == "ComplexItem":
        what = raw.get("complexItemType", "unknown")
        problems.add(path, f"complex item {what!r}: complex items (surveys, corridor and structure scans, "
                     "landing patterns) are not supported; only simple items (waypoints, takeoff, land, "
                     "loiter, ...) can be flown")
        return None
    if kind != "SimpleItem":
        problems.add(f"{path}.type", f"{json.dumps(kind)}: expected \"SimpleItem\"")
        return None
    before = len(problems.found)
    command = _whole(raw.get("command"), f"{path}.command", problems)
    frame = _whole(raw.get("frame"), f"{path}.frame", problems)
    auto = raw.get("autoContinue", True)
    if not isinstance(auto, bool):
        problems.add(f"{path}.autoContinue", f"{json.dumps(auto)} must be true or false")
    params = raw.get("params")
    coordinate = raw.get("coordinate")
    names = ("param1", "param2", "param3", "param4", "x", "y", "z")
    values: dict[str, float] = {}
    locations: dict[str, str] = {}
    if isinstance(params, list) and len(params) == 7:
        sources = [(f"{path}.params[{k}]", params[k]) for k in range(7)]
    elif isinstance(params, list) and len(params) == 4 and isinstance(coordinate, list) and len(coordinate) == 3:
        sources = [(f"{path}.params[{k}]", params[k]) for k in range(4)]
        sources += [(f"{path}.coordinate[{k}]", coordinate[k]) for k in range(3)]
    else:
        problems.add(f"{path}.params", "must be a list of 7 numbers (param1..4, latitude/x, longitude/y, altitude/z)")
        return None
    for name, (where, v) in zip(names, sources):
        locations[name] = where
        number = _number(v, where, problems, null_is_nan=True)
        if number is not None:
            values[name] = number
    if len(problems.found) > before:
        return None
    return build_item(seq, frame, command, 0, int(auto), values,
                      lambda name: locations.get(name) or f"{path}.{name or ''}".rstrip("."), problems)


def format_plan(items: list[MissionItem], home: Home | None, hover_speed_m_s: float = DEFAULT_HOVER_SPEED_M_S) -> str:
    """The .plan JSON text of a mission (QGroundControl's layout; NaN written as null)."""
    index_of_jump_id = {it.seq: it.seq + 1 for it in items}
    out_items = []
    for it in items:
        values = list(item_values(it))
        if it.command == mi.DO_JUMP and it.param1 == int(it.param1):
            values[0] = float(index_of_jump_id.get(int(it.param1), int(it.param1) + 1))
        out_items.append({
            "autoContinue": bool(it.autocontinue),
            "command": int(it.command),
            "doJumpId": it.seq + 1,
            "frame": int(it.frame),
            "params": [_json_number(v, exact_e7=(k in (4, 5) and it.is_global)) for k, v in enumerate(values)],
            "type": "SimpleItem",
        })
    planned_home = [home.lat_deg, home.lon_deg, home.alt_m] if home is not None else [0, 0, 0]
    doc = {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "mavreact",
        "mission": {
            "cruiseSpeed": DEFAULT_CRUISE_SPEED_M_S,
            "firmwareType": FIRMWARE_PX4,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": hover_speed_m_s,
            "items": out_items,
            "plannedHomePosition": planned_home,
            "vehicleType": VEHICLE_QUADROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"


def _json_number(v: float, exact_e7: bool = False):
    """NaN as null; integers as integers; float32 values by their shortest text."""
    if math.isnan(v):
        return None
    if exact_e7:
        return float(f"{v:.7f}")
    text = format_real(v)
    number = float(text)
    return int(number) if number == int(number) and abs(number) < 1e15 else number

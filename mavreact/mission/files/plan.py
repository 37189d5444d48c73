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
from mavreact.mission.validate import validate_item
from sitl.geodesy import Home

from .checks import build_item, check_items, check_jumps, format_real, item_values
from .plan_json import load_json
from .problems import Problems

MAX_ITEMS = 65_535  # MISSION_COUNT's count is a uint16

FIRMWARE_PX4 = 12  # MAV_AUTOPILOT_PX4
VEHICLE_QUADROTOR = 2  # MAV_TYPE_QUADROTOR
DEFAULT_HOVER_SPEED_M_S = 5.0
DEFAULT_CRUISE_SPEED_M_S = 15.0


ALTITUDE_MODE_CALC_ABOVE_TERRAIN = 3  # QGroundControlQmlGlobal::AltitudeModeCalcAboveTerrain
PLAN_FILE_VERSION = 1  # QGroundControl's kPlanFileVersion
MISSION_VERSION = 2  # QGroundControl's mission object version in a .plan
SURVEY_VERSIONS = range(2, 6)  # SurveyComplexItem::load: "Survey items do not support version %1" outside


def read_plan(text: str, source: str) -> tuple[list[MissionItem], Home | None, float | None]:
    """Parse a .plan JSON text (or QGroundControl's legacy ``.mission`` JSON): (mission items,
    planned home or None, hover speed m/s or None). Complex items contribute the simple items
    QGroundControl generated into them (``TransectStyleComplexItem.Items``), as MAVSDK's
    ``mission_raw`` import flies them.

    Raises :class:`MissionFileError` listing every problem with its JSON path.
    """
    return read_plan_file(text, source)[:3]  # type: ignore[return-value]


def read_plan_file(text: str, source: str):
    """``read_plan`` plus the complex items: a list of (first item index, item count, the
    complex item's JSON) that ``format_plan`` writes back as they were."""
    problems = Problems(source)
    doc = load_json(text, problems)
    if not isinstance(doc, dict):
        problems.add("(top)", "a .plan file is a JSON object")
        problems.raise_if_any()
    if doc.get("fileType") == "Mission" or ("fileType" not in doc and "items" in doc):
        # MissionController::_loadItemsFromJson: "V1 file format has no file type key and version
        # key is string. Convert to new format."
        return _read_legacy_mission(doc, problems)
    _check_plan_header(doc, problems)
    _refuse_fence_and_rally(doc, problems)
    _warn_old_areas(doc, problems)
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        problems.add("mission.items", "missing: a plan needs a mission object with an items list")
        problems.raise_if_any()
    version = mission.get("version")
    if version != MISSION_VERSION:
        problems.add("mission.version", f"is {json.dumps(version)}: QGroundControl reads mission version "
                     f"{MISSION_VERSION} only")
        problems.raise_if_any()
    home = _read_home(mission.get("plannedHomePosition"), problems)
    speed = mission.get("hoverSpeed")
    usable = isinstance(speed, (int, float)) and not isinstance(speed, bool) and math.isfinite(speed) and speed > 0
    speed = float(speed) if usable else None  # as QGroundControl, a speed it cannot use is no speed
    items, complex_items = _read_items(mission["items"], "mission.items", problems)
    return items, home, speed, complex_items, list(problems.warned)


def _warn_old_areas(doc: dict, problems: Problems) -> None:
    """Version 1 geofence and rally sections load as none, as QGroundControl ignores them."""
    for key, name in (("geoFence", "geofence"), ("rallyPoints", "rally points")):
        section = doc.get(key)
        version = section.get("version") if isinstance(section, dict) else None
        if isinstance(version, (int, float)) and not isinstance(version, bool) and int(version) == 1:
            problems.warn(f"{key}.version", f"version 1 {name} are ignored, as QGroundControl ignores old data: "
                          f"the plan has no {name}")


def _check_plan_header(doc: dict, problems: Problems) -> None:
    """As QGroundControl's ``JsonHelper::validateExternalQGCJsonFile``: the file type, then the
    file version (required, neither older nor newer than QGroundControl reads)."""
    if doc.get("fileType") != "Plan":
        problems.add("fileType", f"is {json.dumps(doc.get('fileType'))}: a QGroundControl plan has \"Plan\"")
        problems.raise_if_any()
    version = doc.get("version")
    if isinstance(version, bool) or not isinstance(version, int):
        problems.add("version", f"is {json.dumps(version)}: a plan file needs its version, {PLAN_FILE_VERSION}")
    elif version < PLAN_FILE_VERSION:
        problems.add("version", f"plan file version {version} is no longer supported by QGroundControl")
    elif version > PLAN_FILE_VERSION:
        problems.add("version", f"plan file version {version} is newer than the version QGroundControl reads "
                     f"({PLAN_FILE_VERSION})")
    problems.raise_if_any()


def _read_items(raw_items: list, base: str, problems: Problems):
    """The simple items of a JSON item list (complex items expanded), DO_JUMP targets resolved."""
    items: list = []
    wheres: dict = {}
    index_of: dict[int, str] = {}
    jump_ids: dict[int, int] = {}
    jumps: list[tuple[int, str]] = []
    complex_items: list = []

    def take(raw, path: str) -> None:
        seq = len(items)
        item, where = _read_item(seq, raw, path, problems)
        items.append(item)  # None keeps indices; an error is raised below
        if item is None:
            return
        wheres[seq], index_of[seq] = where, path
        if isinstance(raw.get("doJumpId"), int):
            jump_ids[raw["doJumpId"]] = seq
        if item.command == mi.DO_JUMP:
            jumps.append((seq, path))

    for i, raw in enumerate(raw_items):
        path = f"{base}[{i}]"
        if isinstance(raw, dict) and raw.get("type") == "ComplexItem":
            inner = _complex_items(raw, path, problems)
            if inner is not None:
                complex_items.append((len(items), len(inner), raw))
                for k, sub in enumerate(inner):
                    take(sub, f"{path}.TransectStyleComplexItem.Items[{k}]")
            continue
        take(raw, path)
    if len(items) > MAX_ITEMS:
        problems.add(base, f"{len(items)} items: more than MAVLink's {MAX_ITEMS} (a mission count is 16 bits)")
    if not problems:
        for seq, path in jumps:
            target_id = items[seq].param1
            if math.isfinite(target_id) and target_id == int(target_id) and int(target_id) in jump_ids:
                items[seq] = items[seq].replace(param1=float(jump_ids[int(target_id)]))
            else:
                problems.add(f"{path}.params[0]", f"DO_JUMP to doJumpId {format_real(target_id)}, "
                             "which no item of this plan has")
        if not problems:
            bad = check_jumps(items, lambda s: index_of[s], problems)
            check_items(items, wheres, problems, bad)
    problems.raise_if_any()
    return items, complex_items


def _complex_items(raw: dict, path: str, problems: Problems) -> list | None:
    """The simple items QGroundControl generated into a complex item (None: refused)."""
    kind = raw.get("complexItemType", "unknown")
    version = raw.get("version")
    if kind == "survey" and isinstance(version, int) and version not in SURVEY_VERSIONS:
        problems.add(f"{path}.version", f"complex item 'survey' version {version}: QGroundControl reads survey "
                     f"versions {SURVEY_VERSIONS.start} to {SURVEY_VERSIONS.stop - 1}")
        return None
    transect = raw.get("TransectStyleComplexItem")
    inner = transect.get("Items") if isinstance(transect, dict) else None
    if kind == "StructureScan" and transect is None:  # QGroundControl never saves its items: generated here
        from .structure_scan import generate
        try:
            return generate(raw)
        except ValueError as exc:
            problems.add(path, f"complex item 'StructureScan': {exc}")
            return None
    if not isinstance(inner, list) or not inner:
        if transect is None and kind != "survey":
            problems.add(path, f"complex item {kind!r} holds no generated mission items and is not one this "
                         "vehicle generates (StructureScan is); upload it from QGroundControl")
        else:
            problems.add(path, f"complex item {kind!r} holds no generated mission items "
                         "(TransectStyleComplexItem.Items): open the plan in QGroundControl and save it again")
        return None
    return inner


LEGACY_VERSIONS = (1, 2)  # JsonHelper::validateQGCJsonFile: the string "1.0" (version 1), or a number 1..2


def _read_legacy_mission(doc: dict, problems: Problems):
    """QGroundControl's ``.mission`` JSON (before ``.plan``): ``items`` of ``missionItem`` (or
    ``SimpleItem``) objects at the top level, home as ``plannedHomePosition`` (version 1: a
    mission item object; version 2: [lat, lon, alt]). Version 1 files have no ``fileType``
    and a string version ``"1.0"``; QGroundControl converts them (``_loadJsonMissionFileV1``)."""
    version = doc.get("version")
    number = isinstance(version, (int, float)) and not isinstance(version, bool)
    if not (version == "1.0" or (number and version in LEGACY_VERSIONS)):
        problems.add("version", f"is {json.dumps(version)}: QGroundControl reads .mission files of version "
                     "\"1.0\" (or 1) and 2")
        problems.raise_if_any()
    raw_items = doc.get("items")
    if not isinstance(raw_items, list):
        problems.add("items", "missing: a QGroundControl .mission file needs an items list")
        problems.raise_if_any()
    complex_v1 = doc.get("complexItems")
    if isinstance(complex_v1, list) and complex_v1:
        problems.add("complexItems", f"{len(complex_v1)} survey(s) of a QGroundControl 3.0 .mission, which "
                     "saved no generated items: open the file in QGroundControl and save it as a .plan")
        problems.raise_if_any()
    home_raw = doc.get("plannedHomePosition")
    if isinstance(home_raw, dict):
        home_raw = home_raw.get("coordinate")
    home = _read_home(home_raw, problems, "plannedHomePosition")
    converted = [_legacy_item(raw) for raw in raw_items]
    items, _ = _read_items(converted, "items", problems)
    if "fileType" not in doc:
        problems.warn("fileType", "no fileType: read as a QGroundControl .mission of version "
                      f"{json.dumps(version)}, as QGroundControl converts these files")
    return items, home, None, [], list(problems.warned)


def _legacy_item(raw):
    """A legacy ``missionItem`` (param1..param4 and coordinate keys) in the SimpleItem layout."""
    if not isinstance(raw, dict) or raw.get("type") != "missionItem":
        return raw
    out = {k: raw[k] for k in ("autoContinue", "command", "frame", "doJumpId") if k in raw}
    out["type"] = "SimpleItem"
    out["params"] = [raw.get(f"param{k}", 0) for k in range(1, 5)]
    out["coordinate"] = raw.get("coordinate")
    if "doJumpId" not in out and isinstance(raw.get("id"), int):
        out["doJumpId"] = raw["id"]
    return out


def _refuse_fence_and_rally(doc: dict, problems: Problems) -> None:
    """``geoFence`` and ``rallyPoints`` are read by ``plan_areas.read_plan_areas``; their
    problems are reported here with the mission's."""
    from .plan_areas import check_areas
    check_areas(doc, problems)


def _read_home(value, problems: Problems, where: str = "mission.plannedHomePosition") -> Home | None:
    """The planned home, or None when the file has none (absent, or 0, 0 as a writer without
    a home leaves it: QGroundControl's default coordinate). As ``JsonHelper::loadGeoCoordinate``
    a ``null`` element is NaN: a home without altitude keeps NaN there (and is said so)."""
    if value is None:
        return None
    if (not isinstance(value, list) or len(value) != 3
            or not all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in value)):
        problems.add(where, "must be [latitude, longitude, altitude]")
        return None
    if value[0] is None or value[1] is None:
        problems.add(where, "has no latitude or longitude (null): give the planned home's position")
        return None
    lat, lon = float(value[0]), float(value[1])
    alt = math.nan if value[2] is None else float(value[2])
    if not -90 <= lat <= 90:
        problems.add(f"{where}[0]", f"latitude {lat!r} is out of range [-90, 90]")
    if not -180 <= lon <= 180:
        problems.add(f"{where}[1]", f"longitude {lon!r} is out of range [-180, 180]")
    if lat == 0.0 and lon == 0.0:
        problems.warn(where, "home is 0, 0 (no planned home): the mission flies from the vehicle's home; "
                      "mission show counts no leg from home")
        return None
    if math.isnan(alt):
        problems.warn(f"{where}[2]", "the planned home has no altitude (null): mission show counts AMSL "
                      "altitudes from 0 m; the vehicle flies from its own home")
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


def _read_item(seq: int, raw, path: str, problems: Problems):
    """(item or None, where(field) -> location) of one SimpleItem."""
    item, where = _read_simple(seq, raw, path, problems)
    return item, where


def _read_simple(seq: int, raw, path: str, problems: Problems):
    def no_where(name: str) -> str:
        return path
    if not isinstance(raw, dict):
        problems.add(path, "a mission item must be a JSON object")
        return None, no_where
    kind = raw.get("type")
    if kind != "SimpleItem":
        problems.add(f"{path}.type", f"{json.dumps(kind)}: expected \"SimpleItem\" or \"ComplexItem\"")
        return None, no_where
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
        return None, no_where
    for name, (where, v) in zip(names, sources):
        locations[name] = where
        number = _number(v, where, problems, null_is_nan=True)
        if number is not None:
            values[name] = number
    if len(problems.found) > before:
        return None, no_where

    def where(name: str) -> str:
        return locations.get(name) or f"{path}.{name or ''}".rstrip(".")
    item = build_item(seq, frame, command, 0, int(auto), values, where, problems)
    z_source = params[6] if len(params) == 7 else coordinate[2]
    if item is not None and z_source is None:
        verdict = validate_item(item, None)
        if not verdict.ok and verdict.field == "z":
            problems.add(where("z"), _null_altitude(raw))
            return None, where
    return item, where


def _null_altitude(raw: dict) -> str:
    """Why an item whose altitude is ``null`` cannot load, and what would make it load."""
    if raw.get("AltitudeMode") == ALTITUDE_MODE_CALC_ABOVE_TERRAIN:
        return ("altitude is null: QGroundControl computes it from terrain data (altitude mode \"calculated "
                "above terrain\") and saved none (AMSLAltAboveTerrain is null); open the plan in QGroundControl "
                "with terrain data and save it again, or give the item an altitude")
    return ("altitude is null (no altitude in the file; QGroundControl writes null for one it computes from "
            "terrain): give the item an altitude")


def format_plan(items: list[MissionItem], home: Home | None, hover_speed_m_s: float = DEFAULT_HOVER_SPEED_M_S,
                complex_items=()) -> str:
    """The .plan JSON text of a mission (QGroundControl's layout; NaN written as null).
    ``complex_items`` (first index, count, JSON) are written back as they were read, in place
    of the simple items they generated; no home is written as [0, 0, 0] (read back as none)."""
    index_of_jump_id = {it.seq: it.seq + 1 for it in items}
    blocks = {start: (count, raw) for start, count, raw in complex_items}
    out_items = []
    skip_until = 0
    for it in items:
        if it.seq < skip_until:
            continue
        if it.seq in blocks:
            count, raw = blocks[it.seq]
            out_items.append(raw)
            skip_until = it.seq + count
            continue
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
    planned_home = ([home.lat_deg, home.lon_deg, None if math.isnan(home.alt_m) else home.alt_m]
                    if home is not None else [0, 0, 0])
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

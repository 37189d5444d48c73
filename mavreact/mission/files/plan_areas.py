"""A QGroundControl ``.plan``'s ``geoFence`` and ``rallyPoints``, as QGroundControl reads and
writes them (``GeoFenceController``, ``QGCFencePolygon``, ``QGCFenceCircle``,
``RallyPointController``), turned into fence and rally mission items and back.

- ``geoFence``: a missing or version 1 fence is ignored (as QGroundControl does), another
  version than 2 is refused; ``polygons`` (each ``{"inclusion", "polygon": [[lat, lon], ...],
  "version": 1}``) and ``circles`` (``{"inclusion", "circle": {"center": [lat, lon],
  "radius"}, "version": 1}``) are required lists; ``breachReturn`` [lat, lon, alt] is optional.
  Items: one ``NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION`` per vertex (param1 = vertex
  count), one ``NAV_FENCE_CIRCLE_*`` per circle (param1 = radius), then the return point,
  all in ``MAV_FRAME_GLOBAL`` as QGroundControl sends them.
- ``rallyPoints``: a version 1 section is ignored (QGroundControl's ``RallyPointController::load``:
  "We just ignore old version 1 data"); version 2, ``points`` [[lat, lon, alt], ...]: ``NAV_RALLY_POINT`` items in
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT``.
Every problem is collected with its JSON path (``Problems``); the items pass the vehicle's own
checks (``mavreact.mission.fence_items``) before anything is sent.
"""
from __future__ import annotations

import json
import math

from mavreact.mission import fence_items as fi
from mavreact.mission.items import (
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    MISSION_TYPE_FENCE,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from sitl.units import deg_to_e7, e7_to_deg

from .checks import to_float32
from .plan_json import load_json
from .problems import Problems

FENCE_VERSION = 2
SHAPE_VERSION = 1
RALLY_VERSION = 2


def _e7(value: float) -> int:
    return deg_to_e7(float(value))


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _latlon(value, path: str, problems: Problems, with_alt: bool = False):
    n = 3 if with_alt else 2
    if not isinstance(value, list) or len(value) != n or not all(_is_number(v) for v in value):
        problems.add(path, f"must be [latitude, longitude{', altitude' if with_alt else ''}]")
        return None
    lat, lon = float(value[0]), float(value[1])
    if not -90 <= lat <= 90 or not -180 <= lon <= 180 or (lat == 0 and lon == 0):
        problems.add(path, f"{lat!r}, {lon!r} is not a place (latitude in [-90, 90], longitude in [-180, 180])")
        return None
    return tuple(float(v) for v in value)


def read_fence(doc: dict, problems: Problems) -> list[MissionItem]:
    fence = doc.get("geoFence")
    if fence is None:
        return []
    if not isinstance(fence, dict):
        problems.add("geoFence", "must be a JSON object")
        return []
    version = fence.get("version")
    if version is None or version == 1:
        return []  # QGroundControl ignores fences older than version 2
    if version != FENCE_VERSION:
        problems.add("geoFence.version", f"is {json.dumps(version)}: QGroundControl's GeoFence supports version 2")
        return []
    items: list[MissionItem] = []
    for key in ("polygons", "circles"):
        if not isinstance(fence.get(key), list):
            problems.add(f"geoFence.{key}", "missing: a version 2 geoFence has a polygons and a circles list")
            return []
    for k, poly in enumerate(fence["polygons"]):
        path = f"geoFence.polygons[{k}]"
        if not isinstance(poly, dict) or not isinstance(poly.get("polygon"), list):
            problems.add(path, "must be an object with a \"polygon\" list of [latitude, longitude]")
            continue
        inclusion = poly.get("inclusion", True)
        if not isinstance(inclusion, bool):
            problems.add(f"{path}.inclusion", "must be true or false")
            continue
        vertices = [_latlon(v, f"{path}.polygon[{i}]", problems) for i, v in enumerate(poly["polygon"])]
        if len(vertices) < fi.MIN_POLYGON_VERTICES:
            problems.add(f"{path}.polygon", f"{len(vertices)} vertices: a fence polygon needs at least 3")
            continue
        if any(v is None for v in vertices):
            continue
        command = fi.FENCE_POLYGON_INCLUSION if inclusion else fi.FENCE_POLYGON_EXCLUSION
        items += [MissionItem(0, FRAME_GLOBAL, command, autocontinue=0, param1=float(len(vertices)), x=_e7(lat),
                              y=_e7(lon), mission_type=MISSION_TYPE_FENCE) for lat, lon in vertices]
    for k, circle in enumerate(fence["circles"]):
        path = f"geoFence.circles[{k}]"
        body = circle.get("circle") if isinstance(circle, dict) else None
        if not isinstance(body, dict):
            problems.add(path, "must be an object with a \"circle\": {\"center\", \"radius\"}")
            continue
        inclusion = circle.get("inclusion", True)
        center = _latlon(body.get("center"), f"{path}.circle.center", problems)
        radius = body.get("radius")
        if not _is_number(radius) or radius <= 0:
            problems.add(f"{path}.circle.radius", f"{json.dumps(radius)}: a radius is a number of metres > 0")
            continue
        if not isinstance(inclusion, bool):
            problems.add(f"{path}.inclusion", "must be true or false")
            continue
        if center is None:
            continue
        command = fi.FENCE_CIRCLE_INCLUSION if inclusion else fi.FENCE_CIRCLE_EXCLUSION
        items.append(MissionItem(0, FRAME_GLOBAL, command, autocontinue=0, param1=to_float32(float(radius)), x=_e7(center[0]),
                                 y=_e7(center[1]), mission_type=MISSION_TYPE_FENCE))
    if "breachReturn" in fence:
        point = _latlon(fence["breachReturn"], "geoFence.breachReturn", problems, with_alt=True)
        if point is not None:
            items.append(MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT, fi.FENCE_RETURN_POINT, autocontinue=0,
                                     x=_e7(point[0]), y=_e7(point[1]), z=point[2], mission_type=MISSION_TYPE_FENCE))
    return [it.replace(seq=k) for k, it in enumerate(items)]


def read_rally(doc: dict, problems: Problems) -> list[MissionItem]:
    rally = doc.get("rallyPoints")
    if rally is None:
        return []
    if not isinstance(rally, dict):
        problems.add("rallyPoints", "must be a JSON object")
        return []
    version = rally.get("version")
    if isinstance(version, (int, float)) and not isinstance(version, bool) and int(version) == 1:
        return []  # RallyPointController::load: "We just ignore old version 1 data"
    if version != RALLY_VERSION:
        problems.add("rallyPoints.version", f"is {json.dumps(rally.get('version'))}: QGroundControl's rally points "
                     "support version 2")
        return []
    points = rally.get("points")
    if not isinstance(points, list):
        problems.add("rallyPoints.points", "missing: a list of [latitude, longitude, altitude]")
        return []
    items = []
    for k, raw in enumerate(points):
        p = _latlon(raw, f"rallyPoints.points[{k}]", problems, with_alt=True)
        if p is not None:
            items.append(MissionItem(len(items), FRAME_GLOBAL_RELATIVE_ALT, fi.RALLY_POINT, autocontinue=0,
                                     x=_e7(p[0]), y=_e7(p[1]), z=p[2], mission_type=MISSION_TYPE_RALLY))
    return items


def check_areas(doc: dict, problems: Problems) -> tuple[list[MissionItem], list[MissionItem]]:
    """The fence and rally items of a parsed plan; every problem added to ``problems``."""
    before = len(problems.found)
    fence, rally = read_fence(doc, problems), read_rally(doc, problems)
    if len(problems.found) == before:
        for what, items, check in (("geoFence", fence, fi.validate_fence), ("rallyPoints", rally, fi.validate_rally)):
            verdict = check(items)
            if not verdict.ok:
                problems.add(what, verdict.reason)
    return fence, rally


def read_plan_areas(text: str, source: str) -> tuple[list[MissionItem], list[MissionItem]]:
    """Fence and rally items of a ``.plan`` text (raises ``MissionFileError`` on problems)."""
    problems = Problems(source)
    doc = load_json(text, problems)
    if not isinstance(doc, dict):
        return [], []
    fence, rally = check_areas(doc, problems)
    problems.raise_if_any()
    return fence, rally


def _deg(v) -> float:
    return float(f"{e7_to_deg(v):.7f}")


def format_fence(items) -> dict:
    """The ``geoFence`` object of fence items (QGroundControl's layout)."""
    polygons, circles = [], []
    out = {"circles": circles, "polygons": polygons, "version": FENCE_VERSION}
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in fi.POLYGON_COMMANDS:
            n = max(1, int(it.param1))
            polygons.append({"inclusion": it.command == fi.FENCE_POLYGON_INCLUSION,
                             "polygon": [[_deg(v.x), _deg(v.y)] for v in items[i:i + n]], "version": SHAPE_VERSION})
            i += n
            continue
        if it.command in fi.CIRCLE_COMMANDS:
            circles.append({"circle": {"center": [_deg(it.x), _deg(it.y)], "radius": float(it.param1)},
                            "inclusion": it.command == fi.FENCE_CIRCLE_INCLUSION, "version": SHAPE_VERSION})
        elif it.command == fi.FENCE_RETURN_POINT:
            out["breachReturn"] = [_deg(it.x), _deg(it.y), float(it.z)]
        i += 1
    return out


def format_rally(items) -> dict:
    return {"points": [[_deg(it.x), _deg(it.y), float(f"{it.z:.3f}")] for it in items], "version": RALLY_VERSION}


def with_areas(plan_text: str, fence=(), rally=()) -> str:
    """A ``.plan`` text with its ``geoFence`` and ``rallyPoints`` replaced by these items."""
    doc = json.loads(plan_text)
    doc["geoFence"] = format_fence(list(fence))
    doc["rallyPoints"] = format_rally(list(rally))
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"

"""QGroundControl's StructureScan (complex item version 3), whose mission items QGroundControl
never saves: they are generated here as QGroundControl's ``StructureScanComplexItem::
appendMissionItems`` generates them when it loads the plan. Pure.

- The flight polygon is the structure's polygon, clockwise (a counter-clockwise one is reversed,
  as ``QGCMapPolygon::verifyClockwiseWinding`` does), with every edge moved out by the camera's
  ``DistanceToSurface`` (``QGCMapPolygon::offset``: the new vertices are where the moved edges
  meet), entered at its first vertex.
- Layers: ``max(ceil((StructureHeight - ScanBottomAlt) / AdjustedFootprintFrontal), 1)``, as
  QGroundControl recomputes them on load, one ``AdjustedFootprintFrontal`` apart, the first half
  a layer from the top (``StartFromTop``) or the bottom.
- Items: the entrance waypoint (vertex 0 at ``EntranceAltitude``), ``DO_SET_ROI_WPNEXT_OFFSET``
  (pitch ``GimbalPitch``, yaw offset 90 deg), then per layer every vertex and back to the first,
  ``DO_SET_CAM_TRIGG_DIST`` (``AdjustedFootprintSide``, trigger at once) after the first and a
  stop after the last; ``DO_SET_ROI_NONE``; the exit waypoint (as the entrance). Waypoints are
  ``GLOBAL_RELATIVE_ALT`` pass-through points with the yaw unchanged (NaN).
"""
from __future__ import annotations

import math

from sitl.geodesy import Home, geodetic_to_ned, ned_to_geodetic

VERSION = 3
NAV_WAYPOINT, DO_SET_ROI_WPNEXT_OFFSET, DO_SET_ROI_NONE, DO_SET_CAM_TRIGG_DIST = 16, 196, 197, 206
FRAME_MISSION, FRAME_GLOBAL_RELATIVE_ALT = 2, 3
KEYS = ("polygon", "ScanBottomAlt", "StructureHeight", "Layers", "CameraCalc", "EntranceAltitude", "GimbalPitch",
        "StartFromTop")


def _number(raw: dict, key: str) -> float:
    v = raw.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{key} must be a number, got {v!r}")
    return float(v)


def signed_area2(points_ne_m) -> float:
    """Twice the signed area in (east, north): > 0 counter-clockwise seen from above."""
    n = len(points_ne_m)
    return sum(points_ne_m[i][1] * points_ne_m[(i + 1) % n][0] - points_ne_m[(i + 1) % n][1] * points_ne_m[i][0]
               for i in range(n))


def offset_polygon(points_ne_m: list[tuple[float, float]], distance_m: float) -> list[tuple[float, float]]:
    """Every edge moved ``distance_m`` outwards; vertex i where moved edges i-1 and i meet."""
    n = len(points_ne_m)
    area2 = signed_area2(points_ne_m)
    sense = 1.0 if area2 > 0 else -1.0  # the outward normal: right of each edge when counter-clockwise, else left
    lines = []
    for i in range(n):
        (n0, e0), (n1, e1) = points_ne_m[i], points_ne_m[(i + 1) % n]
        length = math.hypot(n1 - n0, e1 - e0)
        if length == 0:
            raise ValueError(f"polygon vertices {i} and {(i + 1) % n} are the same point")
        # the right of the edge (seen from above, north up): (dn, de) = (-(e1 - e0), n1 - n0) / length
        dn, de = -sense * (e1 - e0) / length, sense * (n1 - n0) / length
        lines.append(((n0 + dn * distance_m, e0 + de * distance_m), (n1 - n0, e1 - e0)))
    out = []
    for i in range(n):
        (p, r), (q, s) = lines[i - 1], lines[i]
        cross = r[0] * s[1] - r[1] * s[0]
        if abs(cross) < 1e-12:
            raise ValueError(f"polygon edges at vertex {i} are parallel: no offset corner")
        t = ((q[0] - p[0]) * s[1] - (q[1] - p[1]) * s[0]) / cross
        out.append((p[0] + t * r[0], p[1] + t * r[1]))
    return out


def _waypoint(lat: float, lon: float, alt: float) -> dict:
    return {"type": "SimpleItem", "command": NAV_WAYPOINT, "frame": FRAME_GLOBAL_RELATIVE_ALT, "autoContinue": True,
            "params": [0, 0, 0, None, lat, lon, alt]}


def _command(command: int, params: list) -> dict:
    return {"type": "SimpleItem", "command": command, "frame": FRAME_MISSION, "autoContinue": True, "params": params}


def generate(raw: dict) -> list[dict]:
    """The simple items (QGroundControl's JSON form) of a StructureScan; ValueError: why not."""
    version = raw.get("version")
    if version != VERSION:
        raise ValueError(f"StructureScan version {version!r}: QGroundControl reads version {VERSION}")
    missing = [k for k in KEYS if k not in raw]
    if missing:
        raise ValueError(f"StructureScan without {', '.join(missing)}")
    polygon = raw["polygon"]
    if not isinstance(polygon, list) or len(polygon) < 3 or not all(
            isinstance(v, list) and len(v) >= 2 and all(isinstance(c, (int, float)) for c in v[:2]) for v in polygon):
        raise ValueError("StructureScan polygon must be a list of at least 3 [latitude, longitude] points")
    camera = raw["CameraCalc"] if isinstance(raw["CameraCalc"], dict) else {}
    distance = _number(camera, "DistanceToSurface")
    frontal = _number(camera, "AdjustedFootprintFrontal")
    side = _number(camera, "AdjustedFootprintSide")
    if frontal <= 0:
        raise ValueError(f"CameraCalc.AdjustedFootprintFrontal (the layer height) must be > 0 m, got {frontal:g}")
    bottom, height = _number(raw, "ScanBottomAlt"), _number(raw, "StructureHeight")
    entrance_alt, pitch = _number(raw, "EntranceAltitude"), _number(raw, "GimbalPitch")
    from_top = bool(raw["StartFromTop"])
    layers = max(math.ceil(max(height - bottom, 0.0) / frontal), 1)
    origin = Home(float(polygon[0][0]), float(polygon[0][1]), 0.0)
    ne = [geodetic_to_ned(float(v[0]), float(v[1]), 0.0, origin)[:2] for v in polygon]
    if signed_area2(ne) > 0:  # counter-clockwise: reversed, as QGCMapPolygon::verifyClockwiseWinding does,
        ne = ne[::-1]  # so that the 90 deg yaw offset (right of the track) faces the structure
    flight = [ned_to_geodetic(n, e, 0.0, origin)[:2] for n, e in offset_polygon(ne, distance)]
    entry = flight[0]
    items = [_waypoint(entry[0], entry[1], entrance_alt),
             _command(DO_SET_ROI_WPNEXT_OFFSET, [0, 0, 0, 0, pitch, 0, 90])]
    altitude = (height - frontal / 2.0) if from_top else (bottom + frontal / 2.0)
    for _ in range(layers):
        for k in range(len(flight) + 1):
            lat, lon = flight[k % len(flight)]
            items.append(_waypoint(lat, lon, altitude))
            if k == 0:
                items.append(_command(DO_SET_CAM_TRIGG_DIST, [side, 0, 1, 0, 0, 0, 0]))
        items.append(_command(DO_SET_CAM_TRIGG_DIST, [0, 0, 0, 0, 0, 0, 0]))
        altitude += -frontal if from_top else frontal
    items.append(_command(DO_SET_ROI_NONE, [0, 0, 0, 0, 0, 0, 0]))
    items.append(_waypoint(entry[0], entry[1], entrance_alt))
    return items

"""QGroundControl's StructureScan generated as QGroundControl's appendMissionItems does: its
item count is QGroundControl's own lastSequenceNumber formula, every flight edge lies
DistanceToSurface outside the structure's edge (checked on the ground, whatever the polygon's
winding), the layers stand one frontal footprint apart from half a layer below the top (or
above the bottom), and the camera triggers at the side footprint through each layer."""
from __future__ import annotations

import math

import pytest

from mavreact.mission.files import parse_mission
from mavreact.mission.files.structure_scan import generate
from sitl.geodesy import Home, geodetic_to_ned, ned_to_geodetic

ORIGIN = Home(47.3977, 8.5456, 0.0)
SQUARE_NE = [(0.0, 0.0), (0.0, 40.0), (30.0, 40.0), (30.0, 0.0)]


def scan(points_ne=SQUARE_NE, from_top=True, distance=10.0, frontal=20.0, side=15.0, bottom=5.0, height=60.0):
    polygon = [list(ned_to_geodetic(n, e, 0.0, ORIGIN)[:2]) for n, e in points_ne]
    return {"type": "ComplexItem", "complexItemType": "StructureScan", "version": 3, "polygon": polygon,
            "CameraCalc": {"DistanceToSurface": distance, "AdjustedFootprintFrontal": frontal,
                           "AdjustedFootprintSide": side, "CameraName": "Manual (no camera specs)", "version": 1},
            "EntranceAltitude": 30, "GimbalPitch": -10, "Layers": 99, "ScanBottomAlt": bottom,
            "StructureHeight": height, "StartFromTop": from_top}


def ne(item):
    return geodetic_to_ned(item["params"][4], item["params"][5], 0.0, ORIGIN)[:2]


def inside(p, polygon) -> bool:
    """Even-odd ray casting (north, east)."""
    hit = False
    for k in range(len(polygon)):
        (n0, e0), (n1, e1) = polygon[k], polygon[(k + 1) % len(polygon)]
        if (e0 > p[1]) != (e1 > p[1]) and p[0] < n0 + (p[1] - e0) * (n1 - n0) / (e1 - e0):
            hit = not hit
    return hit


def distance_to_segment(p, a, b):
    ab = (b[0] - a[0], b[1] - a[1])
    t = max(0.0, min(1.0, ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / (ab[0] ** 2 + ab[1] ** 2)))
    return math.dist(p, (a[0] + t * ab[0], a[1] + t * ab[1]))


@pytest.mark.parametrize("points", [SQUARE_NE, SQUARE_NE[::-1], [(0.0, 0.0), (10.0, 50.0), (45.0, 10.0)]])
def test_that_the_flight_polygon_is_the_structure_moved_out_by_the_distance(points):
    items = generate(scan(points))
    layers = math.ceil((60.0 - 5.0) / 20.0)
    assert len(items) == (len(points) + 1 + 2) * layers + 2 + 2  # QGroundControl's lastSequenceNumber
    flight = [ne(it) for it in items[2:2 + len(points) + 1 + 1] if it["command"] == 16]
    assert math.dist(flight[0], flight[-1]) < 1e-6  # back to the first vertex
    area2 = sum(flight[k][1] * flight[k + 1][0] - flight[k + 1][1] * flight[k][0] for k in range(len(points)))
    assert area2 < 0  # flown clockwise (QGroundControl's winding): the structure right of the track
    if sum(p[1] * q[0] - q[1] * p[0] for p, q in zip(points, points[1:] + points[:1])) > 0:
        points = points[::-1]  # QGroundControl reverses a counter-clockwise polygon
    for k in range(len(points)):  # each flight edge: 10 m from the structure's edge k, at both ends
        a, b = points[k], points[(k + 1) % len(points)]
        for p in (flight[k], flight[k + 1]):
            d = abs((b[0] - a[0]) * (a[1] - p[1]) - (a[0] - p[0]) * (b[1] - a[1])) / math.dist(a, b)
            assert d == pytest.approx(10.0, abs=0.05)
    for p in flight:  # outside the structure, and no nearer than the distance to any of its edges
        assert not inside(p, points)
        assert min(distance_to_segment(p, points[k], points[(k + 1) % len(points)]) for k in range(len(points))) \
            >= 10.0 - 0.05


def test_that_layers_triggers_and_the_roi_follow_qgroundcontrols_order():
    items = generate(scan())
    commands = [it["command"] for it in items]
    assert commands[:2] == [16, 196] and commands[-2:] == [197, 16]
    assert items[1]["params"][4:] == [-10, 0, 90]  # gimbal pitch, roll, yaw offset to face the structure
    layer_alts = sorted({it["params"][6] for it in items[2:-2] if it["command"] == 16}, reverse=True)
    assert layer_alts == [50.0, 30.0, 10.0]  # 60 - 10, then 20 m apart: ceil(55 / 20) = 3 layers
    starts = [it["params"][:3] for it in items if it["command"] == 206 and it["params"][0] > 0]
    assert starts == [[15.0, 0, 1]] * 3 and commands.count(206) == 6
    up = generate(scan(from_top=False))
    assert [it["params"][6] for it in up if it["command"] == 16][1] == 15.0  # bottom 5 + half a layer
    assert items[0]["params"][6] == items[-1]["params"][6] == 30  # entrance and exit at EntranceAltitude


def test_that_a_plan_with_a_structure_scan_loads_and_a_broken_one_says_why():
    import json
    plan = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 15, "hoverSpeed": 5,
                        "plannedHomePosition": [47.3977, 8.5456, 488], "items": [scan()]},
            "geoFence": {"version": 2, "polygons": [], "circles": []},
            "rallyPoints": {"version": 2, "points": []}}
    mf = parse_mission(json.dumps(plan), "plan", "scan.plan")
    assert len(mf.items) == 25 and mf.items[0].command == 16 and mf.items[0].frame == 3
    bad = scan(frontal=0.0)
    plan["mission"]["items"] = [bad]
    with pytest.raises(Exception) as info:
        parse_mission(json.dumps(plan), "plan", "scan.plan")
    assert "AdjustedFootprintFrontal" in str(info.value)

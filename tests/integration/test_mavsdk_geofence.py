"""MAVSDK's geofence and mission-import flows (as MAVSDK-Python's ``geofence.py`` and
``mission_import.py`` examples run them, in our own words) against a real ``mavreact up
--no-bus``: ``geofence.upload_geofence`` of an inclusion polygon and an exclusion circle,
``mission_raw.import_qgroundcontrol_mission`` of a QGroundControl ``.plan`` with a fence and
rally points, ``upload_mission`` / ``upload_geofence`` / ``upload_rally_points``, and every
type downloaded back unchanged."""
from __future__ import annotations

import asyncio
import json
import math

import pytest
from conftest import free_udp_port

from sitl.geodesy import DEFAULT_HOME

mavsdk = pytest.importorskip("mavsdk.asyncio", reason="MAVSDK-Python >= 4 (pip install mavsdk, the test extra)")
pytestmark = [pytest.mark.integration, pytest.mark.slow]

LAT, LON, ALT = DEFAULT_HOME
D = 0.0005  # ~55 m north / ~37 m east


def plan_with_fence_and_rally() -> dict:
    """A QGroundControl plan (file version 1, mission 2, geoFence 2, rallyPoints 2)."""
    def item(n, command, frame, params):
        return {"autoContinue": True, "command": command, "doJumpId": n, "frame": frame, "params": params,
                "type": "SimpleItem"}
    return {
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "mission": {"cruiseSpeed": 15, "firmwareType": 12, "globalPlanAltitudeMode": 1, "hoverSpeed": 5,
                    "plannedHomePosition": [LAT, LON, ALT], "vehicleType": 2, "version": 2,
                    "items": [item(1, 22, 3, [0, 0, 0, None, LAT, LON, 10]),
                              item(2, 16, 3, [0, 0, 0, None, LAT + D / 2, LON, 10]),
                              item(3, 21, 3, [0, 0, 0, None, LAT + D / 2, LON, 0])]},
        "geoFence": {"version": 2, "breachReturn": [LAT, LON, 20],
                     "polygons": [{"inclusion": True, "version": 1,
                                   "polygon": [[LAT - D, LON - D], [LAT - D, LON + D], [LAT + D, LON + D],
                                               [LAT + D, LON - D]]}],
                     "circles": [{"inclusion": False, "version": 1,
                                  "circle": {"center": [LAT + D / 2, LON + D / 2], "radius": 12.5}}]},
        "rallyPoints": {"version": 2, "points": [[LAT + D / 2, LON - D / 2, 15], [LAT - D / 2, LON, 20]]},
    }


async def _connect(instance: int):
    config = mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION)
    sdk = mavsdk.Mavsdk(config)
    await sdk.__aenter__()
    await sdk.add_any_connection(f"udpin://0.0.0.0:{14540 + instance}")
    system = await sdk.first_autopilot(timeout_s=30.0)
    assert system is not None, "MAVSDK found no autopilot"
    return sdk, system


async def _geofence_flow(instance: int, circle_centre=(LAT + D / 2, LON)) -> dict:
    from mavsdk.asyncio.plugins.geofence import GeofenceAsync
    from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon
    sdk, system = await _connect(instance)
    try:
        geofence = GeofenceAsync(system)
        square = [Point(LAT - D, LON - D), Point(LAT - D, LON + D), Point(LAT + D, LON + D), Point(LAT + D, LON - D)]
        data = GeofenceData([Polygon(square, FenceType.INCLUSION)],
                            [Circle(Point(*circle_centre), 10.0, FenceType.EXCLUSION)])
        await geofence.upload_geofence(data)
        back = await geofence.download_geofence()
        await geofence.clear_geofence()
        cleared = await geofence.download_geofence()
    finally:
        await sdk.__aexit__(None, None, None)
    return {"back": back, "cleared": cleared}


async def _import_flow(instance: int, plan_path: str) -> dict:
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    sdk, system = await _connect(instance)
    try:
        mission_raw = MissionRawAsync(system)
        imported = await mission_raw.import_qgroundcontrol_mission(plan_path)
        await mission_raw.upload_mission(imported.mission_items)
        await mission_raw.upload_geofence(imported.geofence_items)
        await mission_raw.upload_rally_points(imported.rally_items)
        out = {"imported": imported, "mission": await mission_raw.download_mission(),
               "fence": await mission_raw.download_geofence(), "rally": await mission_raw.download_rallypoints()}
    finally:
        await sdk.__aexit__(None, None, None)
    return out


def _up(processes, instance):
    return processes.mavreact("up", "--no-bus", "--speed", "max", "--instance", str(instance),
                              "--gcs-port", str(free_udp_port()))


def test_that_mavsdk_uploads_downloads_and_clears_a_geofence(processes, instance):
    _up(processes, instance)
    result = asyncio.run(asyncio.wait_for(_geofence_flow(instance), 90))
    back = result["back"]
    assert len(back.polygons) == 1 and len(back.circles) == 1
    corners = [c for p in back.polygons[0].points for c in (p.latitude_deg, p.longitude_deg)]
    assert corners == pytest.approx([LAT - D, LON - D, LAT - D, LON + D, LAT + D, LON + D, LAT + D, LON - D], abs=1e-7)
    assert int(back.polygons[0].fence_type) == 0 and int(back.circles[0].fence_type) == 1
    assert back.circles[0].radius == pytest.approx(10.0)
    assert not result["cleared"].polygons and not result["cleared"].circles


def test_that_a_circle_at_latitude_and_longitude_0_0_is_accepted_as_px4_accepts_it(processes, instance):
    """MAVSDK 3.x's geofence example uploads its circle at 0, 0; PX4 stores it as it comes."""
    _up(processes, instance)
    result = asyncio.run(asyncio.wait_for(_geofence_flow(instance, (0.0, 0.0)), 90))
    circle = result["back"].circles[0]
    assert (circle.point.latitude_deg, circle.point.longitude_deg) == (0.0, 0.0) and circle.radius == pytest.approx(10.0)


def test_that_a_qgc_plan_with_fence_and_rally_points_imports_and_uploads(processes, instance, tmp_path):
    path = tmp_path / "fence_rally.plan"
    path.write_text(json.dumps(plan_with_fence_and_rally(), indent=2))
    _up(processes, instance)
    result = asyncio.run(asyncio.wait_for(_import_flow(instance, str(path)), 90))
    imported = result["imported"]
    assert len(imported.mission_items) == 3 and len(imported.geofence_items) == 5 and len(imported.rally_items) == 2

    def key(it):
        z = None if math.isnan(it.z) else round(it.z, 3)
        return (it.seq, it.frame, it.command, round(it.param1, 3), it.x, it.y, z, it.mission_type)
    for kind, up in (("mission", imported.mission_items), ("fence", imported.geofence_items),
                     ("rally", imported.rally_items)):
        assert [key(i) for i in result[kind]] == [key(i) for i in up], kind
    assert {it.command for it in result["fence"]} == {5001, 5004}
    assert all(it.command == 5100 and it.mission_type == 2 for it in result["rally"])

"""A .plan's geoFence and rallyPoints as QGroundControl writes them: read into fence and rally
items as MAVSDK's importer makes them (one vertex item per polygon corner with the count in
param1, circles with the radius), written back unchanged, and QGC's version rules."""
from __future__ import annotations

import json

import pytest

from mavreact.mission import fence_items as fi
from mavreact.mission.files import MissionFileError
from mavreact.mission.files.plan_areas import (
    format_fence,
    format_rally,
    read_plan_areas,
    with_areas,
)

LAT, LON = 47.397742, 8.545594
FENCE = {"version": 2, "breachReturn": [LAT, LON, 20.0],
         "polygons": [{"inclusion": True, "version": 1,
                       "polygon": [[47.3972, 8.5450], [47.3972, 8.5462], [47.3983, 8.5462], [47.3983, 8.5450]]},
                      {"inclusion": False, "version": 1,
                       "polygon": [[47.3978, 8.5455], [47.3978, 8.5457], [47.3980, 8.5456]]}],
         "circles": [{"inclusion": False, "version": 1, "circle": {"center": [47.3976, 8.5458], "radius": 12.5}}]}
RALLY = {"version": 2, "points": [[47.3979, 8.5453, 15.0], [47.3975, 8.5459, 20.0]]}


def plan(fence=FENCE, rally=RALLY):
    return json.dumps({"fileType": "Plan", "version": 1, "geoFence": fence, "rallyPoints": rally,
                       "mission": {"version": 2, "items": [], "plannedHomePosition": [LAT, LON, 488]}})


def test_that_fence_and_rally_points_read_as_mavsdk_imports_them():
    fence, rally = read_plan_areas(plan(), "x.plan")
    assert [it.command for it in fence] == [5001] * 4 + [5002] * 3 + [5004, 5000]
    assert [it.param1 for it in fence[:7]] == [4.0] * 4 + [3.0] * 3 and fence[7].param1 == 12.5
    assert fence[0].x == 473972000 and fence[0].y == 85450000 and fence[0].frame == 0
    assert [it.seq for it in fence] == list(range(9)) and all(it.mission_type == 1 for it in fence)
    assert fi.validate_fence(fence).ok and fi.validate_rally(rally).ok
    assert [(it.command, it.x, it.z, it.frame) for it in rally] == [(5100, 473979000, 15.0, 3), (5100, 473975000, 20.0, 3)]


def test_that_writing_them_back_gives_the_same_json():
    fence, rally = read_plan_areas(plan(), "x.plan")
    assert format_fence(fence) == FENCE
    assert format_rally(rally) == RALLY
    again = read_plan_areas(with_areas(plan({"version": 2, "polygons": [], "circles": []}, None), fence, rally), "y")
    assert again == (fence, rally)


def test_that_qgc_version_rules_hold():
    assert read_plan_areas(plan({"version": 1, "polygon": [[1, 2]]}, None), "x") == ([], [])  # v1: ignored
    with pytest.raises(MissionFileError, match="GeoFence supports version 2"):
        read_plan_areas(plan(dict(FENCE, version=3)), "x")
    assert read_plan_areas(plan(None, rally=dict(RALLY, version=1)), "x") == ([], [])  # v1: ignored, as QGC
    with pytest.raises(MissionFileError, match="rally points support version 2"):
        read_plan_areas(plan(rally=dict(RALLY, version=3)), "x")
    with pytest.raises(MissionFileError, match="radius"):
        read_plan_areas(plan(dict(FENCE, circles=[{"inclusion": True, "circle": {"center": [LAT, LON], "radius": 0}}])),
                        "x")

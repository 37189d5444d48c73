"""The report's geofence and rally points: read from the flight directory's fence_rally.plan
(as fly writes it) in NED around home, and drawn on the top view (closed polygons, circles to
scale, exclusion areas hatched, rally points numbered)."""
from __future__ import annotations

import json
import shutil

import matplotlib
import numpy as np
import pytest
from conftest import REPO

from mavreact.flightlog.areas import draw_areas_top, load_areas
from sitl.geodesy import DEFAULT_HOME

matplotlib.use("Agg")


def test_that_the_fence_and_rally_points_of_a_flight_are_drawn_to_scale(tmp_path):
    shutil.copy(REPO / "mission_files" / "fence_rally.plan", tmp_path / "fence_rally.plan")
    areas, why = load_areas(tmp_path, DEFAULT_HOME)
    assert why is None and len(areas.fence.areas) == 2 and areas.rally_ned_m.shape == (2, 3)
    assert areas.rally_ned_m[0, :2] == pytest.approx((33.4, -22.6), abs=0.2)  # 0.0003 deg north, west
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    draw_areas_top(ax, areas)
    lines = {line.get_label(): line for line in ax.get_lines()}
    polygon = lines["fence: inclusion"]
    assert len(polygon.get_xdata()) == 5  # four corners, closed
    circle = lines["fence: exclusion"]
    e, n = np.asarray(circle.get_xdata()), np.asarray(circle.get_ydata())
    centre = areas.fence.areas[1].center_ne_m
    assert np.hypot(n - centre[0], e - centre[1]) == pytest.approx(8.0, abs=1e-6)  # the radius, in metres
    assert "rally points (2)" in lines and len(ax.patches) == 1  # the hatched exclusion
    assert [t.get_text() for t in ax.texts] == ["R0", "R1"]
    plt.close(fig)


def test_that_a_flight_without_areas_has_none_and_a_broken_one_says_why(tmp_path):
    assert load_areas(tmp_path, None) == (None, None)
    (tmp_path / "fence_rally.plan").write_text(json.dumps({"fileType": "Plan", "version": 1,
                                                            "geoFence": {"version": 7}}))
    areas, why = load_areas(tmp_path, None)
    assert areas is None and "version 2" in why


def test_that_fly_finds_each_vehicles_mission_file(tmp_path):
    from mavreact.fly.areas import mission_file_of, upload_areas
    for name in ("b.plan", "a.waypoints", "notes.txt"):
        (tmp_path / name).write_text("x")
    assert mission_file_of(tmp_path, 0) == tmp_path / "a.waypoints"  # name order, mission files only
    assert mission_file_of(tmp_path, 1) == tmp_path / "b.plan" and mission_file_of(tmp_path, 2) is None
    assert mission_file_of(tmp_path / "a.waypoints", 5) == tmp_path / "a.waypoints"
    assert upload_areas(None, tmp_path / "a.waypoints", tmp_path / "out.plan") == ""  # nothing to send
    assert upload_areas(None, None, tmp_path / "out.plan") == "" and not (tmp_path / "out.plan").exists()

"""ArduPilot's and MAVProxy's fence and rally text files, read as pymavlink's mavwp reads
them: the old 'lat lon' fence (return point, vertices, closing point), the old RALLY lines,
and QGC WPL 110 files of fence or rally items (no home line). Missions are left alone."""
from __future__ import annotations

import pytest

from mavreact.mission import fence_items as fi
from mavreact.mission.files import MissionFileError
from mavreact.mission.files.area_files import read_area_file

OLD_FENCE = """# return point, four vertices, closing point
47.397742 8.545594
47.3972 8.5450
47.3972 8.5462
47.3983 8.5462
47.3983 8.5450
47.3972 8.5450
"""


def test_that_an_old_fence_file_is_a_return_point_and_one_inclusion_polygon():
    kind, items = read_area_file(OLD_FENCE, "fence.txt")
    assert kind == 1 and [it.command for it in items] == [5000] + [5001] * 4
    assert [it.param1 for it in items[1:]] == [4.0] * 4 and items[1].x == 473972000
    assert fi.validate_fence(items).ok


def test_that_old_rally_lines_are_rally_points():
    kind, items = read_area_file("RALLY 47.3979 8.5453 15 30 0 0\nRALLY 47.3975 8.5459 20 30 0 0\n", "r.txt")
    assert kind == 2 and [(it.command, it.x, it.z, it.frame) for it in items] == [(5100, 473979000, 15.0, 3),
                                                                                   (5100, 473975000, 20.0, 3)]


def test_that_mavproxy_wpl_fence_and_rally_files_read_without_a_home_line():
    rows = "\n".join(f"{k}\t0\t0\t5001\t3\t0\t0\t0\t{lat}\t{lon}\t0\t0" for k, (lat, lon) in
                     enumerate([(47.3972, 8.5450), (47.3972, 8.5462), (47.3983, 8.5462)]))
    kind, items = read_area_file("QGC WPL 110\n" + rows + "\n", "f.waypoints")
    assert kind == 1 and len(items) == 3 and items[0].seq == 0 and items[2].y == 85462000
    kind, items = read_area_file("QGC WPL 110\n0\t0\t3\t5100\t0\t0\t0\t0\t47.3979\t8.5453\t15\t0\n", "r.waypoints")
    assert kind == 2 and items[0].z == 15.0


def test_that_missions_are_not_area_files_and_broken_areas_are_refused():
    mission = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1\n"
    assert read_area_file(mission, "m.waypoints") is None
    with pytest.raises(MissionFileError, match="return point, at least 3 vertices"):
        read_area_file("47.39 8.54\n47.40 8.54\n47.40 8.55\n", "f.txt")
    with pytest.raises(MissionFileError, match="line 2"):
        read_area_file("RALLY 47.3979 8.5453 15 30 0 0\nRALLY 47.39 north 15 30 0 0\n", "r.txt")
    with pytest.raises(MissionFileError, match="vertex count"):
        read_area_file("QGC WPL 110\n0\t0\t0\t5001\t2\t0\t0\t0\t47.3972\t8.5450\t0\t0\n", "f.waypoints")

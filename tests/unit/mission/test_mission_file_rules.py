"""The twelve rules of docs/mission-file-rules.md, each with a small file written for it.

Every expected value is worked out here from the rule (QGroundControl's MissionController /
JsonHelper / RallyPointController, pymavlink's mavwp, PX4's MissionFeasibilityChecker,
ArduCopter's ModeAuto), not taken from what the code printed.
"""
from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mavreact.mission import items as mi
from mavreact.mission.files import MissionFileError, parse_mission, read_mission_file, save_mission
from mavreact.mission.files.plan_areas import read_plan_areas
from mavreact.mission.summary import FlightLimits, render_summary, summarize
from mavreact.mission.validate import start_warnings
from sitl.geodesy import Home

REPO = Path(__file__).resolve().parents[3]
DOC = REPO / "docs" / "mission-file-rules.md"
HOME_LINE = "0\t1\t0\t16\t0\t0\t0\t0\t47.3977420\t8.5455940\t488\t1"


def wpl(*rows: str, header: str = "QGC WPL 110") -> str:
    return "\n".join([header, *rows]) + "\n"


def e7(deg: float) -> int:
    return int(round(deg * 1e7))


def doc_reasons() -> list[str]:
    section = DOC.read_text().split("## Why a file is refused", 1)[1].split("\n## ", 1)[0]
    return [m.group(1) for line in section.splitlines() if (m := re.match(r"\| `([^`]+)`", line))]


def refused(text: str, fmt: str) -> list:
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, fmt, "f")
    problems = info.value.problems
    reasons = doc_reasons()
    for p in problems:  # every refusal is one the documentation's table lists
        assert any(r in p.what for r in reasons), p
    return problems


# 1 ----------------------------------------------------------------------------------------------
def _v1_item(ident, command, coordinate, param1=0.0, param2=0.0, frame=3):
    return {"autoContinue": True, "command": command, "coordinate": coordinate, "frame": frame, "id": ident,
            "param1": param1, "param2": param2, "param3": 0, "param4": 0, "type": "missionItem"}


def test_rule_1_a_legacy_mission_without_file_type_is_converted_as_qgroundcontrol_does():
    doc = {"MAV_AUTOPILOT": 12, "complexItems": [], "groundStation": "QGroundControl", "version": "1.0",
           "plannedHomePosition": _v1_item(0, 16, [47.25, 8.5, 400.0], frame=0),
           "items": [_v1_item(1, 22, [47.2501, 8.5001, 15.0]), _v1_item(2, 16, [47.2502, 8.5002, 20.0], param1=3),
                     _v1_item(3, 177, [0, 0, 0], param1=2, param2=4, frame=2)]}
    mf = parse_mission(json.dumps(doc), "waypoints", "old.mission")
    assert mf.home == Home(47.25, 8.5, 400.0)
    assert [(it.command, it.x, it.y, it.z) for it in mf.items[:2]] == [
        (22, e7(47.2501), e7(8.5001), 15.0), (16, e7(47.2502), e7(8.5002), 20.0)]
    assert mf.items[1].param1 == 3.0
    # V1 numbers items by "id" with home as 0: DO_JUMP to id 2 is the second item (index 1)
    assert (mf.items[2].command, mf.items[2].param1, mf.items[2].param2) == (177, 1.0, 4.0)
    assert any("fileType" in w.where for w in mf.warnings)
    doc["version"] = "0.9"
    (problem,) = refused(json.dumps(doc), "waypoints")
    assert problem.where == "version" and "reads .mission files of version" in problem.what


# 2 ----------------------------------------------------------------------------------------------
def _plan(items, home=(47.25, 8.5, 400.0), **extra):
    doc = {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
           "geoFence": {"circles": [], "polygons": [], "version": 2}, "rallyPoints": {"points": [], "version": 2},
           "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "hoverSpeed": 5, "items": items,
                       "plannedHomePosition": list(home)}}
    doc.update(extra)
    return json.dumps(doc)


def _simple(command, params, frame=3, jump_id=1, **keys):
    return {"type": "SimpleItem", "autoContinue": True, "command": command, "frame": frame, "doJumpId": jump_id,
            "params": params, **keys}


def test_rule_2_a_null_altitude_is_refused_in_the_users_words_naming_terrain_where_qgroundcontrol_computes_it():
    terrain = _simple(16, [0, 0, 0, None, 47.2501, 8.5001, None], frame=0,
                      AltitudeMode=3, Altitude=30, AMSLAltAboveTerrain=None)
    (problem,) = refused(_plan([terrain]), "plan")
    assert problem.where == "mission.items[0].params[6]"
    assert "null" in problem.what and "terrain" in problem.what and "nan" not in problem.what.lower()
    (problem,) = refused(_plan([_simple(16, [0, 0, 0, None, 47.2501, 8.5001, None])]), "plan")
    assert "altitude is null" in problem.what and "give the item an altitude" in problem.what
    # a null where the command reads no altitude is NaN, as QGroundControl's possibleNaNJsonValue
    land = parse_mission(_plan([_simple(21, [0, 0, 0, None, 47.2501, 8.5001, None])]), "plan")
    assert math.isnan(land.items[0].z)


# 3 ----------------------------------------------------------------------------------------------
def test_rule_3_a_planned_home_with_a_null_altitude_loads_without_altitude(tmp_path):
    mf = parse_mission(_plan([_simple(16, [0, 0, 0, None, 47.2501, 8.5, 10])], home=(47.25, 8.5, None)), "plan")
    assert (mf.home.lat_deg, mf.home.lon_deg) == (47.25, 8.5) and math.isnan(mf.home.alt_m)
    assert any("no altitude" in w.what for w in mf.warnings)
    s = summarize(mf.items, mf.home)
    assert math.isclose(s.legs[0].distance_m, math.hypot(0.0001 * 111_200, 10), rel_tol=0.01)  # 11.1 m north, up 10
    assert any("no altitude" in n for n in s.notes)
    save_mission(tmp_path / "back.plan", mf.items, mf.home)  # written back as QGroundControl wrote it: null
    assert json.loads((tmp_path / "back.plan").read_text())["mission"]["plannedHomePosition"] == [47.25, 8.5, None]


# 4 ----------------------------------------------------------------------------------------------
def test_rule_4_autocontinue_0_loads_and_is_said_to_hold():
    mf = parse_mission(wpl(HOME_LINE, "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1",
                           "2\t0\t3\t16\t0\t0\t0\t0\t47.3980\t8.5456\t10\t0"), "waypoints")
    assert [it.autocontinue for it in mf.items] == [1, 0]
    assert start_warnings(mf.items, mf.home) == ["item 1: autocontinue 0: the mission holds at it until continued"]
    table = render_summary(summarize(mf.items, mf.home))
    assert "holds until continued (autocontinue 0)" in list(table.columns[6].cells)[1]


# 5 ----------------------------------------------------------------------------------------------
def test_rule_5_stray_coordinates_of_a_do_item_that_reads_none_are_ignored():
    mf = parse_mission(wpl(HOME_LINE, "1\t0\t2\t178\t1\t8\t-1\t0\t47.3977\t8.5456\t0\t1"), "waypoints")
    (it,) = mf.items
    assert (it.command, it.param2, it.x, it.y) == (178, 8.0, 0, 0)
    (w,) = mf.warnings
    assert w.where.startswith("line 3 column 9") and "does not read param5/param6" in w.what
    # DO_DIGICAM_CONTROL reads param5 (its shooting command): a fraction there is still refused
    (problem,) = refused(wpl(HOME_LINE, "1\t0\t2\t203\t0\t0\t0\t0\t0.5\t0\t0\t1"), "waypoints")
    assert "whole number" in problem.what
    # a command that flies to its coordinates, in the MISSION frame, is refused for its frame (as an
    # old QGroundControl .mission wrote a takeoff), not for the fractions of its coordinates
    (problem,) = refused(wpl(HOME_LINE, "1\t0\t2\t22\t0\t0\t0\t0\t47.66\t-122.29\t50\t1"), "waypoints")
    assert problem.what.startswith("frame 2 (MISSION) is not supported for NAV_TAKEOFF: use a global")


# 6 ----------------------------------------------------------------------------------------------
def test_rule_6_sequence_numbers_that_skip_or_start_elsewhere_are_renumbered_by_position():
    mf = parse_mission(wpl("3\t1\t0\t16\t0\t0\t0\t0\t47.3977420\t8.5455940\t488\t1",
                           "7\t0\t3\t16\t0\t0\t0\t0\t47.3980\t8.5456\t10\t1",
                           "8\t0\t3\t16\t0\t0\t0\t0\t47.3981\t8.5456\t10\t1",
                           "12\t0\t2\t177\t1\t2\t0\t0\t0\t0\t0\t1"), "waypoints")
    assert [it.seq for it in mf.items] == [0, 1, 2]
    assert [it.x for it in mf.items[:2]] == [e7(47.3980), e7(47.3981)]
    assert mf.items[2].param1 == 0.0  # the target is the file's line by position (home = 0), as mavwp keeps it
    (w,) = mf.warnings
    assert w.where == "line 2" and "sequence number 3 where 0 was expected" in w.what


# 7 ----------------------------------------------------------------------------------------------
def test_rule_7_version_1_rally_points_are_ignored_as_qgroundcontrol_ignores_them():
    text = _plan([_simple(16, [0, 0, 0, None, 47.2501, 8.5, 10])], rallyPoints={"version": 1, "points": [[1, 2]]})
    mf = parse_mission(text, "plan")
    assert len(mf.items) == 1 and read_plan_areas(text, "f") == ([], [])
    assert any(w.where == "rallyPoints.version" for w in mf.warnings)


# 8 ----------------------------------------------------------------------------------------------
def test_rule_8_a_wpl_home_of_0_0_is_no_home_the_vehicles_is_used_and_no_leg_from_home_is_counted():
    mf = parse_mission(wpl("0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1", "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1",
                           "2\t0\t3\t16\t0\t0\t0\t0\t47.3977\t8.5456\t10\t1",
                           "3\t0\t3\t16\t0\t0\t0\t0\t47.3986\t8.5456\t10\t1"), "waypoints")
    assert mf.home is None and any("vehicle's home" in w.what for w in mf.warnings)
    s = summarize(mf.items, mf.home)
    assert not s.home_known
    north = 0.0009 * 111_195  # 0.0009 degrees of latitude (mean earth radius, within 1 %)
    assert [round(leg.distance_m) for leg in s.legs[:2]] == [10, 0]  # climb under item 1; it is there
    assert math.isclose(s.legs[2].distance_m, north, rel_tol=0.01)
    assert s.total_distance_m < 200  # not the 6,371 km from 0, 0
    assert "home: the vehicle's" in _caption(s)


def _caption(s) -> str:
    return render_summary(s).caption


# 9 ----------------------------------------------------------------------------------------------
def test_rule_9_px4s_feasibility_warnings_and_arducopters_altitude_0():
    home = Home(47.3977420, 8.5455940, 488.0)
    items = [mi.MissionItem(0, 3, mi.NAV_TAKEOFF, z=2.5),
             mi.MissionItem(1, 3, mi.NAV_WAYPOINT, x=e7(47.398), y=e7(8.5456), z=0.0),
             mi.MissionItem(2, 3, mi.NAV_WAYPOINT, x=e7(47.398), y=e7(8.5457), z=-5.0),
             mi.MissionItem(3, 0, mi.NAV_WAYPOINT, x=e7(47.398), y=e7(8.5458), z=480.0),
             mi.MissionItem(4, 3, mi.NAV_LAND, z=0.0)]
    warned = start_warnings(items, home, acceptance_radius_m=2.0)
    assert warned == [
        "item 0: takeoff to 2.5 m above home: PX4 refuses a takeoff lower than 3 m (acceptance radius + 1 m)",
        "item 1: NAV_WAYPOINT at altitude 0 above home: ArduCopter keeps the current altitude there; this vehicle, "
        "as PX4, flies to altitude 0 above home",
        "item 2: NAV_WAYPOINT 5 m below home (PX4: \"Waypoint below home\")",
        "item 3: NAV_WAYPOINT 8 m below home (PX4: \"Waypoint below home\")"]
    assert start_warnings(items[:1], home, acceptance_radius_m=1.0) == []  # 2.5 - 1 >= 1
    amsl_takeoff = mi.MissionItem(0, 0, mi.NAV_TAKEOFF, z=100.0)  # 388 m below home: refused at start
    assert start_warnings([amsl_takeoff], home) == [
        "item 0: takeoff to 388 m below home: the vehicle refuses to start the mission (PX4: \"Takeoff altitude too "
        "low\")"]


def test_rule_9_a_first_line_that_is_no_home_row_is_said_to_be_taken_as_home():
    mf = parse_mission(wpl("0\t0\t3\t22\t0\t0\t0\t0\t47.3977\t8.5456\t10\t1",
                           "1\t0\t3\t16\t0\t0\t0\t0\t47.3980\t8.5456\t10\t1"), "waypoints")
    assert len(mf.items) == 1 and any("taken as home" in w.what for w in mf.warnings)


# 10 ---------------------------------------------------------------------------------------------
def test_rule_10_a_written_wpl_home_reads_back_exactly(tmp_path):
    home = Home(-35.36326210, 149.16523780, 584.0899963)  # Mission Planner writes 8 decimals
    path = tmp_path / "m.waypoints"
    save_mission(path, [mi.MissionItem(0, 3, mi.NAV_WAYPOINT, x=e7(-35.3633), y=e7(149.1653), z=20.0)], home)
    back = read_mission_file(path)
    assert back.home == home
    assert path.read_text().splitlines()[1].split("\t")[8:11] == ["-35.3632621", "149.1652378", "584.0899963"]


# 11 ---------------------------------------------------------------------------------------------
def test_rule_11_show_says_the_speeds_it_used():
    local = mi.FRAME_LOCAL_NED
    items = [mi.MissionItem(0, local, mi.NAV_WAYPOINT, x=0.0, y=0.0, z=-10.0),
             mi.MissionItem(1, 2, mi.DO_CHANGE_SPEED, param1=1.0, param2=8.0, param3=-1.0),
             mi.MissionItem(2, local, mi.NAV_WAYPOINT, x=80.0, y=0.0, z=-10.0)]
    s = summarize(items, limits=FlightLimits(cruise_m_s=5.0))
    assert s.speeds == [(None, 5.0), (1, 8.0)]
    assert math.isclose(s.total_time_s, 10 / 3 + 80 / 8)
    assert "at 5 m/s cruise, 8 m/s from item 1 (DO_CHANGE_SPEED)" in " ".join(_caption(s).split())


# 12 ---------------------------------------------------------------------------------------------
def test_rule_12_a_plan_holding_wpl_is_read_as_wpl_and_a_tab_separated_header_is_named():
    text = wpl(HOME_LINE, "1\t0\t3\t16\t0\t0\t0\t0\t47.3980\t8.5456\t10\t1")
    mf = parse_mission(text, "plan")
    assert len(mf.items) == 1 and mf.read_as == "waypoints" and "named .plan" in mf.warnings[0].what
    for fmt in ("plan", "waypoints"):
        (problem,) = refused(text.replace("QGC WPL 110", "QGC\tWPL\t110"), fmt)
        assert problem.where == "line 1" and "QGC WPL 110 file whose header" in problem.what
        assert "single spaces" in problem.what


# show --json ------------------------------------------------------------------------------------
def _show_json(path) -> tuple[int, dict]:
    run = subprocess.run([sys.executable, "-m", "mavreact", "mission", "show", "--json", str(path)], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    return run.returncode, json.loads(run.stdout)


def test_show_json_prints_the_parsed_mission_and_refusals_with_their_location(tmp_path):
    path = tmp_path / "m.waypoints"
    path.write_text(wpl(HOME_LINE, "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1",
                        "2\t0\t2\t178\t1\t8\t-1\t0\t47.3977\t8.5456\t0\t1",
                        "3\t0\t3\t16\t0\t0\t0\tnan\t47.3980\t8.5456\t10\t0"))
    code, doc = _show_json(path)
    assert code == 0 and doc["schema"] == "mavreact.mission-show/1" and doc["loaded"] and doc["refusals"] == []
    assert doc["home"] == {"latitude": 47.397742, "longitude": 8.545594, "altitude_m": 488, "source": "file"}
    assert [(i["command_name"], i["frame_name"]) for i in doc["items"]] == [
        ("NAV_TAKEOFF", "GLOBAL_RELATIVE_ALT"), ("DO_CHANGE_SPEED", "MISSION"), ("NAV_WAYPOINT", "GLOBAL_RELATIVE_ALT")]
    assert doc["items"][2]["params"] == [0, 0, 0, None] and doc["items"][2]["autocontinue"] == 0
    assert doc["items"][2]["position"] == {"latitude": 47.398, "longitude": 8.5456, "altitude_m": 10,
                                           "altitude_ref": "home"}
    assert doc["items"][1]["position"] is None
    assert doc["totals"]["speeds"] == [{"from_item": None, "m_s": 5.0}, {"from_item": 1, "m_s": 8.0}]
    assert {w["where"] for w in doc["warnings"]} >= {"line 4 column 9 (param5 (x))", "item 2"}
    bad = tmp_path / "bad.waypoints"
    bad.write_text(wpl(HOME_LINE, "1\t0\t3\t16\t0\t0\t0\t0\t91\t8.5456\t10\t1"))
    code, doc = _show_json(bad)
    assert code == 2 and not doc["loaded"] and doc["items"] == []
    assert doc["refusals"] == [{"where": "line 3 column 9 (latitude)", "what": "latitude 91.0 is out of range [-90, 90]"}]


def test_show_json_of_a_plan_has_its_home_fence_and_rally_points():
    code, doc = _show_json(REPO / "mission_files" / "fence_rally.plan")
    plan = json.loads((REPO / "mission_files" / "fence_rally.plan").read_text())
    lat, lon, alt = plan["mission"]["plannedHomePosition"]
    assert code == 0 and doc["format"] == "plan"
    assert doc["home"] == {"latitude": lat, "longitude": lon, "altitude_m": alt, "source": "file"}
    vertices = sum(len(p["polygon"]) for p in plan["geoFence"]["polygons"])
    circles = len(plan["geoFence"]["circles"])
    names = [i["command_name"] for i in doc["fence"]]
    assert len([n for n in names if "POLYGON_VERTEX" in n]) == vertices and len([n for n in names if "CIRCLE" in n]) == circles
    assert [(r["command_name"], r["position"]["latitude"], r["position"]["longitude"]) for r in doc["rally"]] == [
        ("NAV_RALLY_POINT", p[0], p[1]) for p in plan["rallyPoints"]["points"]]


def test_rule_6_a_fence_list_with_skipped_numbers_is_numbered_by_position_too():
    from mavreact.mission.files.area_files import read_area_file
    corners = [(47.3972, 8.5450), (47.3972, 8.5462), (47.3983, 8.5462), (47.3983, 8.5450)]
    text = wpl(*(f"{seq}\t0\t0\t5001\t4\t0\t0\t0\t{lat}\t{lon}\t0\t1"
                 for seq, (lat, lon) in zip((0, 1, 5, 9), corners)))
    kind, items = read_area_file(text, "f")
    assert kind == mi.MISSION_TYPE_FENCE and [it.seq for it in items] == [0, 1, 2, 3]
    assert [(it.x, it.y) for it in items] == [(e7(lat), e7(lon)) for lat, lon in corners]


def test_rule_12_qgc_wpl_120_has_no_home_line_and_numbers_jumps_without_it():
    """QGroundControl's _loadTextMissionFile: 120 is "Old QGC file, no planned home position"."""
    mf = parse_mission(wpl("0\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1", "1\t0\t3\t16\t0\t0\t0\t0\t47.3980\t8.5456\t10\t1",
                           "2\t0\t2\t177\t1\t3\t0\t0\t0\t0\t0\t1", header="QGC WPL 120"), "waypoints")
    assert mf.home is None and [it.command for it in mf.items] == [22, 16, 177]
    assert (mf.items[2].param1, mf.items[2].param2) == (1.0, 3.0)  # item 1 of the file is item 1 flown
    assert any("no home line" in w.what for w in mf.warnings)

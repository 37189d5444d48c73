"""Mission files: round trips, every problem listed at once, precision, refusals, atomic writes."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest
from pymavlink import mavwp

from mavreact.errors import UserError
from mavreact.mission import items as mi
from mavreact.mission.files import (
    MissionFileError,
    load_mission,
    parse_mission,
    read_mission_file,
    same_items,
    samples,
    save_mission,
)
from mavreact.mission.files.checks import format_deg_e7, format_real, to_float32
from mavreact.mission.items import MissionItem
from sitl.geodesy import Home

REPO = Path(__file__).resolve().parents[3]
SAMPLES_DIR = REPO / "mission_files"
HOME = Home(47.397742, 8.545594, 488.0)


def _wpl(*rows: str) -> str:
    return "QGC WPL 110\n" + "\n".join(rows) + "\n"


HOME_ROW = "0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1"


@pytest.mark.parametrize("name", sorted(samples.SAMPLES))
def test_that_each_committed_sample_is_what_its_generator_makes(name, tmp_path):
    fresh = tmp_path / name
    save_mission(fresh, samples.SAMPLES[name](), samples.HOME)
    assert fresh.read_text() == (SAMPLES_DIR / name).read_text()


@pytest.mark.parametrize("name", sorted(samples.SAMPLES))
@pytest.mark.parametrize("ext", [".waypoints", ".plan"])
def test_that_every_sample_round_trips_exactly_through_both_formats(name, ext, tmp_path):
    original = read_mission_file(SAMPLES_DIR / name)
    out = tmp_path / f"copy{ext}"
    save_mission(out, original.items, original.home)
    again = read_mission_file(out)
    assert same_items(again.items, original.items, compare_current=True)
    assert again.home == original.home


def test_that_the_stress_sample_has_1000_items_and_the_paper_cases_say_what_the_paper_says():
    assert len(load_mission(SAMPLES_DIR / "stress_1000.waypoints")) == 1000
    case1 = load_mission(SAMPLES_DIR / "paper_case1.waypoints")
    assert [it.command for it in case1] == [mi.NAV_TAKEOFF, mi.NAV_WAYPOINT]
    from sitl.geodesy import geodetic_to_ned
    n, e, _ = geodetic_to_ned(case1[1].lat_deg, case1[1].lon_deg, HOME.alt_m, HOME)
    assert abs(n - 5.0) < 0.02 and abs(e - 5.0) < 0.02 and case1[1].z == 10.0  # [5, 5, -10] NED
    loiter = [it for it in load_mission(SAMPLES_DIR / "paper_case2.waypoints") if it.command == mi.NAV_LOITER_TURNS]
    assert len(loiter) == 1 and abs(loiter[0].param3) == 10.0 and loiter[0].z == 10.0


def test_that_line_0_is_home_and_do_jump_targets_shift_as_qgroundcontrol_does():
    text = _wpl(HOME_ROW,
                "1\t0\t3\t16\t0\t0\t0\t0\t47.3978\t8.5456\t10\t1",
                "2\t0\t3\t16\t0\t0\t0\t0\t47.3979\t8.5457\t10\t1",
                "3\t0\t2\t177\t1\t3\t0\t0\t0\t0\t0\t1")  # jump to file line seq 1 = mission item 0
    mf = parse_mission(text, "waypoints")
    assert mf.home == HOME
    assert [it.seq for it in mf.items] == [0, 1, 2]
    assert mf.items[2].command == mi.DO_JUMP and mf.items[2].param1 == 0.0 and mf.items[2].param2 == 3.0
    assert mf.items[0].x == 473978000 and mf.items[0].y == 85456000


def test_that_a_broken_file_lists_every_problem_at_once_with_its_line(tmp_path):
    text = _wpl(
        HOME_ROW,                                                              # line 2
        "1\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t10",                            # line 3: 11 columns
        "2\t0\t3\t16\t0\t0\t0\t0\tnorth\t8.54\t10\t1",                         # line 4: a word
        "3\t0\t3\t16\t0\t0\t0\t0\tnan\t8.54\t10\t1",                           # line 5: NaN latitude
        "4\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\tinf\t1",                        # line 6: infinite altitude
        "5\t0\t3\t16\t0\t0\t0\t0\t91.5\t8.54\t10\t1",                          # line 7: latitude range
        "6\t0\t3\t16\t0\t0\t0\t0\t47.39\t-200\t10\t1",                         # line 8: longitude range
        "7\t0\t4\t16\t0\t0\t0\t0\t47.39\t8.54\t10\t1",                         # line 9: frame 4 (LOCAL_ENU)
        "8\t0\t3\t216\t0\t0\t0\t0\t47.39\t8.54\t10\t1",                        # line 10: DO_SPRAYER
        "10\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t10\t1",                        # line 11: 9 is missing
    )
    path = tmp_path / "broken.waypoints"
    path.write_text(text)
    with pytest.raises(MissionFileError) as info:
        load_mission(path)
    found = {(p.where.split(" column")[0], key) for p in info.value.problems
             for key in ("columns", "not a number", "NaN", "infinite", "latitude", "longitude", "frame",
                         "command", "sequence") if key in p.what}
    expected = {("line 3", "columns"), ("line 4", "not a number"), ("line 5", "NaN"), ("line 6", "infinite"),
                ("line 7", "latitude"), ("line 8", "longitude"), ("line 9", "frame"), ("line 10", "command")}
    assert expected <= found
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "nothing was loaded" in message
    for where, _ in expected:
        assert f"  {where}" in message
    assert "LOCAL_ENU" in message and "216 DO_SPRAYER, ArduPilot only" in message
    assert "sequence" not in message  # renumbered by position, as mavwp and QGroundControl load it


def test_that_a_file_without_the_header_is_refused_on_line_1():
    with pytest.raises(MissionFileError) as info:
        parse_mission("0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", "waypoints", "x.waypoints")
    assert info.value.problems[0].where == "line 1" and "QGC WPL 110" in info.value.problems[0].what


def test_that_nan_is_allowed_as_a_yaw_and_in_unused_params_but_not_in_a_used_one():
    ok = parse_mission(_wpl(HOME_ROW, "1\t0\t3\t16\t0\t0\t0\tnan\t47.39\t8.54\t10\t1",
                            "2\t0\t3\t18\t1\t0\t10\tnan\t47.39\t8.54\t10\t1"), "waypoints")
    assert math.isnan(ok.items[0].param4) and math.isnan(ok.items[1].param4)  # LOITER_TURNS reads no param4
    with pytest.raises(MissionFileError) as info:
        parse_mission(_wpl(HOME_ROW, "1\t0\t3\t18\tnan\tnan\tnan\tnan\t47.39\t8.54\t10\t1"), "waypoints")
    assert [p.where for p in info.value.problems] == ["line 3 column 5 (param1)"]  # one reason per item


def test_that_do_jump_to_a_missing_item_is_a_problem():
    with pytest.raises(MissionFileError) as info:
        parse_mission(_wpl(HOME_ROW, "1\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t10\t1",
                           "2\t0\t2\t177\t7\t1\t0\t0\t0\t0\t0\t1"), "waypoints")
    assert info.value.problems[0].where == "line 4" and "item 7" in info.value.problems[0].what


def test_that_full_precision_is_kept_where_mavproxys_writer_loses_digits(tmp_path):
    item = MissionItem(0, mi.FRAME_GLOBAL_RELATIVE_ALT, mi.NAV_WAYPOINT, x=473977421, y=-1225439987,
                       z=to_float32(12.34), param1=to_float32(0.15))
    ours = tmp_path / "ours.waypoints"
    save_mission(ours, [item], HOME)
    assert "47.3977421\t-122.5439987\t12.34" in ours.read_text()
    assert load_mission(ours) == [item]
    # An independent reader (pymavlink's, used by MAVProxy) sees the same degrees ...
    loader = mavwp.MAVWPLoader()
    loader.load(str(ours))
    assert round(loader.wp(1).x * 1e7) == 473977421 and round(loader.wp(1).y * 1e7) == -1225439987
    # ... while its writer keeps 6 decimals: 1e-7 deg (1.1 cm) of latitude lost.
    theirs = tmp_path / "theirs.waypoints"
    loader.save(str(theirs))
    assert load_mission(theirs)[0].x == 473977420


def test_that_mavproxy_reads_our_file_as_the_same_items_plus_home():
    loader = mavwp.MAVWPLoader()
    loader.load(str(SAMPLES_DIR / "square.waypoints"))
    items = load_mission(SAMPLES_DIR / "square.waypoints")
    assert loader.count() == len(items) + 1
    home = loader.wp(0)
    assert (home.x, home.y, home.z) == (47.397742, 8.545594, 488.0)
    for it in items:
        w = loader.wp(it.seq + 1)
        assert (w.frame, w.command) == (it.frame, it.command)
        # MAVProxy's wp load sends int(x * 1e7): the samples are chosen so that this is exact.
        assert (int(w.x * 1e7), int(w.y * 1e7)) == (it.x, it.y)


def test_that_format_helpers_write_exact_short_text():
    assert format_deg_e7(473977420) == "47.397742"
    assert format_deg_e7(-5) == "-0.0000005"
    assert format_real(to_float32(0.15)) == "0.15" and float(format_real(0.1)) == 0.1
    assert format_real(10.0) == "10"


def _plan(items: list, **mission) -> str:
    doc = {"fileType": "Plan", "geoFence": {"circles": [], "polygons": [], "version": 2},
           "groundStation": "QGroundControl", "version": 1,
           "mission": {"items": items, "plannedHomePosition": [47.397742, 8.545594, 488], "version": 2,
                       "hoverSpeed": 4, **mission},
           "rallyPoints": {"points": [], "version": 2}}
    return json.dumps(doc)


def _simple(command: int, params: list, frame: int = 3, jump_id: int | None = None) -> dict:
    d = {"autoContinue": True, "command": command, "frame": frame, "params": params, "type": "SimpleItem"}
    if jump_id is not None:
        d["doJumpId"] = jump_id
    return d


def test_that_a_qgroundcontrol_plan_reads_with_null_yaw_and_jump_ids():
    text = _plan([_simple(22, [0, 0, 0, None, 47.3977, 8.5456, 10], jump_id=1),
                  _simple(16, [0, 0, 0, None, 47.3978, 8.5457, 10], jump_id=2),
                  _simple(177, [2, 1, 0, 0, 0, 0, 0], frame=2, jump_id=3)])
    mf = parse_mission(text, "plan")
    assert mf.home == HOME and mf.speed_m_s == 4.0
    assert math.isnan(mf.items[0].param4) and mf.items[1].x == 473978000
    assert mf.items[2].param1 == 1.0  # doJumpId 2 is mission item 1


def test_that_a_complex_plan_item_is_refused_with_a_message_saying_so():
    survey = {"type": "ComplexItem", "complexItemType": "survey", "version": 5, "polygon": [[47.1, 8.1]]}
    text = _plan([_simple(22, [0, 0, 0, None, 47.3977, 8.5456, 10]), survey])
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, "plan", "survey.plan")
    assert info.value.problems[0].where == "mission.items[1]"
    assert "complex item 'survey'" in str(info.value) and "holds no generated mission items" in str(info.value)


def test_that_plan_problems_are_all_listed_with_json_paths():
    text = _plan([_simple(16, [0, 0, 0, 0, 95.0, 8.5, 10]),
                  _simple(16, [0, "x", 0, 0, 47.0, 8.5, 10]),
                  _simple(999, [0, 0, 0, 0, 47.0, 8.5, 10]),
                  _simple(16, [0, 0, 0], frame=3)])
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, "plan")
    wheres = [p.where for p in info.value.problems]
    assert wheres == ["mission.items[0].params[4]", "mission.items[1].params[1]", "mission.items[2].command",
                      "mission.items[3].params"]


def test_that_a_bad_fence_or_rally_point_refuses_the_whole_plan():
    doc = json.loads(_plan([_simple(16, [0, 0, 0, 0, 47.0, 8.5, 10])]))
    doc["geoFence"]["polygons"] = [{"inclusion": True, "polygon": [[47, 8], [47.1, 8]], "version": 1}]
    doc["rallyPoints"]["points"] = [[47.0, 8.5]]
    with pytest.raises(MissionFileError) as info:
        parse_mission(json.dumps(doc), "plan")
    assert [p.where for p in info.value.problems] == ["geoFence.polygons[0].polygon", "rallyPoints.points[0]"]


def test_that_invalid_json_names_its_line():
    with pytest.raises(MissionFileError) as info:
        parse_mission('{\n  "fileType": "Plan",\n  oops\n}', "plan")
    assert info.value.problems[0].where.startswith("line 3")


def test_that_plan_writing_keeps_nan_as_null_and_jumps_as_jump_ids(tmp_path):
    items = [MissionItem(0, 3, mi.NAV_TAKEOFF, param4=math.nan, x=473977420, y=85455940, z=10.0),
             MissionItem(1, 3, mi.NAV_WAYPOINT, x=473978000, y=85456000, z=10.0),
             MissionItem(2, 2, mi.DO_JUMP, param1=1.0, param2=2.0)]
    path = tmp_path / "m.plan"
    save_mission(path, items, HOME)
    doc = json.loads(path.read_text())
    assert doc["mission"]["items"][0]["params"][3] is None
    assert doc["mission"]["items"][2]["params"][0] == 2 and doc["mission"]["items"][1]["doJumpId"] == 2
    assert same_items(load_mission(path), items)


def test_that_a_failed_save_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "keep.waypoints"
    save_mission(path, samples.square(), HOME)
    before = path.read_bytes()
    bad = [MissionItem(0, 3, mi.NAV_WAYPOINT, x=math.nan, y=0, z=10.0)]
    with pytest.raises(ValueError):
        save_mission(path, bad, HOME)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["keep.waypoints"]


def test_that_unknown_extensions_and_missing_files_are_user_errors(tmp_path):
    with pytest.raises(UserError, match="unknown mission file extension"):
        load_mission(tmp_path / "m.kml")
    with pytest.raises(UserError, match="cannot read"):
        load_mission(tmp_path / "absent.waypoints")


def test_that_a_plan_written_without_a_home_reads_back_without_one(tmp_path):
    path = tmp_path / "nohome.plan"
    save_mission(path, samples.square(), None)
    assert read_mission_file(path).home is None  # not 0 N 0 E


def test_that_a_json_comment_is_named_as_a_comment():
    with pytest.raises(MissionFileError) as info:
        parse_mission('{\n  // QGroundControl plan\n  "fileType": "Plan"\n}', "plan")
    assert "JSON allows no comments" in info.value.problems[0].what and info.value.problems[0].where.startswith("line 2")


def test_that_plan_versions_are_checked_as_qgroundcontrol_checks_them():
    good = json.loads(_plan([_simple(22, [0, 0, 0, None, 47.3977, 8.5456, 10])]))
    for change, words in ((("version", 2), "newer than"), (("version", 0), "no longer supported"),
                          (("fileType", "Mission2"), "QGroundControl plan has")):
        doc = dict(good, **{change[0]: change[1]})
        with pytest.raises(MissionFileError, match=words):
            parse_mission(json.dumps(doc), "plan")
    doc = json.loads(json.dumps(good))
    doc["mission"]["version"] = 7
    with pytest.raises(MissionFileError, match="mission version 2 only"):
        parse_mission(json.dumps(doc), "plan")


def test_that_a_survey_is_flown_from_its_generated_items_and_written_back_whole(tmp_path):
    inner = [_simple(16, [0, 0, 0, None, 47.3978, 8.5457, 20], jump_id=2),
             _simple(206, [25, 0, 1, 0, 0, 0, 0], frame=2, jump_id=3),
             _simple(16, [0, 0, 0, None, 47.3979, 8.5458, 20], jump_id=4)]
    survey = {"type": "ComplexItem", "complexItemType": "survey", "version": 5, "polygon": [[47.1, 8.1]],
              "TransectStyleComplexItem": {"Items": inner, "version": 1}}
    text = _plan([_simple(22, [0, 0, 0, None, 47.3977, 8.5456, 10], jump_id=1), survey,
                  _simple(20, [0, 0, 0, 0, 0, 0, 0], frame=2, jump_id=5)])
    mf = parse_mission(text, "plan")
    assert [it.command for it in mf.items] == [22, 16, 206, 16, 20]
    path = tmp_path / "survey.plan"
    save_mission(path, mf.items, mf.home, mf.complex_items)
    doc = json.loads(path.read_text())
    assert [it["type"] for it in doc["mission"]["items"]] == ["SimpleItem", "ComplexItem", "SimpleItem"]
    assert doc["mission"]["items"][1] == survey
    assert same_items(read_mission_file(path).items, mf.items)


def test_that_a_legacy_qgroundcontrol_mission_file_is_read(tmp_path):
    legacy = {"fileType": "Mission", "version": 2, "groundStation": "QGroundControl",
              "plannedHomePosition": {"coordinate": [47.397742, 8.545594, 488], "type": "missionItem"},
              "items": [{"autoContinue": True, "command": 22, "coordinate": [47.3977, 8.5456, 10], "frame": 3,
                         "id": 1, "param1": 0, "param2": 0, "param3": 0, "param4": 0, "type": "missionItem"},
                        {"autoContinue": True, "command": 16, "coordinate": [47.3978, 8.5457, 10], "frame": 3,
                         "id": 2, "param1": 3, "param2": 0, "param3": 0, "param4": 0, "type": "missionItem"},
                        {"autoContinue": True, "command": 177, "coordinate": [0, 0, 0], "frame": 2,
                         "id": 3, "param1": 2, "param2": 1, "param3": 0, "param4": 0, "type": "missionItem"}]}
    path = tmp_path / "old.mission"
    path.write_text(json.dumps(legacy))
    mf = read_mission_file(path)
    assert mf.home == HOME and [it.command for it in mf.items] == [22, 16, 177]
    assert mf.items[1].param1 == 3.0 and mf.items[2].param1 == 1.0  # id 2 is mission item 1


def test_that_more_items_than_mavlink_can_count_are_refused_when_read():
    rows = [f"{k}\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t10\t1" for k in range(1, 65537)]
    with pytest.raises(MissionFileError, match="more than MAVLink's 65535"):
        parse_mission(_wpl(HOME_ROW, *rows), "waypoints")



def test_that_a_complex_item_of_a_kind_this_vehicle_does_not_generate_is_refused_saying_so():
    odd = {"type": "ComplexItem", "complexItemType": "FixedWingLanding", "version": 2}
    text = _plan([_simple(22, [0, 0, 0, None, 47.3977, 8.5456, 10]), odd])
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, "plan", "odd.plan")
    message = str(info.value)
    assert "holds no generated mission items" in message and "StructureScan is" in message

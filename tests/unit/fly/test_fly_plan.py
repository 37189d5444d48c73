"""``mavreact fly`` before and after the flight: arguments checked, spawn offsets, the summary."""
from __future__ import annotations

import argparse
import math
import socket
from pathlib import Path

import pytest
from conftest import REPO, allocate_instance

from mavreact.errors import UserError
from mavreact.fly import fleet, options
from mavreact.fly.summary import FlightResult, Outcome, VehicleResult, summary_lines
from mavreact.mission.files import MissionFileError
from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT, FRAME_LOCAL_NED, NAV_TAKEOFF, NAV_WAYPOINT, MissionItem
from sitl.geodesy import DEFAULT_HOME, Home, geodetic_to_ned

BASE = Home(*DEFAULT_HOME)


def args(**kw) -> argparse.Namespace:
    """``mavreact fly`` arguments; the instance is a free one (its ports are checked)."""
    values = dict(mission=str(REPO / "mission_files" / "paper_case1.waypoints"), vehicles=1, speed=None,
                  no_dashboard=True, out=None, spacing=3.0, no_bus="zenoh" not in kw and "zenoh_config" not in kw)
    values.update(kw)
    if "instance" not in values:
        values["instance"] = allocate_instance(1)
    return argparse.Namespace(**values)


# ---- spawn points and offsets ------------------------------------------------------------
def test_that_each_spawn_home_is_its_offset_east_of_the_mission_home():
    for k in range(4):
        home = fleet.spawn_home(BASE, (0.0, 3.0 * k, 0.0))
        n, e, d = geodetic_to_ned(home.lat_deg, home.lon_deg, home.alt_m, BASE)
        assert (n, e) == pytest.approx((0.0, 3.0 * k), abs=1e-6)
        assert home.alt_m == BASE.alt_m


def test_that_global_items_move_by_the_offset_and_others_stay():
    item = MissionItem(1, FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, x=473979219, y=85458589, z=15.0)
    moved = fleet.offset_item(item, BASE, (0.0, 6.0, 0.0))
    before = geodetic_to_ned(item.x / 1e7, item.y / 1e7, BASE.alt_m, BASE)
    after = geodetic_to_ned(moved.x / 1e7, moved.y / 1e7, BASE.alt_m, BASE)
    assert after[0] - before[0] == pytest.approx(0.0, abs=0.012)  # degE7 rounding: 1.1 cm north
    assert after[1] - before[1] == pytest.approx(6.0, abs=0.012)
    assert (moved.z, moved.frame, moved.command, moved.seq) == (15.0, item.frame, item.command, item.seq)

    here = MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT, NAV_TAKEOFF, x=0, y=0, z=10.0)  # take off where it stands
    local = MissionItem(2, FRAME_LOCAL_NED, NAV_WAYPOINT, x=5.0, y=5.0, z=-10.0)  # from each vehicle's own origin
    assert fleet.offset_item(here, BASE, (0.0, 6.0, 0.0)) == here
    assert fleet.offset_item(local, BASE, (0.0, 6.0, 0.0)) == local
    assert fleet.offset_item(item, BASE, (0.0, 0.0, 0.0)) == item


def test_that_vehicles_get_consecutive_instances_their_own_directories_and_homes(tmp_path):
    items = [MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT, NAV_WAYPOINT, x=473979219, y=85455940, z=10.0)]
    one = fleet.plan_vehicles(items, BASE, 1, 40, tmp_path)
    assert [(s.instance, s.sysid, s.directory) for s in one] == [(40, 41, tmp_path)]
    assert one[0].items == tuple(items) and one[0].home == BASE
    three = fleet.plan_vehicles(items, BASE, 3, 40, tmp_path, spacing_m=5.0)
    assert [s.directory for s in three] == [tmp_path / f"vehicle-{n}" for n in (41, 42, 43)]
    assert [s.offset_ned_m for s in three] == [(0.0, 0.0, 0.0), (0.0, 5.0, 0.0), (0.0, 10.0, 0.0)]
    assert three[2].gcs_url == "udpout:127.0.0.1:18612"
    sitl = fleet.sitl_argv(three[1], "max", python="py")
    assert sitl[:4] == ["py", "-m", "mavreact", "sitl"]
    assert sitl[sitl.index("--seed") + 1] == "1"  # vehicle k: the seed + k (default seed 0)
    seeded = fleet.sitl_argv(three[1], "max", python="py", seed=7)
    assert seeded[seeded.index("--seed") + 1] == "8"
    assert sitl[sitl.index("--gps-offset-ms") + 1] == "4"  # its own GPS phase; the first vehicle's is the default
    assert "--gps-offset-ms" not in fleet.sitl_argv(three[0], "max", python="py")
    assert sitl[sitl.index("--truth-csv") + 1] == str(tmp_path / "vehicle-42" / "truth.csv")
    home_arg = next(a for a in sitl if a.startswith("--home=")).split("=", 1)[1]
    ctl = fleet.controller_argv(three[1], python="py")
    assert f"--home={home_arg}" in ctl  # simulator and controller agree
    assert ctl[ctl.index("--law-csv") + 1] == str(tmp_path / "vehicle-42" / "law.csv")
    lat, lon, alt = map(float, home_arg.split(","))
    assert geodetic_to_ned(lat, lon, alt, BASE)[1] == pytest.approx(5.0, abs=1e-3)


# ---- arguments ---------------------------------------------------------------------------
def test_that_seed_and_figures_are_read_and_a_bad_seed_refused(tmp_path):
    plan = options.plan_from_args(args(out=str(tmp_path / "a"), seed=12, no_figures=True))
    assert (plan.seed, plan.figures) == (12, False)
    plan = options.plan_from_args(args(out=str(tmp_path / "b")))
    assert (plan.seed, plan.figures) == (0, True)
    with pytest.raises(UserError, match="--seed must be in"):
        options.plan_from_args(args(out=str(tmp_path / "c"), seed=-1))


def test_that_speed_is_a_positive_number_or_max():
    assert options.parse_speed("max") == "max"
    assert options.parse_speed("2.50") == "2.5"
    for bad in ("0", "-1", "fast", "nan", "inf"):
        with pytest.raises(UserError, match="--speed"):
            options.parse_speed(bad)


def test_that_a_sample_is_found_by_name_and_a_path_is_kept():
    # the checkout's mission_files/ (editable install) or the installed package data (pip install .)
    for name, found in (("paper_case1.waypoints", options.resolve_mission("paper_case1.waypoints")),
                        ("demo.waypoints", options.resolve_mission(None))):
        assert found.name == name and found.read_bytes() == (REPO / "mission_files" / name).read_bytes()
    assert options.resolve_mission("some/where.waypoints") == Path("some/where.waypoints")


def test_that_without_a_terminal_the_plan_flies_at_max_speed_into_a_new_directory(tmp_path):
    plan = options.plan_from_args(args(out=str(tmp_path / "f"), no_dashboard=False))
    assert (plan.speed, plan.dashboard) == ("max", False)  # pytest's stdout is not a terminal
    assert plan.out_dir.is_dir() and len(plan.mission.items) == 2
    assert options.plan_from_args(args(out=str(tmp_path / "g"), speed="3")).speed == "3"


def test_that_a_broken_mission_file_is_refused_before_anything_is_made(tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n1\t0\t3\t16\tx\t0\t0\t0\t95\t8.54\t10\t1\n")
    with pytest.raises(MissionFileError) as err:
        options.plan_from_args(args(mission=str(bad), out=str(tmp_path / "out")))
    assert "line 3" in str(err.value)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("change, match", [
    (dict(vehicles=0), "--vehicles"), (dict(vehicles=51), "--vehicles"), (dict(instance=-1), "--instance"),
    (dict(spacing=0.0), "--spacing"), (dict(spacing=math.nan), "--spacing"), (dict(speed="x"), "--speed"),
])
def test_that_bad_options_are_refused_by_name(tmp_path, change, match):
    with pytest.raises(UserError, match=match):
        options.plan_from_args(args(out=str(tmp_path / "o"), **change))


def test_that_a_directory_holding_a_flight_is_refused(tmp_path):
    (tmp_path / "flight.tlog").write_bytes(b"")
    with pytest.raises(UserError, match="already holds a flight"):
        options.check_out_dir(tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(UserError, match="not a directory"):
        options.check_out_dir(tmp_path / "file")


def test_that_a_taken_port_of_an_instance_is_refused():
    i = allocate_instance(1)
    assert options.taken_port(i) is None
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 18570 + i))
    try:
        assert options.taken_port(i) == f"udp {18570 + i}"
        with pytest.raises(UserError, match=f"instance {i}: udp {18570 + i} is already in use"):
            options.plan_from_args(args(instance=i))
    finally:
        s.close()


# ---- the summary -------------------------------------------------------------------------
def test_that_the_summary_says_what_happened_each_vehicle_and_where_the_log_is(tmp_path):
    report = {"rms_error_m": 0.1234, "max_error_m": 1.5}
    result = FlightResult(Outcome.COMPLETE, "vehicle 1: item 2 of 2 reached and held", tmp_path,
                          (VehicleResult(1, 2, 2, 30.0, tmp_path, report),), flight_wall_s=3.0, total_wall_s=6.54,
                          files=("flight.tlog", "truth.csv", "a.png", "b.png", "mission.waypoints", "summary.json"))
    assert summary_lines(result) == [
        "mission complete: vehicle 1: item 2 of 2 reached and held",
        "vehicle 1: 2/2 items reached, 30.0 s sim in 3.0 s wall (10.0x real time)",
        "  tracking error RMS 0.123 m, max 1.500 m in flight",
        f"the whole command took 6.5 s wall; log in {tmp_path}/",
        "  flight.tlog mission.waypoints summary.json truth.csv + 2 figures",
    ]
    assert result.exit_code == 0


def test_that_failures_and_interruptions_have_their_exit_status(tmp_path):
    failed = FlightResult(Outcome.FAILED, "vehicle 1: arming refused", tmp_path)
    assert summary_lines(failed)[0] == "flight failed: vehicle 1: arming refused" and failed.exit_code == 1
    assert FlightResult(Outcome.INTERRUPTED, "", tmp_path, signal_number=15).exit_code == 143
    assert FlightResult(Outcome.INTERRUPTED, "", tmp_path, signal_number=2).exit_code == 130
    assert FlightResult(Outcome.INTERRUPTED, "stopped by the user (q)", tmp_path).exit_code == 130


def _free_tcp_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    assert port != 7447
    return f"tcp/127.0.0.1:{port}"


def test_that_every_controller_is_a_client_of_the_bus_the_plan_names(tmp_path):
    endpoint = _free_tcp_endpoint()  # nothing listens: fly will start a router there
    plan = options.plan_from_args(args(out=str(tmp_path / "f"), zenoh=endpoint, fleet="blue"))
    assert plan.router_endpoint == endpoint
    assert plan.controller_extra == ("--zenoh", endpoint, "--fleet", "blue")
    spec = fleet.plan_vehicles([], BASE, 1, 7, tmp_path)[0]
    argv = fleet.controller_argv(spec, "py", extra=plan.controller_extra)
    assert argv[:6] == ["py", "-m", "mavreact", "controller", "--instance", "7"]
    assert argv[-4:] == ["--zenoh", endpoint, "--fleet", "blue"]


def test_that_the_bus_is_the_default_and_no_bus_opts_out(tmp_path):
    from mavreact.bus.keys import DEFAULT_ENDPOINT
    bus, router = options.bus_plan(argparse.Namespace())  # no probe: 7447 is never touched in tests
    assert bus == ["--zenoh", DEFAULT_ENDPOINT] and router == DEFAULT_ENDPOINT
    plan = options.plan_from_args(args(out=str(tmp_path / "f"), no_bus=True))
    assert plan.controller_extra == () and plan.router_endpoint is None
    assert options.plan_from_args(args(out=str(tmp_path / "g"))).controller_extra == ()  # the helper's no_bus


def test_that_a_config_file_alone_names_the_users_router(tmp_path):
    conf = tmp_path / "z.json5"
    conf.write_text("{}")
    bus, router = options.bus_plan(argparse.Namespace(zenoh_config=str(conf)))
    assert bus == ["--zenoh-config", str(conf.resolve())] and router is None


@pytest.mark.parametrize("change, match", [
    (dict(no_bus=True, zenoh="tcp/127.0.0.1:9"), "--no-bus and --zenoh"),
    (dict(zenoh="tcp/192.0.2.1:7"), "no zenoh router answers at tcp/192.0.2.1:7"),
    (dict(zenoh="nonsense"), "--zenoh 'nonsense'"),
    (dict(zenoh_config="/nonexistent.json5"), "--zenoh-config /nonexistent.json5: no such file"),
    (dict(fleet="a/b", zenoh="tcp/127.0.0.1:9"), "--fleet"),
    (dict(signing_key="/nonexistent/key"), "--signing-key /nonexistent/key"),
])
def test_that_bad_bus_and_signing_options_are_refused_by_name(tmp_path, change, match):
    with pytest.raises(UserError, match=match.replace("(", r"\(")):
        options.plan_from_args(args(out=str(tmp_path / "o"), **change))
    assert not (tmp_path / "o").exists()


def test_that_the_signing_key_goes_to_every_controller_and_to_fly(tmp_path):
    key = tmp_path / "k.hex"
    key.write_text("ab" * 32 + "\n")
    plan = options.plan_from_args(args(out=str(tmp_path / "f"), no_bus=True, signing_key=str(key)))
    assert plan.signing_key == bytes.fromhex("ab" * 32)
    assert plan.controller_extra == ("--signing-key", str(key.resolve()))


# ---- --mission-per-vehicle ---------------------------------------------------------------
def test_that_mission_per_vehicle_flies_each_file_as_written_by_its_own_vehicle(tmp_path):
    import shutil

    from mavreact.mission.files import load_mission
    shutil.copy(REPO / "mission_files" / "square.waypoints", tmp_path / "a.waypoints")
    shutil.copy(REPO / "mission_files" / "paper_case1.waypoints", tmp_path / "b.waypoints")
    plan = options.plan_from_args(args(mission=None, mission_per_vehicle=str(tmp_path), out=str(tmp_path / "out")))
    assert plan.vehicles == 2
    own = [m.items for m in plan.vehicle_missions]
    assert own[0] == load_mission(tmp_path / "a.waypoints") and own[1] == load_mission(tmp_path / "b.waypoints")
    specs = fleet.plan_vehicles(plan.mission.items, BASE, 2, plan.instance, tmp_path / "out", 3.0, own)
    assert [list(s.items) for s in specs] == own  # not shifted: each file is flown as written


@pytest.mark.parametrize("setup, message", [
    (lambda d: None, "no .waypoints or .plan files"),
    (lambda d: (d / "x.waypoints").write_text("QGC WPL 110\nbroken\n"), "x.waypoints"),
])
def test_that_a_bad_mission_folder_is_refused_in_one_line(tmp_path, setup, message):
    setup(tmp_path)
    with pytest.raises(UserError, match=message):
        options.plan_from_args(args(mission=None, mission_per_vehicle=str(tmp_path)))


def test_that_a_mission_and_a_mission_folder_together_are_refused(tmp_path):
    with pytest.raises(UserError, match="not both"):
        options.plan_from_args(args(mission_per_vehicle=str(tmp_path)))


def test_that_a_southern_western_home_reaches_the_processes_as_a_value_not_an_option():
    from mavreact.commands.controller import register
    spec = fleet.plan_vehicles([], Home(-35.362881, -149.165222, 582.0), 1, 7, Path("."))[0]
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(fleet.controller_argv(spec, python="py")[3:])
    assert args.home.startswith("-35.362881") and ",-149.165222" in args.home


def test_that_params_and_faults_are_read_checked_and_enable_failure_injection(tmp_path):
    plan = options.plan_from_args(args(out=str(tmp_path / "f"), param=["rct_kp=2", "RCT_THR_LAW=1"],
                                       fault=["8:motor:1:ok", "3:motor:1:thrust:70"]))
    assert plan.params == (("RCT_KP", 2.0, False), ("RCT_THR_LAW", 1, True), ("SYS_FAILURE_EN", 1, True))
    assert [(f.at_s, f.params) for f in plan.faults] == [(3.0, (101, 4, 1, 70.0)), (8.0, (101, 0, 1))]  # in time order
    plain = options.plan_from_args(args(out=str(tmp_path / "g"), param=["RCT_KP=2"]))
    assert plain.params == (("RCT_KP", 2.0, False),) and plain.faults == ()  # no fault: SYS_FAILURE_EN left alone


@pytest.mark.parametrize("change, match", [
    ({"param": ["RCT_NOPE=1"]}, r"--param 'RCT_NOPE=1': unknown parameter RCT_NOPE"),
    ({"param": ["RCT_KP=400"]}, r"--param 'RCT_KP=400': RCT_KP=400 outside \[0.01, 50\]"),
    ({"param": ["RCT_KP"]}, r"--param 'RCT_KP': expected NAME=VALUE"),
    ({"param": ["RCT_KP=fast"]}, r"RCT_KP value 'fast' is not a number"),
    ({"fault": ["gps:off"]}, r"--fault 'gps:off': expected AT_S:UNIT:TYPE"),
    ({"fault": ["5:wing:off"]}, r"unknown unit 'wing'"),
    ({"fault": ["5:motor:1:thrust:150"]}, r"thrust takes one PCT in \(0, 100\)"),
])
def test_that_a_bad_param_or_fault_is_refused_by_name(tmp_path, change, match):
    with pytest.raises(UserError, match=match):
        options.plan_from_args(args(out=str(tmp_path / "f"), **change))
    assert not (tmp_path / "f").exists()

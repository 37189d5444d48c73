"""The launchers' router decisions (``mavreact.bus.launch``), ``up``'s bus options, and the
fleet link's routing rule (``frame_target``), without a router."""
from __future__ import annotations

import argparse
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from mavreact.bus import launch
from mavreact.bus.fleet_link import frame_target
from mavreact.bus.launch import RouterHandle, is_loopback, need_router, parse_tcp_endpoint, router_reachable
from mavreact.commands import up
from mavreact.errors import UserError


def test_that_tcp_endpoints_parse_to_host_and_port():
    assert parse_tcp_endpoint("tcp/127.0.0.1:7447") == ("127.0.0.1", 7447)
    assert parse_tcp_endpoint("tcp/[::1]:7447") == ("::1", 7447)
    assert parse_tcp_endpoint("tcp/localhost:80#iface=lo") == ("localhost", 80)
    assert parse_tcp_endpoint("tls/127.0.0.1:7447") is None
    for bad in ("tcp/127.0.0.1", "tcp/127.0.0.1:0", "tcp/127.0.0.1:70000", "127.0.0.1:7447"):
        with pytest.raises(UserError):
            parse_tcp_endpoint(bad)


def test_that_only_loopback_hosts_count_as_this_machine():
    assert all(map(is_loopback, ("127.0.0.1", "127.1.2.3", "::1", "localhost")))
    assert not any(map(is_loopback, ("10.0.0.2", "0.0.0.0", "example.org")))


def test_that_reachability_is_a_listening_socket():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        assert not router_reachable(f"tcp/127.0.0.1:{port}")  # bound, not listening
        assert need_router(f"tcp/127.0.0.1:{port}")
        s.listen()
        assert router_reachable(f"tcp/127.0.0.1:{port}")
        assert not need_router(f"tcp/127.0.0.1:{port}")


def test_that_a_silent_remote_router_is_not_ours_to_start():
    # 192.0.2.0/24 is TEST-NET-1 (RFC 5737): nothing answers there
    with pytest.raises(UserError, match="not on this machine"):
        need_router("tcp/192.0.2.1:7447")
    assert not need_router("tls/192.0.2.1:7447")  # other protocols: assumed running


def test_that_a_found_router_handle_stops_nothing():
    handle = RouterHandle("tcp/127.0.0.1:7447")
    assert not handle.started and handle.alive()
    handle.stop()  # no process: nothing happens, idempotent
    handle.stop()


def _up_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    up.register(parser.add_subparsers())
    return parser.parse_args(["up", *argv])


def test_that_up_puts_controllers_on_the_bus_by_default(tmp_path):
    assert launch.bus_arguments(_up_args()) == ["--zenoh", "tcp/127.0.0.1:7447"]
    assert launch.bus_arguments(_up_args("--zenoh", "tcp/127.0.0.1:9000", "--fleet", "lab")) == [
        "--zenoh", "tcp/127.0.0.1:9000", "--fleet", "lab"]
    config = tmp_path / "client.json5"
    config.write_text("{}")
    assert launch.bus_arguments(_up_args("--zenoh-config", str(config))) == ["--zenoh-config", str(config)]
    assert up.router_endpoint(_up_args("--zenoh-config", str(config))) is None  # the user's router
    assert launch.bus_arguments(_up_args("--no-bus")) == []
    assert up.router_endpoint(_up_args("--no-bus")) is None
    controller = [argv for name, argv, _, _ in up.plan(_up_args("--vehicles", "2")) if name.startswith("controller")]
    assert all(argv[-2:] == ["--zenoh", "tcp/127.0.0.1:7447"] for argv in controller) and len(controller) == 2


def test_that_the_bus_profile_is_the_fleet_one_unless_asked_and_reaches_every_controller():
    assert "--bus-profile" not in launch.bus_arguments(_up_args("--vehicles", "30"))  # fleet, whatever the size
    assert launch.bus_arguments(_up_args("--bus-profile", "normal"))[-2:] == ["--bus-profile", "normal"]
    controllers = [argv for name, argv, _, _ in up.plan(_up_args("--vehicles", "3", "--bus-profile", "normal"))
                   if name.startswith("controller")]
    assert sum(argv.count("--bus-profile") for argv in controllers) == 3  # each vehicle of each block


def test_that_contradicting_bus_options_are_refused():
    for argv, text in ((("--no-bus", "--zenoh"), "--no-bus and --zenoh"),
                       (("--fleet", "a/b"), "--fleet"),
                       (("--zenoh", "7447"), "--zenoh"),
                       (("--zenoh-config", "/nonexistent.json5"), "no such file")):
        with pytest.raises(UserError, match=text):
            launch.bus_arguments(_up_args(*argv))


def test_that_frames_are_routed_by_their_target_system():
    mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    decoder = mavlink2.MAVLink(None)
    heartbeat = mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(mav)
    param = mavlink2.MAVLink_param_request_read_message(42, 1, b"RCT_KW", -1).pack(mav)
    command = mavlink2.MAVLink_command_long_message(7, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
    assert frame_target(decoder, heartbeat) == 0  # for everyone
    assert frame_target(decoder, param) == 42
    assert frame_target(decoder, command) == 7
    signer = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.sign_outgoing = True
    assert frame_target(decoder, mavlink2.MAVLink_command_long_message(
        9, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(signer)) == 9  # signed frames route too
    with pytest.raises(ValueError):
        frame_target(decoder, b"\xfd\x01garbage")


def _instances(argv: list[str]) -> list[int]:
    return [int(argv[k + 1]) for k, a in enumerate(argv) if a == "--instance"]


def test_that_a_fleet_gets_one_pinned_process_pair_per_cpu_each_serving_a_block_of_vehicles():
    import os
    cpus = len(os.sched_getaffinity(0))
    children = up.plan(_up_args("--vehicles", "5", "--no-bus", "--instance", "7"))
    sims = [(name, argv, cpu) for name, argv, _, cpu in children if name.startswith("sitl")]
    ctls = [(name, argv, cpu) for name, argv, _, cpu in children if name.startswith("controller")]
    assert len(sims) == len(ctls) == min(5, cpus)
    served = []
    for (sname, sargv, scpu), (cname, cargv, ccpu) in zip(sims, ctls):
        assert _instances(sargv) == _instances(cargv)  # a block's simulator and controller pair up
        assert scpu == ccpu and sname.split()[1] == cname.split()[1]
        served += _instances(sargv)
    assert served == list(range(7, 12))  # every vehicle exactly once, in order
    assert sorted(cpu for _, _, cpu in sims) == list(range(len(sims)))  # spread over the CPUs


def test_that_each_vehicle_of_a_fleet_gets_its_own_gps_offset_and_the_first_none():
    import argparse

    from sitl.cli import add_arguments, configs_from_args
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    children = up.plan(_up_args("--vehicles", "5", "--no-bus"))
    offsets = []
    for name, argv, _, _ in children:
        if name.startswith("sitl"):
            args = parser.parse_args(argv[argv.index("sitl") + 1:])
            offsets += [c.gps_offset_us for c in configs_from_args(args)]
    assert offsets == [0, 4000, 8000, 12000, 16000]  # one exchange period (250 Hz) apart, in fleet order


def test_that_vehicle_groups_are_contiguous_blocks_as_even_as_can_be():
    from mavreact.launcher import vehicle_groups
    assert vehicle_groups(8, "1", cpus=2) == [(0, [0, 1, 2, 3]), (1, [4, 5, 6, 7])]
    assert vehicle_groups(5, "1", cpus=2) == [(0, [0, 1, 2]), (1, [3, 4])]
    assert vehicle_groups(3, "max", cpus=4) == [(0, [0]), (1, [1]), (2, [2])]
    assert vehicle_groups(1, "1", cpus=2) == [(0, [0])]
    assert vehicle_groups(1, "max", cpus=2) == [(None, [0])]  # free to busy-poll across two CPUs


def test_that_a_lone_vehicle_at_max_speed_is_left_unpinned_to_busy_poll_across_cpus():
    from mavreact.launcher import vehicle_cpu
    children = up.plan(_up_args("--vehicles", "1", "--speed", "max", "--no-bus"))
    assert [c for _, _, _, c in children] == [None, None]
    assert vehicle_cpu(0, 1, "1") == 0  # real time: the pair shares a CPU (no cross-core wake-ups)
    assert vehicle_cpu(1, 2, "max") == 1  # two vehicles at max speed must not spin against each other

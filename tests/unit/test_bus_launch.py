"""The launchers' router decisions (``mavreact.bus.launch``), ``up``'s bus options, and the
fleet link's routing rule (``frame_target``), without a router."""
from __future__ import annotations

import argparse
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink2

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
    assert up.bus_arguments(_up_args()) == ["--zenoh", "tcp/127.0.0.1:7447"]
    assert up.bus_arguments(_up_args("--zenoh", "tcp/127.0.0.1:9000", "--fleet", "lab")) == [
        "--zenoh", "tcp/127.0.0.1:9000", "--fleet", "lab"]
    config = tmp_path / "client.json5"
    config.write_text("{}")
    assert up.bus_arguments(_up_args("--zenoh-config", str(config))) == ["--zenoh-config", str(config)]
    assert up.router_endpoint(_up_args("--zenoh-config", str(config))) is None  # the user's router
    assert up.bus_arguments(_up_args("--no-bus")) == []
    assert up.router_endpoint(_up_args("--no-bus")) is None
    controller = [argv for name, argv, _, _ in up.plan(_up_args("--vehicles", "2")) if name.startswith("controller")]
    assert all(argv[-2:] == ["--zenoh", "tcp/127.0.0.1:7447"] for argv in controller) and len(controller) == 2


def test_that_contradicting_bus_options_are_refused():
    for argv, text in ((("--no-bus", "--zenoh"), "--no-bus and --zenoh"),
                       (("--fleet", "a/b"), "--fleet"),
                       (("--zenoh", "7447"), "--zenoh"),
                       (("--zenoh-config", "/nonexistent.json5"), "no such file")):
        with pytest.raises(UserError, match=text):
            up.bus_arguments(_up_args(*argv))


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


def test_that_each_vehicles_simulator_and_controller_share_a_cpu_and_vehicles_spread():
    children = up.plan(_up_args("--vehicles", "3", "--no-bus"))
    cpu = {name: c for name, _, _, c in children}
    for i in range(3):
        assert cpu[f"sitl {i}"] == cpu[f"controller {i}"] == i


def test_that_a_lone_vehicle_at_max_speed_is_left_unpinned_to_busy_poll_across_cpus():
    from mavreact.vehicle.launcher import vehicle_cpu
    children = up.plan(_up_args("--vehicles", "1", "--speed", "max", "--no-bus"))
    assert [c for _, _, _, c in children] == [None, None]
    assert vehicle_cpu(0, 1, "1") == 0  # real time: the pair shares a CPU (no cross-core wake-ups)
    assert vehicle_cpu(1, 2, "max") == 1  # two vehicles at max speed must not spin against each other

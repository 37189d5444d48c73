"""Every command that starts vehicles takes the same instance and port options (issue 24, item 9),
so it can run beside another vehicle on the machine without sending to its ports: ``up``, ``fly``
and ``bench flood`` take ``--instance``, ``up`` and ``fly`` take ``--gcs-port`` (where the vehicles
send GCS telemetry), and ``up --truth-dir`` writes each simulator's truth CSV; ``fly --instance
--gcs-port`` flies beside another vehicle's ports without sending to them."""
from __future__ import annotations

import os
import signal
import socket
import time

import pytest
from conftest import allocate_instance, free_udp_port
from pymavlink import mavutil
from test_up import _wait_log

from mavreact.cli import build_parser
from sitl.truth_log import TRUTH_HEADER

pytestmark = pytest.mark.integration


def _options(*command: str) -> set[str]:
    parser = build_parser()
    for word in command:
        sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
        parser = sub.choices[word]
    return {o for a in parser._actions for o in a.option_strings}


def test_that_every_command_starting_vehicles_takes_instance_and_gcs_port():
    for command in (("up",), ("fly",), ("bench", "flood")):
        assert "--instance" in _options(*command), command
    for command in (("up",), ("fly",)):
        assert "--gcs-port" in _options(*command), command
    assert "--truth-dir" in _options("up")


def test_that_up_sends_to_its_gcs_port_and_writes_the_truth_csv(processes, tmp_path):
    i = allocate_instance(1)
    port = free_udp_port()
    listen = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}")
    up = processes.mavreact("up", "--speed", "max", "--instance", str(i), "--gcs-port", str(port), "--no-bus",
                            "--estimator", "truth", "--sensors", "ideal", "--log-dir", str(tmp_path / "logs"),
                            "--truth-dir", str(tmp_path / "truth"))
    try:
        _wait_log(processes, up, r"Ctrl-C stops everything", 60)
        hb = listen.recv_match(type="HEARTBEAT", blocking=True, timeout=30)
        assert hb is not None and hb.get_srcSystem() == 1 + i % 255  # the vehicle's, on the port given
        time.sleep(1.0)
    finally:
        listen.close()
    os.killpg(up.pid, signal.SIGTERM)
    up.wait(30)
    rows = (tmp_path / "truth" / f"truth-{i}.csv").read_text().splitlines()
    assert rows[0] == TRUTH_HEADER and len(rows) > 10


def _udp_listener(port: int):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
    except OSError:
        s.close()
        return None
    s.setblocking(False)
    return s


def _datagrams(s) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(s.recv(65536))
        except BlockingIOError:
            return out


def _sysids(datagrams: list[bytes]) -> set[int]:
    from pymavlink.dialects.v20 import common as mavlink
    parser, seen = mavlink.MAVLink(None), set()
    parser.robust_parsing = True
    for d in datagrams:
        for m in parser.parse_buffer(d) or ():
            if m.get_type() != "BAD_DATA":
                seen.add(m.get_srcSystem())
    return seen


@pytest.mark.slow
def test_that_fly_beside_another_vehicle_sends_only_to_its_own_ports(tmp_path):
    """``fly --instance I+1 --gcs-port P`` beside the ports of the vehicle of instance I (its sim
    TCP port, its GCS and API UDP ports held by listeners standing for it) and beside a ground
    station on the default 14550 (when this machine has it free): the flight completes, its
    telemetry reaches P, and not one datagram or connection goes to the other vehicle or to 14550."""
    from test_fly import finish, fly

    from mavreact.contract import api_port, gcs_port, sim_port
    i = allocate_instance(2)
    other_tcp = socket.socket()
    other_tcp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    other_tcp.bind(("127.0.0.1", sim_port(i)))
    other_tcp.listen(4)
    other_tcp.setblocking(False)
    other_udp = [_udp_listener(gcs_port(i)), _udp_listener(api_port(i))]
    assert None not in other_udp, "the other vehicle's ports are reserved for this test"
    qgc = _udp_listener(14550)  # None: something else holds it on this machine, nothing to check there
    port = free_udp_port()
    ours = _udp_listener(port)
    try:
        p = fly(tmp_path / "flight", i + 1, "paper_case1.waypoints", "--speed", "max", "--gcs-port", str(port), "--no-figures")
        stdout, stderr = finish(p, 120)
        assert p.returncode == 0, f"{stdout}\n{stderr}"
        assert "mission complete" in stdout and "2/2 items reached" in stdout, stdout
        sysid = 1 + (i + 1) % 255
        assert sysid in _sysids(_datagrams(ours)), "no telemetry of the flown vehicle on --gcs-port"
        for s in other_udp:
            got = _datagrams(s)
            assert not got, f"{len(got)} datagrams sent to the other vehicle's port {s.getsockname()[1]}"
        try:
            conn, _ = other_tcp.accept()
            conn.close()
            raise AssertionError("a simulator connection went to the other vehicle's sim port")
        except BlockingIOError:
            pass
        if qgc is not None:
            assert sysid not in _sysids(_datagrams(qgc)), "the flown vehicle sent to 14550"
    finally:
        for s in (other_tcp, ours, qgc, *other_udp):
            if s is not None:
                s.close()

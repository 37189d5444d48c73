"""Every command that starts vehicles takes the same instance and port options (issue 24, item 9),
so it can run beside another vehicle on the machine without sending to its ports: ``up``, ``fly``
and ``bench flood`` take ``--instance``, ``up`` and ``fly`` take ``--gcs-port`` (where the vehicles
send GCS telemetry), and ``up --truth-dir`` writes each simulator's truth CSV."""
from __future__ import annotations

import os
import signal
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

"""A simulator that cannot keep its --speed says so: in its log and as a STATUSTEXT that the
controller passes on to the ground station (``sitl.pacing.Pacer.keeping_up``)."""
from __future__ import annotations

import re
import time

import pytest
from vehicle_helpers import Client, start_pair

pytestmark = pytest.mark.integration


def test_that_a_simulator_behind_its_speed_tells_the_ground_station_and_its_log(processes, instance):
    # no machine flies a vehicle at a thousand times real time: behind from the first window
    sim, _ = start_pair(processes, instance, sitl_args=("--speed", "1000"))
    c = Client(instance)
    c.connect()
    text = None
    deadline = time.monotonic() + 30.0
    while text is None and time.monotonic() < deadline:
        m = c.pump(0.1)
        if m is not None and m.get_type() == "STATUSTEXT" and m.text.startswith("sim at"):
            text = m
    c.close()
    assert text is not None, "no STATUSTEXT about the simulator's speed"
    achieved = float(re.fullmatch(r"sim at ([0-9.]+)x real time, asked 1000x", text.text).group(1))
    assert 0.0 < achieved < 900.0
    assert text.severity == 5  # MAV_SEVERITY_NOTICE: the vehicle is not at fault
    log = processes.log(sim)
    assert re.search(r"sitl \d+: sim at [0-9.]+x real time, asked 1000x \(this machine cannot keep up", log), log

"""Several vehicles in one controller process: their telemetry timers take turns over the
timer period, so one wake-up never carries every vehicle's burst."""
from __future__ import annotations

import pytest

from mavreact.vehicle.group import VehicleGroup
from mavreact.vehicle.vehicle import TIMER_PERIOD_S, Vehicle


def test_that_a_groups_vehicles_start_their_timers_staggered_over_the_timer_period():
    now = [100.0]
    vehicles = [Vehicle(200 + k, ("127.0.0.1", 9), [], clock=lambda: now[0]) for k in range(4)]
    group = VehicleGroup(vehicles)
    try:
        waits = [v.select_lists(1.0)[2] for v in vehicles]  # how long each may sleep before its timers
        assert waits == pytest.approx([k * TIMER_PERIOD_S / 4 for k in range(4)])
        assert min(waits) == 0.0  # the first one's timers are due now
    finally:
        group.close()


def test_that_a_stopped_vehicle_leaves_the_group_and_the_others_run_on():
    now = [100.0]
    vehicles = [Vehicle(210 + k, ("127.0.0.1", 9), [], clock=lambda: now[0]) for k in range(2)]
    group = VehicleGroup(vehicles)
    try:
        vehicles[0].stop()
        group.run_once(0.0)
        assert group.running == [vehicles[1]]
        group.stop()
        group.run_once(0.0)
        assert group.running == []
    finally:
        group.close()

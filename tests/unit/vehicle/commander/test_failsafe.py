"""The data-link failsafe against PX4's COM_DL_LOSS_T rule, on the real Autopilot (a vehicle
taken over in flight at 5 m, so it is armed and in the air)."""
from __future__ import annotations

import pytest

from mavreact.estimation.state import VehicleState
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.failsafe.datalink import DatalinkFailsafe, LinkEvent, link_event
from mavreact.vehicle.commander.state_machine import Autopilot
from mavreact.vehicle.services.params import ParamTable


@pytest.mark.parametrize("was_lost, last, now, timeout, event", [
    (False, None, 100.0, 10.0, LinkEvent.NONE),  # never heard a GCS: nothing to lose
    (False, 0.0, 10.0, 10.0, LinkEvent.NONE),  # exactly the timeout: not yet
    (False, 0.0, 10.01, 10.0, LinkEvent.LOST),
    (True, 0.0, 50.0, 10.0, LinkEvent.NONE),  # reported once
    (True, 49.0, 50.0, 10.0, LinkEvent.REGAINED),
    (False, 0.0, 50.0, 0.0, LinkEvent.NONE),  # 0 disables
    (True, 0.0, 50.0, 0.0, LinkEvent.REGAINED),  # disabling ends a loss
])
def test_that_link_events_follow_the_timeout(was_lost, last, now, timeout, event):
    assert link_event(was_lost, last, now, timeout) is event


def rig(mode: FlightMode):
    params = ParamTable()
    texts = []
    ap = Autopilot(params, lambda text, sev=6: texts.append((sev, text)))
    ap.step(VehicleState(0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0, 0, 0))
    ap.mode = mode
    texts.clear()  # "took over a vehicle in flight"
    return ap, params, texts, DatalinkFailsafe(ap, params, lambda text, sev=6: texts.append((sev, text)))


@pytest.mark.parametrize("mode, returns", [(FlightMode.MISSION, True), (FlightMode.OFFBOARD, True),
                                           (FlightMode.HOLD, False), (FlightMode.LAND, False)])
def test_that_only_mission_and_offboard_flights_return(mode, returns):
    ap, params, texts, fs = rig(mode)
    assert ap.armed and ap.in_air
    fs.heartbeat(0.0)
    fs.tick(params["COM_DL_LOSS_T"] - 0.1)
    assert ap.mode is mode and not texts
    fs.tick(params["COM_DL_LOSS_T"] + 0.1)
    assert (ap.mode is FlightMode.RETURN) is returns
    assert any(sev == 2 and "data link lost" in t for sev, t in texts)
    assert fs.triggers == int(returns)
    fs.tick(60.0)
    assert fs.triggers == int(returns)  # once per loss
    fs.heartbeat(61.0)
    fs.tick(61.0)
    assert texts[-1][1] == "data link regained"
    assert (ap.mode is FlightMode.RETURN) is returns  # no switching back


def test_that_a_bench_setpoint_flight_is_left_alone():
    ap, params, texts, fs = rig(FlightMode.HOLD)
    ap.fly_setpoint((5.0, 5.0, -10.0))
    fs.heartbeat(0.0)
    fs.tick(1000.0)
    assert ap.mode is FlightMode.OFFBOARD and fs.triggers == 0

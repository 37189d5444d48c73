"""PX4's attitude failure detector and commander's answer: roll or pitch beyond FD_FAIL_R /
FD_FAIL_P (60°) for FD_FAIL_R_TTRI / FD_FAIL_P_TTRI (0.3 s) is an attitude failure, said as a
critical STATUSTEXT; it disarms in the first COM_SPOOLUP_TIME + 3 s after arming, terminates
the flight when CBRK_FLIGHTTERM is not 121212, and (PX4's default) only warns otherwise."""
from __future__ import annotations

import math

import pytest
from _autopilot_rig import Rig

from mavreact.vehicle.commander.failure_detector import FailureDetector
from mavreact.vehicle.services.params import ParamTable
from sitl.quaternion import from_euler


def _run(detector, roll_deg, seconds, t0=0.0, rate_hz=250):
    q = from_euler(math.radians(roll_deg), 0.0, 0.0)
    hits = [detector.step(t0 + k / rate_hz, q) for k in range(int(seconds * rate_hz))]
    return hits.index(True) / rate_hz if True in hits else None


def test_that_a_tilt_beyond_the_limit_triggers_only_after_the_trigger_time():
    texts = []
    fd = FailureDetector(ParamTable(), lambda text, sev=6: texts.append((sev, text)))
    assert _run(fd, 59.0, 2.0) is None  # within the limit
    assert _run(fd, 75.0, 0.25, t0=2.0) is None  # beyond it, but not for 0.3 s
    assert _run(fd, 20.0, 0.1, t0=2.25) is None  # back inside: the time starts again
    assert _run(fd, 75.0, 1.0, t0=2.35) == pytest.approx(0.3, abs=0.01)
    assert fd.failed and texts == []  # the detector flags; the commander says it (``action``)


@pytest.mark.parametrize("armed_for_s, cbrk, action", [(2.0, 121212, "disarm"), (10.0, 121212, "warn"),
                                                       (10.0, 0, "terminate")])
def test_that_the_action_is_px4s(armed_for_s, cbrk, action):
    params = ParamTable()
    params.set("CBRK_FLIGHTTERM", cbrk)
    texts = []
    fd = FailureDetector(params, lambda text, sev=6: texts.append((sev, text)))
    _run(fd, -80.0, 1.0)
    assert fd.action(armed_for_s) == action
    assert texts[0][0] == 2 and texts[0][1].startswith("Attitude failure detected: roll -80 deg")


def test_that_an_inverted_vehicle_is_detected_in_flight_and_warned_by_default():
    rig = Rig()
    rig.run(0.1)
    rig.ap.arm(False, sim_alive=True)
    rig.ap.takeoff(10.0)
    assert rig.run(30.0, until=lambda r: r.ap.mode.name == "HOLD")
    rig.run(4.0)  # past COM_SPOOLUP_TIME + 3 s
    x = list(rig.x)
    x[3:7] = from_euler(math.radians(150.0), 0.0, 0.0)  # turned over
    rig.x = tuple(x)
    rig.run(0.5)
    said = [t for t in rig.texts if t.startswith("Attitude failure detected")]
    assert len(said) == 1 and "warning only" in said[0] and rig.ap.armed


def test_that_the_commander_samples_the_attitude_at_px4s_commander_rate():
    """PX4 calls FailureDetector::update once per 10 ms pass of Commander::run (COMMANDER_MONITORING_INTERVAL):
    on 250 Hz control steps that is 100 samples a second, 8 and 12 ms apart, in phase with sim time."""
    rig = Rig()
    rig.run(0.1)
    rig.ap.arm(False, sim_alive=True)
    rig.ap.takeoff(10.0)
    sampled = []
    detector = rig.ap.failure_detector
    step = detector.step
    detector.step = lambda t, q: sampled.append(t) or step(t, q)
    rig.run(2.0)
    gaps = {round((b - a) * 1000) for a, b in zip(sampled, sampled[1:])}
    assert len(sampled) in (200, 201) and gaps == {8, 12}, (len(sampled), gaps)

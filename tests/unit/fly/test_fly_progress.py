"""``mavreact.fly.progress``: complete / running / failed decided from real pymavlink messages
(packed by a MAVLink encoder of the vehicle's sysid and parsed back, as a ground link sees them)."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.fly.progress import FleetProgress, Limits, MissionProgress, Reason, State, hold_time_s
from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT, NAV_LAND, NAV_TAKEOFF, NAV_WAYPOINT, MissionItem

SYSID = 7
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
DISARMED = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


class Vehicle:
    """Builds the messages a vehicle of ``sysid`` sends, as received (packed, then parsed)."""

    def __init__(self, sysid: int = SYSID) -> None:
        self.enc = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.dec = mavlink.MAVLink(None)

    def _wire(self, msg):
        return self.dec.decode(bytearray(msg.pack(self.enc)))

    def heartbeat(self, armed: bool, gcs: bool = False):
        if gcs:
            return self._wire(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                                0, 0, 0, 3))
        return self._wire(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                                            ARMED if armed else DISARMED, 0, 4, 3))

    def position(self, t_s: float, n: float, e: float, d: float):
        return self._wire(mavlink.MAVLink_local_position_ned_message(int(t_s * 1000), n, e, d, 0, 0, 0))

    def current(self, seq: int, total: int, state: int):
        return self._wire(mavlink.MAVLink_mission_current_message(seq, total, state, 1))

    def reached(self, seq: int):
        return self._wire(mavlink.MAVLink_mission_item_reached_message(seq))

    def landed(self, state: int):
        return self._wire(mavlink.MAVLink_extended_sys_state_message(0, state))

    def statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_WARNING):
        return self._wire(mavlink.MAVLink_statustext_message(severity, text.encode()))


def wp(seq: int, hold_s: float = 0.0, command: int = NAV_WAYPOINT) -> MissionItem:
    return MissionItem(seq, FRAME_GLOBAL_RELATIVE_ALT, command, param1=hold_s, x=473977420 + seq * 100,
                       y=85455940, z=10.0)


MISSION = [wp(0, command=NAV_TAKEOFF), wp(1), wp(2, command=NAV_LAND)]


@pytest.fixture
def v():
    return Vehicle()


def started(v, items=MISSION, limits=Limits(), t_s=1.0, wall_s=0.0) -> MissionProgress:
    """A monitor that has heard an armed vehicle on the ground and was told the mission started."""
    p = MissionProgress(SYSID, len(items), items, limits)
    p.feed(v.heartbeat(True), wall_s)
    p.feed(v.position(t_s, 0, 0, 0), wall_s)
    p.feed(v.landed(mavlink.MAV_LANDED_STATE_ON_GROUND), wall_s)
    p.mark_started(wall_s)
    return p


def test_that_nothing_is_decided_before_the_mission_starts(v):
    p = MissionProgress(SYSID, 3, MISSION)
    p.feed(v.heartbeat(False), 0.0)
    p.feed(v.landed(mavlink.MAV_LANDED_STATE_ON_GROUND), 0.0)
    assert p.verdict(1000.0).state is State.RUNNING  # disarmed on the ground is where every flight begins


def test_that_the_last_item_reached_with_the_mission_complete_is_complete(v):
    p = started(v, [wp(0, command=NAV_TAKEOFF), wp(1, hold_s=10)])
    p.feed(v.reached(0), 1.0)
    p.feed(v.current(1, 2, mavlink.MISSION_STATE_ACTIVE), 1.0)
    assert p.verdict(1.0).state is State.RUNNING
    p.feed(v.reached(1), 2.0)
    p.feed(v.current(1, 2, mavlink.MISSION_STATE_ACTIVE), 2.0)
    assert p.verdict(2.0).state is State.RUNNING  # reached, but the vehicle has not said complete
    p.feed(v.current(1, 2, mavlink.MISSION_STATE_COMPLETE), 2.1)
    verdict = p.verdict(2.1)
    assert (verdict.state, verdict.reason) == (State.COMPLETE, Reason.LAST_ITEM_HELD)
    assert p.items_reached == 2 and p.reached == [0, 1]


def test_that_a_vehicle_without_mission_state_completes_on_the_last_item(v):
    p = started(v, [wp(0)])
    p.feed(v.current(0, 1, mavlink.MISSION_STATE_UNKNOWN), 1.0)  # MAVLink 2 extension left at 0
    p.feed(v.reached(0), 1.0)
    assert p.verdict(1.0).state is State.COMPLETE


def test_that_landed_and_disarmed_on_the_land_item_is_complete(v):
    p = started(v)
    p.feed(v.landed(mavlink.MAV_LANDED_STATE_IN_AIR), 1.0)
    for seq in (0, 1):
        p.feed(v.reached(seq), 1.0)
    p.feed(v.current(2, 3, mavlink.MISSION_STATE_ACTIVE), 1.0)
    p.feed(v.landed(mavlink.MAV_LANDED_STATE_ON_GROUND), 2.0)
    p.feed(v.heartbeat(False), 2.0)
    verdict = p.verdict(2.0)
    assert (verdict.state, verdict.reason) == (State.COMPLETE, Reason.LANDED)


def test_that_a_last_item_reached_while_falling_disarmed_under_a_parachute_waits_for_the_landing(v):
    p = started(v, [wp(0, command=NAV_TAKEOFF), MissionItem(1, 2, 208, param1=2)])  # DO_PARACHUTE release
    p.feed(v.landed(mavlink.MAV_LANDED_STATE_IN_AIR), 1.0)
    p.feed(v.reached(0), 1.0)
    p.feed(v.heartbeat(False), 2.0)  # the release terminated the flight: disarmed in the air
    p.feed(v.reached(1), 2.0)
    p.feed(v.current(1, 2, mavlink.MISSION_STATE_COMPLETE), 2.0)
    assert p.verdict(2.0).state is State.RUNNING  # not "held": it is coming down
    p.feed(v.landed(mavlink.MAV_LANDED_STATE_ON_GROUND), 9.0)
    verdict = p.verdict(9.0)
    assert (verdict.state, verdict.reason) == (State.COMPLETE, Reason.LANDED)


def test_that_a_disarm_in_the_middle_of_the_mission_fails_after_the_grace_time(v):
    p = started(v, limits=Limits(disarm_grace_s=2.0))
    p.feed(v.reached(0), 1.0)
    p.feed(v.current(1, 3, mavlink.MISSION_STATE_ACTIVE), 1.0)
    p.feed(v.statustext("disarmed: failsafe"), 3.0)
    p.feed(v.heartbeat(False), 3.0)
    assert p.verdict(3.0).state is State.RUNNING
    assert p.verdict(4.9).state is State.RUNNING
    p.feed(v.heartbeat(False), 5.0)
    verdict = p.verdict(5.0)
    assert (verdict.state, verdict.reason) == (State.FAILED, Reason.LANDED_EARLY)
    assert "item 2 of 3" in verdict.text and "disarmed: failsafe" in verdict.text


def test_that_a_complete_report_trailing_the_disarm_still_completes(v):
    p = started(v, limits=Limits(disarm_grace_s=2.0))
    p.feed(v.current(1, 3, mavlink.MISSION_STATE_ACTIVE), 1.0)
    p.feed(v.heartbeat(False), 2.0)
    assert p.verdict(2.0).state is State.RUNNING
    p.feed(v.current(2, 3, mavlink.MISSION_STATE_COMPLETE), 3.0)
    assert p.verdict(3.0).state is State.COMPLETE


def test_that_no_new_item_and_no_movement_for_the_sim_limit_is_no_progress(v):
    p = started(v, limits=Limits(stall_sim_s=30.0, stall_wall_s=1e6, link_lost_s=1e6))
    for k in range(30):  # hovering in place, 1 sim second per wall second
        p.feed(v.position(1.0 + k, 0.0, 0.1 * (k % 2), -5.0 if k else 0.0), float(k))
        # the first step (0 -> 5 m up) is movement: the clock starts again at t = 2 s
    p.feed(v.position(31.5, 0.0, 0.0, -5.0), 30.5)
    assert p.verdict(30.5).state is State.RUNNING  # 29.5 s since the climb
    p.feed(v.position(32.0, 0.0, 0.0, -5.0), 31.0)
    verdict = p.verdict(31.0)
    assert (verdict.state, verdict.reason) == (State.FAILED, Reason.NO_PROGRESS)
    assert "30 s of sim time" in verdict.text and "before item 1 of 3" in verdict.text


def test_that_movement_and_new_items_count_as_progress(v):
    p = started(v, limits=Limits(stall_sim_s=30.0, stall_wall_s=1e6, link_lost_s=1e6))
    for k in range(100):  # 1 m every 10 s: slow, but moving
        p.feed(v.position(1.0 + k, k / 10.0, 0.0, -5.0), float(k))
        assert p.verdict(float(k)).state is State.RUNNING
    q = started(v, limits=Limits(stall_sim_s=30.0, stall_wall_s=1e6, link_lost_s=1e6))
    q.feed(v.current(0, 100, mavlink.MISSION_STATE_ACTIVE), 0.0)
    for k in range(100):  # not moving, but a new current item every 20 s (a DO_ item, say)
        q.feed(v.position(1.0 + k, 0.0, 0.0, 0.0), float(k))
        if k % 20 == 19:
            q.feed(v.current(k // 20 + 1, 100, mavlink.MISSION_STATE_ACTIVE), float(k))
        assert q.verdict(float(k)).state is State.RUNNING


def test_that_a_hold_extends_the_stall_limit_by_its_time(v):
    items = [wp(0, hold_s=45.0), wp(1)]
    assert hold_time_s(items[0]) == 45.0 and hold_time_s(items[1]) == 0.0
    p = started(v, items, limits=Limits(stall_sim_s=30.0, stall_wall_s=1e6, link_lost_s=1e6))
    p.feed(v.current(0, 2, mavlink.MISSION_STATE_ACTIVE), 0.0)
    p.feed(v.position(1.0 + 74.0, 0.0, 0.0, 0.0), 74.0)
    assert p.verdict(74.0).state is State.RUNNING  # 74 s < 30 + 45
    p.feed(v.position(1.0 + 75.5, 0.0, 0.0, 0.0), 75.5)
    assert p.verdict(75.5).reason is Reason.NO_PROGRESS


def test_that_a_frozen_sim_clock_is_caught_by_the_wall_limit(v):
    p = started(v, limits=Limits(stall_sim_s=30.0, stall_wall_s=60.0, link_lost_s=1e6))
    for k in range(61):
        p.feed(v.position(1.0, 0.0, 0.0, 0.0), float(k))  # telemetry keeps coming, sim time does not move
    verdict = p.verdict(60.0)
    assert verdict.reason is Reason.NO_PROGRESS and "60 s of wall time" in verdict.text


def test_that_silence_is_a_lost_link_and_other_systems_do_not_count(v):
    p = started(v, limits=Limits(link_lost_s=10.0))
    other = Vehicle(sysid=SYSID + 1)
    for k in range(12):
        p.feed(other.position(2.0 + k, k, 0, 0), float(k))
        p.feed(v.heartbeat(True, gcs=True), float(k))  # a ground station with our sysid is not the vehicle
    assert p.verdict(9.9).state is State.RUNNING
    verdict = p.verdict(10.0)
    assert (verdict.state, verdict.reason) == (State.FAILED, Reason.LINK_LOST)
    assert p.pos_ned_m == (0.0, 0.0, 0.0)  # the other vehicle's positions were ignored


def test_that_a_verdict_once_reached_stays(v):
    p = started(v, [wp(0)])
    p.feed(v.reached(0), 1.0)
    assert p.verdict(1.0).state is State.COMPLETE
    p.feed(v.heartbeat(False), 500.0)
    assert p.verdict(500.0).state is State.COMPLETE  # no "link lost" or "landed early" afterwards


def test_that_a_fleet_completes_when_every_vehicle_has_and_fails_when_one_does():
    a, b = Vehicle(1), Vehicle(2)
    fleet = FleetProgress([MissionProgress(1, 1, [wp(0)]), MissionProgress(2, 1, [wp(0)])])
    for veh in (a, b):
        fleet.feed(veh.heartbeat(True), 0.0)
        fleet.feed(veh.position(1.0, 0, 0, 0), 0.0)
    fleet.mark_started(0.0)
    fleet.feed(a.reached(0), 1.0)
    assert fleet.verdict(1.0).state is State.RUNNING
    fleet.feed(b.reached(0), 2.0)
    assert fleet.verdict(2.0).state is State.COMPLETE

    broken = FleetProgress([MissionProgress(1, 1, [wp(0)], Limits(link_lost_s=5.0)), MissionProgress(2, 1, [wp(0)])])
    broken.mark_started(0.0)
    for k in range(7):
        broken.feed(b.position(1.0 + k * 0.1, k, 0, 0), float(k))
    verdict = broken.verdict(6.0)
    assert verdict.reason is Reason.LINK_LOST and "vehicle 1" in verdict.text


@pytest.mark.parametrize("field", ["stall_sim_s", "stall_wall_s", "move_m", "link_lost_s", "disarm_grace_s"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_that_limits_must_be_positive_numbers(field, value):
    with pytest.raises(ValueError, match=field):
        Limits(**{field: value})


def test_that_a_mission_needs_items():
    with pytest.raises(ValueError):
        MissionProgress(1, 0)


def test_that_a_long_warning_is_kept_whole_not_its_last_chunk(v):
    """The vehicle cuts a text over 50 characters into chunks (MAVLink 2's long STATUSTEXT):
    fly's failure reason is the whole text."""
    from mavreact.protocol.statustext import statustext_chunks
    p = started(v)
    text = "Failsafe: no global position (GPS lost): holding altitude, landing in 5 s"
    for chunk, text_id, seq in statustext_chunks(text, 7):
        p.feed(v._wire(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_CRITICAL, chunk, text_id, seq)), 2.0)
    assert p.last_warning == text


def test_that_the_simulators_crash_text_fails_the_flight_as_a_crash_at_once(v):
    p = started(v)
    p.feed(v.position(5.0, 1.0, 2.0, -8.0), 1.0)
    p.feed(v.statustext("failure: motor 2 off"), 1.1)
    assert p.verdict(1.1).state is State.RUNNING  # a failed motor is not yet a crash
    p.feed(v.statustext("crash: hit ground 11.2 m/s, tilt 95 deg", mavlink.MAV_SEVERITY_CRITICAL), 1.2)
    verdict = p.verdict(1.2)
    assert (verdict.state, verdict.reason) == (State.FAILED, Reason.CRASHED)
    assert verdict.text.startswith("vehicle 7 crashed (crash: hit ground 11.2 m/s, tilt 95 deg)")


def test_that_fly_names_a_crash_from_the_simulators_truth_csv(tmp_path):
    from mavreact.fly.orchestrator import first_crash_row
    from mavreact.fly.summary import FlightResult, Outcome, summary_lines
    from sitl.truth_log import TruthLog

    log = TruthLog(tmp_path / "truth.csv")
    x = (1.5, -2.0, -3.0, 1.0) + (0.0,) * 13
    log.write(0.0, x, (0.0,) * 4)
    log.write(0.01, (1.5, -2.0, 0.0) + x[3:], (0.0,) * 4, crashed=True)
    log.close()
    assert first_crash_row(tmp_path / "truth.csv") == {"t": 0.01, "px": 1.5, "py": -2.0}
    assert first_crash_row(tmp_path / "missing.csv") is None
    result = FlightResult(Outcome.CRASHED, "vehicle 1 crashed at t=0.0 s", tmp_path)
    assert result.exit_code == 3 and summary_lines(result)[0].startswith("crashed: vehicle 1 crashed")

"""The executor flown in closed loop in-process: Simulator (ideal actuators, as the paper) +
the reactive law (34) + the executor. Waypoints are reached within their acceptance radius in
order; the case 2 loiter circle's steady tracking error is measured against the paper's 0.2 m."""
from __future__ import annotations

import math
import random

import pytest

from mavreact.control.gains import Gains
from mavreact.control.law import control_from_state
from mavreact.mission import geo
from mavreact.mission.executor import Event, MissionExecutor
from mavreact.mission.items import (
    DO_CHANGE_SPEED,
    DO_JUMP,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_LOCAL_NED,
    FRAME_MISSION,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_TURNS,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from mavreact.mission.stages import Circle, Limits
from sitl.geodesy import Home
from sitl.simulator import Simulator

HOME = Home(47.397742, 8.545594, 488.0)
MASS_KG = 4.34
CONTROL_HZ = 100
PHYSICS_HZ = 200


def local(seq, cmd, x=0.0, y=0.0, z=0.0, **kw):
    return MissionItem(seq, FRAME_LOCAL_NED, cmd, x=x, y=y, z=z, **kw)


def do(seq, cmd, **kw):
    return MissionItem(seq, FRAME_MISSION, cmd, **kw)


class Flight:
    """A log of one closed-loop flight: progress events with the true position at each."""

    def __init__(self, items, home=None, limits=None, t_max_s=400.0, noise_psd=0.0, seed=1, on_step=None):
        self.sim = Simulator(actuators="ideal", physics_rate_hz=PHYSICS_HZ)
        self.ex = MissionExecutor(items, home, limits)
        self.events = []  # (t, Progress, true position)
        self.max_ref_speed_after = {}
        gains, rng = Gains(), random.Random(seed)
        sd = math.sqrt(noise_psd * CONTROL_HZ)  # band-limited white noise: variance = PSD / Ts
        n = PHYSICS_HZ // CONTROL_HZ
        while self.sim.t_s < t_max_s:
            x = self.sim.x
            xm = [v + rng.gauss(0.0, sd) for v in x] if sd else x
            ref = self.ex.reference(self.sim.t_s, xm[0:3], xm[7:10])
            for ev in self.ex.drain_events():
                self.events.append((self.sim.t_s, ev, tuple(x[0:3])))
            if ref is None:
                break
            if on_step is not None:
                on_step(self, x, ref)
            self.sim.step(control_from_state(xm, ref, gains, MASS_KG), n)

    def seqs(self, kind):
        return [ev.seq for _, ev, _ in self.events if ev.event is kind]

    def reached_at(self):
        return [(ev.seq, pos) for _, ev, pos in self.events if ev.event is Event.REACHED]


def test_that_the_paper_case_1_mission_reaches_every_item_in_order_and_lands():
    items = [local(0, NAV_TAKEOFF, z=-10.0), local(1, NAV_WAYPOINT, 5.0, 5.0, -10.0, param2=0.5, param1=2.0),
             local(2, NAV_LAND, 5.0, 5.0, 0.0)]
    f = Flight(items)
    assert f.seqs(Event.CURRENT) == [0, 1, 2]
    assert f.seqs(Event.REACHED) == [0, 1, 2]
    assert f.seqs(Event.COMPLETE) == [2]
    reached = dict(f.reached_at())
    assert reached[0][2] == pytest.approx(-10.0, abs=Limits().acceptance_radius_m)
    assert math.dist(reached[1], (5.0, 5.0, -10.0)) <= 0.5
    assert f.sim.x[2] == pytest.approx(0.0, abs=0.01)  # on the ground
    assert math.hypot(f.sim.x[0] - 5.0, f.sim.x[1] - 5.0) < 0.5
    assert f.ex.wants_disarm


def test_that_a_global_square_is_flown_within_each_acceptance_radius():
    corners = [(20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0)]
    items = [MissionItem(0, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, z=5.0)]
    for i, (n, e) in enumerate(corners, 1):
        x, y = geo.ned_to_global_item_xy(n, e, HOME)
        items.append(MissionItem(i, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param2=1.0, x=x, y=y, z=5.0))
    f = Flight(items, home=HOME)
    assert f.seqs(Event.REACHED) == [0, 1, 2, 3, 4]
    for seq, pos in f.reached_at()[1:]:
        n, e = corners[seq - 1]
        assert math.dist(pos, (n, e, -5.0)) <= 1.0


def test_that_do_jump_repeats_and_mission_current_passes_every_item():
    items = [local(0, NAV_TAKEOFF, z=-3.0), local(1, NAV_WAYPOINT, 3.0, 0.0, -3.0),
             local(2, NAV_WAYPOINT, 0.0, 0.0, -3.0), do(3, DO_JUMP, param1=1, param2=2),
             do(4, DO_CHANGE_SPEED, param1=1, param2=1.0)]
    f = Flight(items)
    expected = [0] + [1, 2, 3] * 3 + [4]  # two repeats after the first pass
    assert f.seqs(Event.CURRENT) == expected
    assert f.seqs(Event.REACHED) == expected
    assert f.seqs(Event.COMPLETE) == [4]


def test_that_do_change_speed_sets_the_cruise_speed_of_what_follows():
    speeds = []

    def record(flight, x, ref):
        speeds.append((flight.ex.current_seq, math.hypot(ref.vel_ned_m_s[0], ref.vel_ned_m_s[1])))
    items = [local(0, NAV_TAKEOFF, z=-3.0), local(1, NAV_WAYPOINT, 30.0, 0.0, -3.0),
             do(2, DO_CHANGE_SPEED, param1=1, param2=1.0), local(3, NAV_WAYPOINT, 0.0, 0.0, -3.0)]
    Flight(items, limits=Limits(cruise_speed_m_s=4.0), on_step=record)
    before = max(v for seq, v in speeds if seq == 1)
    after = max(v for seq, v in speeds if seq == 3)
    assert before == pytest.approx(4.0, rel=0.02)
    assert after == pytest.approx(1.0, rel=0.02)


def test_that_return_to_launch_climbs_flies_home_and_lands():
    items = [local(0, NAV_TAKEOFF, z=-4.0), local(1, NAV_WAYPOINT, 10.0, -6.0, -4.0), do(2, NAV_RETURN_TO_LAUNCH)]
    heights = []
    f = Flight(items, limits=Limits(rtl_altitude_m=8.0), on_step=lambda fl, x, ref: heights.append(-x[2]))
    assert f.seqs(Event.REACHED) == [0, 1, 2]
    assert max(heights) == pytest.approx(8.0, abs=0.3)
    assert math.hypot(f.sim.x[0], f.sim.x[1]) < 0.5 and f.sim.x[2] == pytest.approx(0.0, abs=0.01)


def test_that_a_loop_of_jumps_that_never_flies_ends_the_mission_with_an_error():
    items = [do(0, DO_JUMP, param1=1, param2=-1), do(1, DO_JUMP, param1=0, param2=-1)]
    ex = MissionExecutor(items, None)
    assert ex.reference(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) is None
    errors = [ev for ev in ex.drain_events() if ev.event is Event.ERROR]
    assert errors and "loops" in errors[0].text


def test_that_set_current_continues_from_the_given_item():
    items = [local(0, NAV_TAKEOFF, z=-3.0), local(1, NAV_WAYPOINT, 5.0, 0.0, -3.0), local(2, NAV_LOITER_TIME, 0.0, 5.0, -3.0, param1=1.0)]
    ex = MissionExecutor(items, None)
    ex.set_current(2)
    ex.reference(0.0, (0.0, 0.0, -3.0), (0.0, 0.0, 0.0))
    assert [ev.seq for ev in ex.drain_events()] == [2]
    with pytest.raises(ValueError):
        ex.set_current(3)


def loiter_errors(noise_psd):
    """Case 2 as a mission: 10 m circle at 10 m height at the paper's c2 = 0.15 rad/s."""
    items = [local(0, NAV_TAKEOFF, z=-10.0), do(1, DO_CHANGE_SPEED, param1=1, param2=1.5),
             local(2, NAV_LOITER_TURNS, 0.0, 0.0, -10.0, param1=1.5, param3=-10.0)]
    errors = []

    def record(flight, x, ref):
        st = flight.ex._stage
        if isinstance(st, Circle) and flight.sim.t_s > st.circle.t0_s + st.circle.ramp_s + 10.0 and st.circle.in_cruise(flight.sim.t_s):
            errors.append(math.dist(x[0:3], ref.pos_ned_m))
    f = Flight(items, noise_psd=noise_psd, on_step=record)
    assert f.seqs(Event.REACHED) == [0, 1, 2]
    return errors


@pytest.mark.parametrize("noise_psd", [0.0, 5e-6])
def test_that_the_case_2_circle_is_tracked_within_the_papers_steady_error(noise_psd):
    errors = loiter_errors(noise_psd)
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    print(f"case 2 mission steady tracking error (PSD {noise_psd:g}): rms {rms:.3f} m, max {max(errors):.3f} m "
          f"over {len(errors) / CONTROL_HZ:.0f} s (paper: about 0.2 m)")
    assert len(errors) > 20 * CONTROL_HZ
    assert max(errors) < 0.2


def test_that_the_qgc_wpl_home_row_is_passed_not_flown_to():
    home_row = MissionItem(0, 0, NAV_WAYPOINT, current=1, x=473977420, y=85455940, z=HOME.alt_m)
    items = [home_row, MissionItem(1, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, x=473977420, y=85455940, z=3.0)]
    ex = MissionExecutor(items, HOME)
    ref = ex.reference(0.0, (0.0, 0.0, -8.0), (0.0, 0.0, 0.0))  # in the air: must not go down to home
    assert [(ev.event, ev.seq) for ev in ex.drain_events()] == [(Event.CURRENT, 0), (Event.REACHED, 0), (Event.CURRENT, 1)]
    assert ref.pos_ned_m[2] == pytest.approx(-8.0)


def test_that_an_item_with_autocontinue_0_is_reached_then_held_until_the_mission_is_continued():
    """PX4's navigator: an item reached without autocontinue is not advanced from; a new current
    item (set_current: MISSION_SET_CURRENT) continues the mission."""
    items = [local(0, NAV_TAKEOFF, z=-5.0), local(1, NAV_WAYPOINT, 6.0, 0.0, -5.0, param2=0.5, autocontinue=0),
             local(2, NAV_WAYPOINT, 6.0, 6.0, -5.0, param2=0.5), local(3, NAV_LAND, 6.0, 6.0, 0.0)]
    continued = {}

    def continue_after_30_s_held(flight, x, ref):
        if flight.ex.holding and "at" not in continued:
            continued["at"] = flight.sim.t_s
        if "at" in continued and "done" not in continued and flight.sim.t_s >= continued["at"] + 30.0:
            continued["done"] = flight.sim.t_s
            continued["held_at"] = tuple(x[0:3])
            flight.ex.set_current(2)

    f = Flight(items, on_step=continue_after_30_s_held, t_max_s=200.0)
    assert f.seqs(Event.REACHED) == [0, 1, 2, 3] and f.seqs(Event.COMPLETE) == [3]
    reached_1 = next(t for t, ev, _ in f.events if ev.event is Event.REACHED and ev.seq == 1)
    current_2 = next(t for t, ev, _ in f.events if ev.event is Event.CURRENT and ev.seq == 2)
    assert current_2 - reached_1 >= 30.0  # nothing went on while held
    assert math.dist(continued["held_at"], (6.0, 0.0, -5.0)) < 0.5  # and it held at the item
    assert [ev.text for _, ev, _ in f.events if ev.event is Event.WARNING][-1] == (
        "holding at item 1 (autocontinue 0): set item 2 current to continue")


def test_that_the_start_warnings_are_said_once_and_a_hold_is_said():
    items = [local(0, NAV_TAKEOFF, z=-2.5), local(1, NAV_WAYPOINT, 3.0, 0.0, 4.0, autocontinue=0)]
    ex = MissionExecutor(items, None, Limits())
    ex.reference(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    texts = [ev.text for ev in ex.drain_events() if ev.event is Event.WARNING]
    assert texts == ["item 0: takeoff to 2.5 m above home: PX4 refuses a takeoff lower than 3 m (acceptance radius "
                     "+ 1 m)", "item 1: NAV_WAYPOINT 4 m below home (PX4: \"Waypoint below home\")",
                     "item 1: autocontinue 0: the mission holds at it until continued"]
    ex.set_current(1)
    ex.reference(1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not [ev for ev in ex.drain_events() if ev.event is Event.WARNING]

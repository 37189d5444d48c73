"""A mission's NAV_RETURN_TO_LAUNCH item switches the vehicle to Return mode, as PX4's navigator
hands it to commander (vehicle_command 20 -> AUTO_RTL), so RTL_TYPE picks where it goes: with
type 1 and a mission landing the vehicle flies the mission from its DO_LAND_START (not the
items between the return and the landing sequence, not straight home); with type 0 it goes
home. A real Autopilot, MissionService and ReturnPlanner, flown by an ideal vehicle that is
where its reference is (sim time)."""
from __future__ import annotations

from types import SimpleNamespace

from mavreact.mission.executor import Event, MissionExecutor
from mavreact.mission.geo import ned_to_global_item_xy
from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_MISSION, MissionItem
from mavreact.protocol.enums import MavResult
from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import Autopilot
from mavreact.vehicle.link.mission_protocol import MissionService
from mavreact.vehicle.navigator.return_mode import ReturnPlanner
from mavreact.vehicle.services.params import ParamTable
from sitl.geodesy import DEFAULT_HOME, Home

HOME = Home(*DEFAULT_HOME)
WP, RTL, LAND, TAKEOFF, LAND_START = 16, 20, 21, 22, 189


def at(seq, n, e, command=WP, z=10.0):
    x, y = ned_to_global_item_xy(n, e, HOME)
    return MissionItem(seq, FRAME_GLOBAL_RELATIVE_ALT_INT, command, x=x, y=y, z=z)


MISSION = [at(0, 0, 0, TAKEOFF), at(1, 30, 0), MissionItem(2, FRAME_MISSION, RTL), at(3, 30, 60),
           MissionItem(4, FRAME_MISSION, LAND_START), at(5, 60, 30), at(6, 60, 40, LAND)]


class Context:
    def __init__(self, params):
        self.home, self.origin, self.sysid, self.params, self.terrain = HOME, HOME, 1, params, None
        self.autopilot = None  # flown by the test's own Autopilot, which the service does not see
        self.texts, self.reached = [], []

    def send(self, msg, link=None, to=None):
        if msg.get_type() == "MISSION_ITEM_REACHED":
            self.reached.append(msg.seq)

    def statustext(self, text, severity=6):
        self.texts.append(text)

    def requester(self):
        return None

    def write_allowed(self, inbound):
        return True

    def run_command(self, cmd):
        return MavResult.ACCEPTED, ""


def fly(rtl_type: int, t_max_s: float = 400.0, mission=MISSION):
    params = ParamTable()
    params.set("RTL_TYPE", rtl_type)
    ctx = Context(params)
    service = MissionService(ctx, stream_current=False)
    assert service.store.load(mission).ok
    ap = Autopilot(params, statustext=ctx.statustext, mission=service)
    ctx.autopilot = ap
    ap.returns = ReturnPlanner(SimpleNamespace(mission=service, origin=HOME, home_geodetic=lambda: HOME))
    state = SimpleNamespace(t_s=0.0, pos_ned_m=(0.0, 0.0, -10.0), vel_ned_m_s=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0))
    ap.step(state)
    ap.armed, ap.home_ned_m = True, (0.0, 0.0, 0.0)
    ap.landed = ap.landed.IN_AIR
    ap.set_mode(FlightMode.MISSION, 0.0)
    modes, path, t = [], [], 0.0
    while t < t_max_s and ap.armed:
        ref = ap.step(state)
        modes.append(ap.mode)
        if ref is None:
            break
        path.append(tuple(ref.pos_ned_m))
        t += 0.02
        state = SimpleNamespace(t_s=t, pos_ned_m=tuple(ref.pos_ned_m), vel_ned_m_s=tuple(ref.vel_ned_m_s),
                                q=(1.0, 0.0, 0.0, 0.0))
    ctx.service = service
    return ap, ctx, modes, path


def near(path, n, e, tol=0.5):
    return any(abs(p[0] - n) < tol and abs(p[1] - e) < tol for p in path)


def test_that_the_return_item_switches_to_return_mode_and_type_1_flies_the_mission_landing():
    ap, ctx, modes, path = fly(1)
    assert FlightMode.RETURN in modes and modes.index(FlightMode.RETURN) > modes.index(FlightMode.MISSION)
    assert ap.returns.last.kind == "mission landing" and ap.returns.last.index == 4
    assert "return to mission landing from item 4" in ctx.texts
    assert not near(path, 30, 60)  # item 3 (between the return and the landing start) is not flown
    assert near(path, 60, 30) and near(path, 60, 40)  # the landing sequence is
    assert ctx.reached == [0, 1, 4, 5]  # not the return item (PX4 never reports it), then the landing
    assert abs(path[-1][0] - 60) < 0.5 and abs(path[-1][1] - 40) < 0.5 and path[-1][2] > -9.0


def test_that_type_0_returns_home_and_lands_there():
    ap, ctx, modes, path = fly(0)
    assert FlightMode.RETURN in modes and ap.returns.last.kind == "home"
    assert not near(path, 30, 60) and not near(path, 60, 30)
    assert abs(path[-1][0]) < 0.5 and abs(path[-1][1]) < 0.5


def test_that_an_in_process_run_still_flies_home_and_return_flights_pass_the_item():
    ex = MissionExecutor(MISSION, HOME, returns_by_mode=True, start_seq=1)
    pos, t, events = (0.0, 0.0, -10.0), 0.0, []
    while t < 200.0:
        ref = ex.reference(t, pos, (0.0, 0.0, 0.0))
        events += ex.drain_events()
        if ref is None:
            break
        pos, t = tuple(ref.pos_ned_m), t + 0.05
    assert [e.seq for e in events if e.event is Event.RETURN] == [2] and ex.finished
    assert 3 not in [e.seq for e in events if e.event is Event.CURRENT]
    along = MissionExecutor(MISSION, HOME, returns_by_mode=True, flying_return=True, start_seq=2)
    along.reference(0.0, (30.0, 0.0, -10.0), (0.0, 0.0, 0.0))
    assert along.current_seq == 3 and not along.finished
    direct = MissionExecutor(MISSION, HOME, start_seq=2)  # compare's in-process model: home directly
    direct.reference(0.0, (30.0, 0.0, -10.0), (0.0, 0.0, 0.0))
    assert direct.current_seq == 2 and direct.goal_ned_m() is not None


def test_that_a_return_item_is_neither_reached_nor_completes_the_mission_and_runs_what_was_held():
    held = []
    items = MISSION[:2] + [MissionItem(2, FRAME_MISSION, 112, param1=60.0), MissionItem(3, FRAME_MISSION, 183),
                           MissionItem(4, FRAME_MISSION, RTL)]
    ex = MissionExecutor(items, HOME, returns_by_mode=True, start_seq=2, command_handler=held.append)
    assert ex.reference(0.0, (30.0, 0.0, -10.0), (0.0, 0.0, 0.0)) is None
    assert [(e.event, e.seq) for e in ex.drain_events()] == [
        (Event.CURRENT, 2), (Event.REACHED, 2), (Event.CURRENT, 4), (Event.REACHED, 3), (Event.RETURN, 4)]
    assert [it.command for it in held] == [183]  # the servo the delay held runs as the mission hands over


def test_that_a_mission_ending_in_its_return_item_reports_complete_and_stays_complete_while_returning():
    """MISSION_CURRENT.mission_state COMPLETE once the last item (the return) is handed to Return
    mode, as PX4 ends the mission there; MAVSDK 3.x reads its mission as finished from it."""
    from mavreact.mission.wire import MissionState
    ap, ctx, modes, path = fly(0, mission=MISSION[:3])
    assert FlightMode.RETURN in modes and ap.mode is FlightMode.RETURN and path[-1][2] > -1.0  # home, landing
    seq, total, state, _ = ctx.service.mission_current()
    assert (seq, total, state) == (2, 3, MissionState.COMPLETE)
    assert 2 not in ctx.reached  # the return item itself is not reported reached (PX4 never does)

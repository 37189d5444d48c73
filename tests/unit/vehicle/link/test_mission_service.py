"""The vehicle's mission microservice over an in-memory context, with real MAVLink frames
(packed by a ground encoder, parsed back): the mavlink.io mission protocol rules."""
from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mavreact.mission.items import (
    DO_CHANGE_SPEED,
    FRAME_GLOBAL_RELATIVE_ALT_INT,
    FRAME_LOCAL_NED,
    FRAME_MISSION,
    NAV_LAND,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    MissionItem,
)
from mavreact.mission.validate import MissionResult as R
from mavreact.protocol.enums import MavResult
from mavreact.vehicle.link.commands import from_command_long
from mavreact.vehicle.link.mission_protocol import ITEM_TIMEOUT_S, MAX_RETRIES, MissionService, MissionState
from sitl.geodesy import Home

SYSID, GCS = 1, (255, 190)
HOME = Home(47.397742, 8.545594, 488.0)


class Context:
    """The vehicle side a MissionService sees: what it sends is kept, per link."""

    def __init__(self, signing_ok=True):
        self.sent, self.texts = [], []
        self.signing_ok = signing_ok
        self.home, self.origin, self.sysid, self.params, self.terrain = HOME, None, SYSID, None, None
        self.autopilot = None  # no flight modes: the service keeps its own idea of the mission being flown
        self._vehicle_mav = mavlink.MAVLink(None, srcSystem=SYSID, srcComponent=1)
        self._parser = mavlink.MAVLink(None)

    def send(self, msg, link=None, to=None):
        # through the wire and back, as a ground station would see it
        self.sent.append((self._parser.parse_buffer(msg.pack(self._vehicle_mav))[0], link))

    def statustext(self, text, severity=6):
        self.texts.append((severity, text))

    def requester(self):
        return None

    def write_allowed(self, inbound):
        return self.signing_ok

    def run_command(self, cmd):
        return MavResult.ACCEPTED, ""

    def take(self, name=None):
        out = [m for m, _ in self.sent if name is None or m.get_type() == name]
        self.sent = [(m, link) for m, link in self.sent if not (name is None or m.get_type() == name)]
        return out


class Ground:
    def __init__(self, sysid=GCS[0], compid=GCS[1]):
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink.MAVLink(None)

    def __call__(self, msg):
        return self.parser.parse_buffer(msg.pack(self.mav))[0]


def items(n, z=10.0):
    return [MissionItem(i, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, param4=math.nan if i == 1 else 0.0,
                        x=473977420 + 1000 * i, y=85455940 - 700 * i, z=z + 0.25 * i) for i in range(n)]


def item_int(it):
    x, y = it.to_wire()
    return mavlink.MAVLink_mission_item_int_message(SYSID, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                                                    it.param1, it.param2, it.param3, it.param4, x, y, it.z, 0)


@pytest.fixture
def svc():
    ctx = Context()
    return MissionService(ctx, stream_current=False), ctx, Ground()


def upload(service, ctx, gcs, mission, link="gcs"):
    """A well-behaved client: answer each request; return the final ACK (or None)."""
    ctx.take()
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, len(mission), 0)), link)
    for _ in range(len(mission) + 1):
        reqs, acks = ctx.take("MISSION_REQUEST_INT"), ctx.take("MISSION_ACK")
        if acks:
            return acks[-1]
        for req in reqs:
            service.handle(gcs(item_int(mission[req.seq])), link)
    acks = ctx.take("MISSION_ACK")
    return acks[-1] if acks else None


def download(service, ctx, gcs, legacy=False):
    ctx.take()
    service.handle(gcs(mavlink.MAVLink_mission_request_list_message(SYSID, 1, 0)), "gcs")
    (count,) = ctx.take("MISSION_COUNT")
    got = []
    req = mavlink.MAVLink_mission_request_message if legacy else mavlink.MAVLink_mission_request_int_message
    for seq in range(count.count):
        service.handle(gcs(req(SYSID, 1, seq, 0)), "gcs")
        got.extend(ctx.take("MISSION_ITEM" if legacy else "MISSION_ITEM_INT"))
    return got


def same(got_msg, item):
    x, y = item.to_wire()
    fields = (got_msg.seq, got_msg.frame, got_msg.command, got_msg.x, got_msg.y)
    params = (got_msg.param1, got_msg.param2, got_msg.param3, got_msg.param4, got_msg.z)
    want = (item.param1, item.param2, item.param3, item.param4, item.z)
    return fields == (item.seq, item.frame, item.command, x, y) and all(
        (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, abs=1e-6) for a, b in zip(params, want))


def test_that_an_upload_requests_items_in_order_and_downloads_back_the_same(svc):
    service, ctx, gcs = svc
    mission = items(5)
    ack = upload(service, ctx, gcs, mission)
    assert ack.type == R.ACCEPTED and ack.target_system == GCS[0] and ack.target_component == GCS[1]
    got = download(service, ctx, gcs)
    assert len(got) == 5 and all(same(m, it) for m, it in zip(got, mission))


def test_that_the_legacy_float_protocol_round_trips_local_items(svc):
    service, ctx, gcs = svc
    mission = [MissionItem(0, FRAME_LOCAL_NED, NAV_TAKEOFF, z=-10.0), MissionItem(1, FRAME_LOCAL_NED, NAV_WAYPOINT, x=5.0, y=5.0, z=-10.0)]
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 2, 0)), "gcs")
    for it in mission:  # the first request is MISSION_REQUEST_INT; after a MISSION_ITEM, MISSION_REQUEST (PX4)
        (req,) = ctx.take("MISSION_REQUEST_INT" if it.seq == 0 else "MISSION_REQUEST")
        assert req.seq == it.seq
        service.handle(gcs(mavlink.MAVLink_mission_item_message(SYSID, 1, it.seq, it.frame, it.command, 0, 1, 0, 0, 0,
                                                                 0, it.x, it.y, it.z, 0)), "gcs")
    assert ctx.take("MISSION_ACK")[0].type == R.ACCEPTED
    got = download(service, ctx, gcs, legacy=True)
    assert [(m.x, m.y, m.z) for m in got] == [(0.0, 0.0, -10.0), (5.0, 5.0, -10.0)]


def test_that_a_silent_client_gets_rerequests_for_the_stall_time_then_the_old_mission_stays(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2))
    old = service.store.items
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 4, 0)), "gcs")
    service.handle(gcs(item_int(items(4, z=30.0)[0])), "gcs")
    ctx.take()
    wall = 100.0
    service.tick(wall)  # starts the clock
    requests = []
    for _ in range(4 * MAX_RETRIES + 8):
        wall += ITEM_TIMEOUT_S / 4
        service.tick(wall)
        requests += ctx.take("MISSION_REQUEST_INT")
    assert [r.seq for r in requests] == [1] * MAX_RETRIES
    assert [a.type for a in ctx.take("MISSION_ACK")] == [R.OPERATION_CANCELLED]
    assert service.store.items == old and not service.uploading
    assert any("timed out" in t for _, t in ctx.texts)


def test_that_a_new_count_mid_transfer_restarts_and_keeps_the_old_mission(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2))
    old = service.store.items
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 4, 0)), "gcs")
    service.handle(gcs(item_int(items(4)[0])), "gcs")
    ctx.take()
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 0)), "gcs")
    assert [r.seq for r in ctx.take("MISSION_REQUEST_INT")] == [0]
    assert service.store.items == old
    assert upload(service, ctx, gcs, items(3, z=20.0)).type == R.ACCEPTED
    assert repr(service.store.items) == repr(tuple(items(3, z=20.0)))


def test_that_an_uploader_without_mission_request_int_is_asked_with_mission_request(svc):
    service, ctx, gcs = svc
    mission = items(2)
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 2, 0)), "gcs")
    assert [r.seq for r in ctx.take("MISSION_REQUEST_INT")] == [0]
    # a client that knows only MISSION_REQUEST says so (PX4's mavlink_mission.cpp falls back)
    service.handle(gcs(mavlink.MAVLink_mission_ack_message(SYSID, 1, R.UNSUPPORTED, 0)), "gcs")
    assert service.uploading
    for it in mission:
        (req,) = ctx.take("MISSION_REQUEST")
        assert req.seq == it.seq and not ctx.take("MISSION_REQUEST_INT")
        x, y = it.to_wire()
        service.handle(gcs(mavlink.MAVLink_mission_item_message(SYSID, 1, it.seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                                                 it.command, 0, 1, it.param1, it.param2, it.param3,
                                                                 it.param4, x * 1e-7, y * 1e-7, it.z, 0)), "gcs")
    assert [a.type for a in ctx.take("MISSION_ACK")] == [R.ACCEPTED]
    assert service.store.count == 2
    # an UNSUPPORTED once the requests are already MISSION_REQUEST still cancels: no ping-pong
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 2, 0)), "gcs")
    service.handle(gcs(mavlink.MAVLink_mission_ack_message(SYSID, 1, R.UNSUPPORTED, 0)), "gcs")
    service.handle(gcs(mavlink.MAVLink_mission_ack_message(SYSID, 1, R.UNSUPPORTED, 0)), "gcs")
    assert not service.uploading


def test_that_another_uploader_is_refused_while_an_upload_goes_on(svc):
    service, ctx, gcs = svc
    other = Ground(254, 190)
    mission = items(3)
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 0)), "gcs")
    service.handle(gcs(item_int(mission[0])), "gcs")
    ctx.take()
    service.handle(other(mavlink.MAVLink_mission_count_message(SYSID, 1, 2, 0)), "gcs")
    (ack,) = ctx.take("MISSION_ACK")  # as PX4: MAV_MISSION_ERROR to the newcomer, the upload goes on
    assert (ack.type, ack.target_system) == (R.ERROR, 254) and not ctx.take("MISSION_REQUEST_INT")
    for it in mission[1:]:
        service.handle(gcs(item_int(it)), "gcs")
    (ack,) = ctx.take("MISSION_ACK")
    assert (ack.type, ack.target_system) == (R.ACCEPTED, GCS[0]) and service.store.count == 3


def test_that_an_item_ahead_of_the_one_asked_for_is_ignored_and_the_upload_goes_on(svc):
    service, ctx, gcs = svc
    mission = items(3)
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 0)), "gcs")
    ctx.take()
    service.handle(gcs(item_int(mission[2])), "gcs")  # reordered on the link, or sent unasked
    assert service.uploading and not ctx.take("MISSION_ACK") and not ctx.take("MISSION_REQUEST_INT")
    for it in mission:
        service.handle(gcs(item_int(it)), "gcs")
    (ack,) = ctx.take("MISSION_ACK")
    assert ack.type == R.ACCEPTED and repr(service.store.items) == repr(tuple(mission))


def test_that_a_cancel_ack_leaves_the_old_mission(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2))
    old = service.store.items
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 0)), "gcs")
    service.handle(gcs(mavlink.MAVLink_mission_ack_message(SYSID, 1, R.OPERATION_CANCELLED, 0)), "gcs")
    assert not service.uploading and service.store.items == old


def test_that_an_unsigned_cancel_ack_cannot_stop_a_signed_upload():
    ctx = Context()
    service, gcs = MissionService(ctx, stream_current=False), Ground()
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 0)), "gcs")
    assert service.uploading
    ctx.signing_ok = False  # the next frame fails the signing rule (a forged ACK from the GCS's ids)
    service.handle(gcs(mavlink.MAVLink_mission_ack_message(SYSID, 1, R.OPERATION_CANCELLED, 0)), "gcs")
    assert service.uploading, "an unsigned MISSION_ACK cancelled the upload"
    ctx.signing_ok = True
    service.handle(gcs(mavlink.MAVLink_mission_ack_message(SYSID, 1, R.OPERATION_CANCELLED, 0)), "gcs")
    assert not service.uploading


def test_that_an_invalid_item_is_refused_by_result_with_a_statustext(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2))
    bad = items(3)
    bad[2] = bad[2].replace(param2=-5.0)
    ack = upload(service, ctx, gcs, bad)
    assert ack.type == R.INVALID_PARAM2
    assert repr(service.store.items) == repr(tuple(items(2)))
    assert any("item 2 param2" in t and "acceptance radius" in t for _, t in ctx.texts)


def test_that_too_many_items_is_no_space_and_an_unknown_mission_type_is_unsupported(svc):
    service, ctx, gcs = svc
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 2001, 0)), "gcs")
    assert ctx.take("MISSION_ACK")[0].type == R.NO_SPACE
    for msg in (mavlink.MAVLink_mission_count_message(SYSID, 1, 3, 7),
                mavlink.MAVLink_mission_request_list_message(SYSID, 1, 7)):
        service.handle(gcs(msg), "gcs")
        (ack,) = ctx.take("MISSION_ACK")
        assert ack.type == R.UNSUPPORTED and ack.mission_type == msg.mission_type


def test_that_unsigned_writes_are_denied_when_signing_is_on():
    ctx = Context(signing_ok=False)
    service, gcs = MissionService(ctx, stream_current=False), Ground()
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, 2, 0)), "gcs")
    assert ctx.take("MISSION_ACK")[0].type == R.DENIED and not service.uploading
    service.handle(gcs(mavlink.MAVLink_mission_clear_all_message(SYSID, 1, 0)), "gcs")
    assert ctx.take("MISSION_ACK")[0].type == R.DENIED


def test_that_a_lost_final_ack_is_sent_again_for_the_repeated_last_item(svc):
    service, ctx, gcs = svc
    mission = items(3)
    upload(service, ctx, gcs, mission)
    service.handle(gcs(item_int(mission[2])), "gcs")
    assert [a.type for a in ctx.take("MISSION_ACK")] == [R.ACCEPTED]


def test_that_messages_for_another_system_are_ignored(svc):
    service, ctx, gcs = svc
    assert service.handle(gcs(mavlink.MAVLink_mission_count_message(7, 1, 2, 0)), "gcs")
    assert not ctx.take() and not service.uploading
    assert not service.handle(gcs(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), "gcs")


def test_that_clear_all_empties_and_mission_current_says_no_mission(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2))
    service.handle(gcs(mavlink.MAVLink_mission_clear_all_message(SYSID, 1, 0)), "gcs")
    assert ctx.take("MISSION_ACK")[0].type == R.ACCEPTED
    cur = service.mission_current_message()
    assert (cur.total, cur.mission_state) == (0, MissionState.NO_MISSION)


def test_that_set_current_is_acked_and_out_of_range_fails(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(3))
    ctx.take()
    set_current = service.commands[224]  # as the vehicle's registry calls it, after the target and write checks
    set_current(ctx, from_command_long(gcs(mavlink.MAVLink_command_long_message(SYSID, 1, 224, 0, 2, 0, 0, 0, 0, 0, 0))),
                "gcs")
    assert ctx.take("COMMAND_ACK")[0].result == 0
    assert ctx.take("MISSION_CURRENT")[-1].seq == 2
    set_current(ctx, from_command_long(gcs(mavlink.MAVLink_command_long_message(SYSID, 1, 224, 0, 3, 0, 0, 0, 0, 0, 0))),
                "gcs")
    assert ctx.take("COMMAND_ACK")[0].result == 4
    service.handle(gcs(mavlink.MAVLink_mission_set_current_message(SYSID, 1, 1)), "gcs")
    assert ctx.take("MISSION_CURRENT")[-1].seq == 1


def test_that_flying_reports_every_item_current_then_reached_and_completes(svc):
    service, ctx, gcs = svc
    mission = [MissionItem(0, FRAME_LOCAL_NED, NAV_TAKEOFF, z=-2.0),
               MissionItem(1, FRAME_MISSION, DO_CHANGE_SPEED, param1=1, param2=2.0),
               MissionItem(2, FRAME_LOCAL_NED, NAV_WAYPOINT, x=2.0, y=0.0, z=-2.0),
               MissionItem(3, FRAME_LOCAL_NED, NAV_LAND, x=2.0, y=0.0)]
    upload(service, ctx, gcs, mission)
    assert service.mission_current_message().mission_state == MissionState.NOT_STARTED
    from mavreact.control.gains import Gains
    from mavreact.control.law import control_from_state
    from sitl.simulator import Simulator
    sim = Simulator(actuators="ideal", physics_rate_hz=200)
    ctx.take()
    log = []
    while sim.t_s < 120.0:
        ref = service.reference(sim.t_s, sim.x)
        log += [(m.get_type(), m.seq, getattr(m, "mission_state", None)) for m in ctx.take()
                if m.get_type() in ("MISSION_CURRENT", "MISSION_ITEM_REACHED")]
        if ref is None:
            break
        sim.step(control_from_state(sim.x, ref, Gains(), 4.34), 2)
    reached = [seq for kind, seq, _ in log if kind == "MISSION_ITEM_REACHED"]
    current = [seq for kind, seq, st in log if kind == "MISSION_CURRENT" and st == MissionState.ACTIVE]
    assert reached == [0, 1, 2, 3] and current == [0, 1, 2, 3]
    assert log[-1] == ("MISSION_CURRENT", 3, MissionState.COMPLETE)
    assert service.wants_disarm() and abs(sim.x[2]) < 0.01


def _change_speed(service, gcs, kind, speed):
    msg = gcs(mavlink.MAVLink_command_long_message(SYSID, 1, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, kind, speed, -1,
                                                   0, 0, 0, 0))
    return service.commands[mavlink.MAV_CMD_DO_CHANGE_SPEED](None, from_command_long(msg), "gcs")


def test_that_do_change_speed_from_the_ground_sets_the_flying_missions_cruise_speed(svc):
    """PX4's navigator: DO_CHANGE_SPEED sets the cruising speed of the mode flying (the mission
    here), checked as the mission item is; in no mission it is ACCEPTED and changes nothing."""
    service, ctx, gcs = svc
    assert _change_speed(service, gcs, 1, 2.5) == (MavResult.ACCEPTED, "")  # no mission flying yet
    mission = [MissionItem(0, FRAME_LOCAL_NED, NAV_TAKEOFF, z=-2.0),
               MissionItem(1, FRAME_LOCAL_NED, NAV_WAYPOINT, x=20.0, y=0.0, z=-2.0)]
    upload(service, ctx, gcs, mission)
    from sitl.simulator import Simulator
    sim = Simulator(actuators="ideal", physics_rate_hz=200)
    assert service.reference(sim.t_s, sim.x) is not None  # the mission mode flies: an executor runs
    ex = service._executor
    default = ex.limits.cruise_speed_m_s
    assert default != 2.5
    assert _change_speed(service, gcs, 1, 2.5) == (MavResult.ACCEPTED, "")
    assert ex.limits.cruise_speed_m_s == 2.5
    assert _change_speed(service, gcs, 2, 0.7) == (MavResult.ACCEPTED, "")
    assert ex.limits.climb_speed_m_s == pytest.approx(0.7, abs=1e-7)  # param2 crossed the wire as a float32
    assert _change_speed(service, gcs, 1, -2) == (MavResult.ACCEPTED, "")  # -2: back to the default
    assert ex.limits.cruise_speed_m_s == default
    result, reason = _change_speed(service, gcs, 1, 0.0)
    assert result is MavResult.DENIED and "speed must be > 0" in reason
    result, reason = _change_speed(service, gcs, 7, 2.0)
    assert result is MavResult.DENIED and "speed type" in reason
    assert ex.limits.cruise_speed_m_s == default  # a refused ask changes nothing


def test_that_a_started_mission_reports_paused_in_hold_and_unknown_in_other_modes(svc):
    """PX4's ``get_mission_state``: a mission started and not finished is ACTIVE in Mission mode,
    PAUSED in Hold (AUTO_LOITER) and UNKNOWN in any other mode; MISSION_CURRENT.mission_mode
    says 2 (suspended) outside Mission mode."""
    from types import SimpleNamespace

    from mavreact.protocol.modes import FlightMode
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(3))
    ctx.autopilot = SimpleNamespace(mode=FlightMode.MISSION, armed=True)
    service.reference(0.0, [0.0] * 12)
    assert service.mission_current()[2:] == (MissionState.ACTIVE, 1)
    seen = {}
    for mode in (FlightMode.HOLD, FlightMode.RETURN, FlightMode.LAND, FlightMode.POSITION, FlightMode.MISSION):
        ctx.autopilot.mode = mode
        seen[mode] = service.mission_current()[2:]
    assert seen == {FlightMode.HOLD: (MissionState.PAUSED, 2), FlightMode.RETURN: (MissionState.UNKNOWN, 2),
                    FlightMode.LAND: (MissionState.UNKNOWN, 2), FlightMode.POSITION: (MissionState.UNKNOWN, 2),
                    FlightMode.MISSION: (MissionState.ACTIVE, 1)}

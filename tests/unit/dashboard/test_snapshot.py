"""TelemetryTracker: snapshots built from real pymavlink frames."""
from __future__ import annotations

import math
import struct

import _dashboard_frames as f
import pytest
from pymavlink import mavutil

from mavreact.dashboard import SigningState, TelemetryTracker
from mavreact.dashboard.px4_modes import px4_mode_name
from mavreact.dashboard.snapshot import LINK_LOST_S


def feed(tracker: TelemetryTracker, vehicle: f.Vehicle, msg, wall_s: float, ground: f.Ground | None = None):
    ground = ground or f.Ground()
    parsed = ground.parse(vehicle.frame(msg))
    tracker.feed(parsed, wall_s)
    return parsed


def test_that_sequence_gaps_count_as_lost_frames_including_across_the_wrap():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    v.mav.seq = 250
    for i in range(4):  # seq 250..253
        feed(tr, v, f.heartbeat(), i * 0.01, g)
    v.skip(5)  # 254, 255, 0, 1, 2 never arrive
    for i in range(3):  # 3, 4, 5
        feed(tr, v, f.attitude(i, 0, 0, 0), 0.1 + i * 0.01, g)
    v.skip(1)
    feed(tr, v, f.attitude(9, 0, 0, 0), 0.2, g)
    link = tr.snapshot(0.3).vehicle(1).link
    assert link.frames == 8
    assert link.lost == 6
    assert link.loss_pct == pytest.approx(100 * 6 / 14)


def test_that_an_outage_restarting_the_sequence_is_not_counted_as_loss():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    for i in range(10):
        feed(tr, v, f.heartbeat(), i * 0.1, g)
    restarted = f.Vehicle(1)  # a new process: sequence from 0 again
    restarted.mav.seq = 77
    feed(tr, restarted, f.heartbeat(), 10.0, g)
    feed(tr, restarted, f.heartbeat(), 10.1, g)
    assert tr.snapshot(10.2).vehicle(1).link.lost == 0


def test_that_message_rates_match_the_streams_sent():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    for k in range(250):  # 5 s: ATTITUDE at 50 Hz, GLOBAL_POSITION_INT at 10 Hz, HEARTBEAT at 1 Hz
        t = k * 0.02
        feed(tr, v, f.attitude(int(t * 1000), 0, 0, 0), t, g)
        if k % 5 == 0:
            feed(tr, v, f.global_position(int(t * 1000), 473977420, 85455940, 488000, 0), t, g)
        if k % 50 == 0:
            feed(tr, v, f.heartbeat(), t, g)
    link = tr.snapshot(5.0).vehicle(1).link
    rates = dict(link.rates_hz)
    assert rates["ATTITUDE"] == pytest.approx(50.0, abs=1.0)
    assert rates["GLOBAL_POSITION_INT"] == pytest.approx(10.0, abs=0.6)
    assert rates["HEARTBEAT"] == pytest.approx(1.0, abs=0.6)
    assert link.rate_hz == pytest.approx(sum(rates.values()))
    assert link.rates_hz[0][0] == "ATTITUDE"
    # a vehicle heard for only one second is rated over that second, not the whole window
    tr2, v2 = TelemetryTracker(), f.Vehicle(2)
    for k in range(51):
        feed(tr2, v2, f.attitude(k * 20, 0, 0, 0), k * 0.02, g)
    assert dict(tr2.snapshot(1.0).vehicle(2).link.rates_hz)["ATTITUDE"] == pytest.approx(51.0, abs=1.5)


# (PX4 main, sub) -> our name, and pymavlink's name for the same heartbeat
MODES = [
    ((f.PX4_AUTO, f.SUB_MISSION), "MISSION", "MISSION"),
    ((f.PX4_AUTO, f.SUB_LOITER), "HOLD", "LOITER"),
    ((f.PX4_AUTO, f.SUB_RTL), "RETURN", "RTL"),
    ((f.PX4_AUTO, f.SUB_LAND), "LAND", "LAND"),
    ((f.PX4_AUTO, f.SUB_TAKEOFF), "TAKEOFF", "TAKEOFF"),
    ((f.PX4_OFFBOARD, 0), "OFFBOARD", "OFFBOARD"),
    ((3, 0), "POSITION", "POSCTL"),
    ((2, 0), "ALTITUDE", "ALTCTL"),
    ((1, 0), "MANUAL", "MANUAL"),
]


@pytest.mark.parametrize("main_sub, ours, pymavlinks", MODES)
def test_that_px4_modes_decode_as_pymavlink_decodes_them(main_sub, ours, pymavlinks):
    main, sub = main_sub
    tr, v = TelemetryTracker(), f.Vehicle(3)
    msg = feed(tr, v, f.heartbeat(main, sub, armed=True, status=4), 0.0)
    snap = tr.snapshot(0.1).vehicle(3)
    assert mavutil.mode_string_v10(msg) == pymavlinks  # the independent decoding
    assert snap.mode == ours
    assert snap.armed is True
    assert snap.system_status == "ACTIVE"


def test_that_armed_flag_and_status_follow_the_latest_heartbeat_and_unknown_modes_do_not_raise():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    feed(tr, v, f.heartbeat(armed=True, status=4), 0.0, g)
    feed(tr, v, f.heartbeat(f.PX4_AUTO, f.SUB_LOITER, armed=False, status=3), 0.5, g)
    snap = tr.snapshot(0.6).vehicle(1)
    assert (snap.mode, snap.armed, snap.system_status) == ("HOLD", False, "STANDBY")
    assert px4_mode_name(0x01, (42 << 16)) == "MODE 42/0"
    assert px4_mode_name(0x00, 0) == "BASE 0x00"


def test_that_a_ground_station_heartbeat_is_not_a_vehicle():
    tr = TelemetryTracker()
    gcs = f.Vehicle(200)
    feed(tr, gcs, f.mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), 0.0)
    assert tr.snapshot(0.1).vehicles == ()


def test_that_the_link_shows_lost_after_3_s_without_heartbeat_and_recovers():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    feed(tr, v, f.heartbeat(), 0.0, g)
    assert not tr.snapshot(LINK_LOST_S - 0.1).vehicle(1).link.lost_link
    # telemetry without heartbeat does not keep the link alive
    feed(tr, v, f.attitude(100, 0, 0, 0), 2.5, g)
    lost = tr.snapshot(LINK_LOST_S + 0.1).vehicle(1).link
    assert lost.lost_link
    assert lost.heartbeat_age_s == pytest.approx(LINK_LOST_S + 0.1)
    feed(tr, v, f.heartbeat(), 9.0, g)
    back = tr.snapshot(9.2).vehicle(1).link
    assert not back.lost_link
    assert back.heartbeat_age_s == pytest.approx(0.2)


def test_that_sim_time_and_real_time_factor_come_from_time_boot_ms():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    feed(tr, v, f.heartbeat(), 0.0, g)
    for k in range(31):  # 3 wall seconds, sim runs 4x faster
        wall = k * 0.1
        feed(tr, v, f.attitude(int(4000 * wall), 0, 0, 0), wall, g)
    snap = tr.snapshot(3.0).vehicle(1)
    assert snap.sim_time_s == pytest.approx(12.0)
    assert snap.rtf == pytest.approx(4.0, rel=1e-3)


def test_that_units_are_undone_at_the_boundary():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    feed(tr, v, f.heartbeat(), 0.0, g)
    feed(tr, v, f.attitude(10, math.radians(10), math.radians(-5), math.radians(90), 0.3, 0.4, 1.2), 0.0, g)
    feed(tr, v, f.local_position(10, 5.0, -2.0, -10.0, 3.0, 4.0, 0.0), 0.0, g)
    feed(tr, v, f.global_position(10, 473977420, 85455940, 498250, 10250), 0.0, g)
    feed(tr, v, f.servo(10_000, (1000, 1500, 1750, 2000)), 0.0, g)
    snap = tr.snapshot(0.1).vehicle(1)
    assert snap.attitude_deg == pytest.approx((10.0, -5.0, 90.0), abs=1e-4)
    assert snap.rate_rad_s == pytest.approx(1.3)  # |(0.3, 0.4, 1.2)|
    assert snap.speed_m_s == pytest.approx(5.0)
    assert snap.pos_ned_m == pytest.approx((5.0, -2.0, -10.0))
    assert (snap.lat_deg, snap.lon_deg) == pytest.approx((47.397742, 8.545594), abs=1e-9)
    assert snap.alt_amsl_m == pytest.approx(498.25)
    assert snap.height_m == pytest.approx(10.25)
    assert snap.motors == pytest.approx((0.0, 0.5, 0.75, 1.0))


def test_that_bounds_come_from_the_vehicle_parameters_and_are_asked_for_until_answered():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    assert tr.params_to_request(0.0) == []  # nothing heard yet
    feed(tr, v, f.heartbeat(), 0.0, g)
    assert sorted(tr.params_to_request(0.0)) == [(1, n) for n in ("GF_ACTION", "RCT_ALPHA", "RCT_CTRL", "RCT_FF_TMAX",
                                                                   "RCT_FF_WMAX", "RCT_JXX", "RCT_JYY", "RCT_JZZ",
                                                                   "RCT_KW")]
    assert tr.params_to_request(0.5) == []  # not asked again at once
    snap = tr.snapshot(0.5).vehicle(1)
    assert (snap.alpha_nm, snap.k_omega, snap.params_from_vehicle) == (5.0, 3.0, False)
    assert snap.rate_bound_rad_s == pytest.approx(5 / 3)  # the paper's case 1 bound
    feed(tr, v, f.param_value("RCT_ALPHA", 6.0), 1.0, g)
    optional = [(1, n) for n in ("GF_ACTION", "RCT_CTRL", "RCT_FF_WMAX", "RCT_FF_TMAX", "RCT_JXX", "RCT_JYY", "RCT_JZZ")]
    assert tr.params_to_request(2.5) == [(1, "RCT_KW")] + optional  # retried, only what is missing
    feed(tr, v, f.param_value("RCT_KW", 2.0), 3.0, g)
    assert tr.params_to_request(10.0) == optional  # optional ones: three tries, then no more
    assert tr.params_to_request(20.0) == []
    snap = tr.snapshot(3.0).vehicle(1)
    assert snap.params_from_vehicle
    assert snap.rate_bound_rad_s == pytest.approx(3.0)
    # the controller flying decides the bound: with feed-forward (α/k_ω)√(J_max/J_min), SE(3) none
    feed(tr, v, f.param_value("RCT_CTRL", 1.0), 21.0, g)
    snap = tr.snapshot(21.0).vehicle(1)
    assert snap.controller_name == "reactive-ff"
    assert snap.rate_bound_rad_s == pytest.approx(6.0 / 2.0 * math.sqrt(0.1377 / 0.082))
    for name, j in (("RCT_JXX", 0.1), ("RCT_JYY", 0.1), ("RCT_JZZ", 0.4)):  # the vehicle's own inertia
        feed(tr, v, f.param_value(name, j), 21.5, g)
    assert tr.snapshot(21.5).vehicle(1).rate_bound_rad_s == pytest.approx(6.0 / 2.0 * math.sqrt(0.4 / 0.1))
    feed(tr, v, f.param_value("RCT_CTRL", 2.0), 22.0, g)
    assert tr.snapshot(22.0).vehicle(1).rate_bound_rad_s is None


def test_that_commanded_wrench_and_tracking_error_come_from_named_values():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    feed(tr, v, f.heartbeat(), 0.0, g)
    for name, value in (("RCT_T", 42.5), ("RCT_TX", 3.0), ("RCT_TY", -4.0), ("RCT_TZ", 0.0)):
        feed(tr, v, f.named(100, name, value), 0.0, g)
    for k in range(900):  # 90 sim seconds of error at 10 Hz
        feed(tr, v, f.named(k * 100, "RCT_ERR", 0.001 * k), k * 0.01, g)
    snap = tr.snapshot(9.0).vehicle(1)
    assert snap.thrust_n == pytest.approx(42.5)
    assert snap.torque_nm == pytest.approx((3.0, -4.0, 0.0))
    assert snap.torque_norm_nm == pytest.approx(5.0)
    assert snap.err_m == pytest.approx(0.899, abs=1e-6)
    times = [t for t, _ in snap.err_history]
    assert times[-1] == pytest.approx(89.9)
    assert times[-1] - times[0] <= 60.0 + 1e-9  # only the last minute kept
    assert times[0] == pytest.approx(29.9)


def test_that_without_rct_err_the_error_is_position_against_the_target():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    target = f.mavlink.MAVLink_position_target_local_ned_message(0, 1, 0b110111111000, 5.0, 5.0, -10.0,
                                                                  0, 0, 0, 0, 0, 0, 0, 0)
    feed(tr, v, target, 0.0, g)
    feed(tr, v, f.local_position(1000, 2.0, 1.0, -10.0), 0.1, g)
    assert tr.snapshot(0.2).vehicle(1).err_m == pytest.approx(5.0)  # |(3, 4, 0)|


def test_that_distance_and_time_to_the_next_item_use_the_mission_positions():
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    tr.set_mission(1, [None, (0.0, 0.0, -10.0), (30.0, 40.0, -10.0)])
    feed(tr, v, f.mission_current(2, 3), 0.0, g)
    feed(tr, v, f.local_position(0, 0.0, 0.0, -10.0, 3.0, 4.0, 0.0), 0.0, g)  # 5 m/s straight at it
    snap = tr.snapshot(0.1).vehicle(1)
    assert (snap.mission_seq, snap.mission_total) == (2, 3)
    assert snap.dist_to_next_m == pytest.approx(50.0)
    assert snap.time_to_next_s == pytest.approx(10.0)
    feed(tr, v, f.local_position(0, 0.0, 0.0, -10.0, -3.0, -4.0, 0.0), 0.2, g)  # flying away
    assert tr.snapshot(0.3).vehicle(1).time_to_next_s is None


def test_that_signed_frames_are_seen_and_statustext_keeps_the_last_five():
    tr, g = TelemetryTracker(), f.Ground()
    signed = f.Vehicle(4, signing_key=bytes(range(32)))
    for i in range(7):
        feed(tr, signed, f.statustext(6, f"event {i}"), i * 0.1, g)
    snap = tr.snapshot(1.0).vehicle(4)
    assert snap.link.signing is SigningState.SIGNED
    assert snap.link.signed_frames == 7
    assert [t for _, t in snap.statustext] == [f"event {i}" for i in range(2, 7)]
    plain = f.Vehicle(4)
    plain.mav.seq = signed.mav.seq
    feed(tr, plain, f.heartbeat(), 1.1, g)
    assert tr.snapshot(1.2).vehicle(4).link.signing is SigningState.MIXED
    assert TelemetryTracker().snapshot(0).vehicles == ()


def test_that_sysid_filter_and_own_sysid_are_respected():
    tr, g = TelemetryTracker(sysids=[2]), f.Ground()
    for sysid in (1, 2, 3, 255):
        feed(tr, f.Vehicle(sysid), f.heartbeat(), 0.0, g)
    assert [v.sysid for v in tr.snapshot(0.1).vehicles] == [2]


def test_that_the_fence_state_comes_from_sys_status_fence_status_and_gf_action():
    from pymavlink.dialects.v20 import common as mavlink
    tr, v, g = TelemetryTracker(), f.Vehicle(1), f.Ground()
    feed(tr, v, f.heartbeat(), 0.0, g)
    bit = mavlink.MAV_SYS_STATUS_GEOFENCE

    def sys_status(present, health):
        return mavlink.MAVLink_sys_status_message(present, present, health, 0, 16200, -1, -1, 0, 0, 0, 0, 0, 0)
    feed(tr, v, sys_status(0, bit), 0.1, g)
    assert not tr.snapshot(0.1).vehicle(1).fence_enabled  # no fence: nothing to show
    feed(tr, v, sys_status(bit, bit), 0.2, g)
    feed(tr, v, mavlink.MAVLink_param_value_message(b"GF_ACTION", struct.unpack("<f", struct.pack("<i", 3))[0],
                                                    6, 40, 5), 0.3, g)
    snap = tr.snapshot(0.3).vehicle(1)
    assert (snap.fence_enabled, snap.fence_breached, snap.fence_action) == (True, False, 3)
    feed(tr, v, sys_status(bit, 0), 0.4, g)
    feed(tr, v, mavlink.MAVLink_fence_status_message(1, 2, 3, 4000, 1), 0.5, g)
    snap = tr.snapshot(0.5).vehicle(1)
    assert snap.fence_breached and snap.fence_breaches == 2

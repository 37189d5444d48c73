"""Telemetry streams: each message's default rate declared once, scheduled on wall time.

``STREAMS`` maps a message name to (default rate Hz, builder). A builder turns the vehicle
(``src``: its state, mode, home, motors, ... see ``Vehicle``) into a pymavlink message, or
None when it has nothing to say yet (no state). Each ground link has its own ``Scheduler``, as
each PX4 mavlink instance has its own streams: a link's *profile* (``mavreact.protocol.stream_rates.PROFILES``, PX4's ``-m``
modes) gives its default rates, and ``MAV_CMD_SET_MESSAGE_INTERVAL`` changes a rate on the link
it came in on (interval -1 stops it, 0 restores the profile's default), as PX4 applies it to the
instance that received it.
Timestamps ``time_boot_ms``/``time_usec`` are sim time, as PX4 SITL stamps them in lockstep.
"""
from __future__ import annotations

import heapq
import math

from pymavlink.dialects.v20 import common as mavlink

from mavreact.protocol import codec
from mavreact.protocol.modes import heartbeat_mode_fields
from mavreact.protocol.stream_rates import NORMAL_RATES, STREAM_MSG_ID, profile_rates
from mavreact.vehicle.link.fence_status import fence_status, geofence_bits
from mavreact.vehicle.link.imu_streams import BUILDERS as IMU_BUILDERS
from mavreact.vehicle.navigator.orbit import orbit_execution_status
from sitl.quaternion import to_euler

MAV_TYPE_QUADROTOR = 2
MAV_AUTOPILOT_PX4 = 12

# SYS_STATUS sensor bits PX4 reports for a multicopter in SITL
_SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
            | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
            | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)

# the bits the EKF's health decides (mavreact.estimation.health.EstimatorHealth.sensor_health_bits)
_EKF_SENSOR_BITS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                    | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_AHRS)

CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mavlink.MAV_PROTOCOL_CAPABILITY_FTP | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)


def heartbeat(src):
    base, custom = heartbeat_mode_fields(src.autopilot.mode, src.autopilot.armed)
    return mavlink.MAVLink_heartbeat_message(MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base, custom,
                                             src.system_status(), 3)


def sys_status(src):
    """The error fields are rates over the last second (``input_counters``): ``errors_comm``
    all bad input per second (``Vehicle.bad_frames``' rate), ``drop_rate_comm`` the share of
    ground datagrams dropped or unparsable (c%), ``errors_count1..4`` per second: unparsable
    ground frames, frames with unusable content, writes refused by signing, bad sim-link
    frames. The running totals go in ``NAMED_VALUE_INT`` (``input_totals``)."""
    from mavreact.vehicle.link.input_counters import drop_share_c_pct, u16
    fence_present, fence_enabled, fence_health = geofence_bits(src)
    health = (_SENSORS if src.sim_alive() else 0) | fence_health  # no state is no breach (MAVProxy)
    r = src.input_rate()
    battery = src.battery
    present = _SENSORS | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    if src.sim_alive() and battery.warning < 2:  # healthy above BAT_CRIT_THR
        health |= mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    voltage_mv = max(0, min(0xFFFE, int(round(battery.voltage_v * 1000))))
    current_ca = max(-1, min(32767, int(round(battery.current_a * 100))))
    remaining = max(0, min(100, int(round(battery.remaining * 100))))
    est_health = src.estimator.health
    if est_health is not None:  # on the EKF: the sensors' and the estimate's own health bits
        present |= mavlink.MAV_SYS_STATUS_AHRS
        alive = health & _SENSORS
        health = (health & ~_EKF_SENSOR_BITS) | (est_health.sensor_health_bits() if alive else 0)
        if not est_health.position_valid:
            health &= ~mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    # PX4 reports its pre-arm checks in the PREARM_CHECK bit (MAVSDK's ``health.is_armable``)
    present |= mavlink.MAV_SYS_STATUS_PREARM_CHECK
    check = src.autopilot.preflight_check
    if src.sim_alive() and (check is None or check() is None):
        health |= mavlink.MAV_SYS_STATUS_PREARM_CHECK
    return mavlink.MAVLink_sys_status_message(
        present | fence_present, present | fence_enabled, health, 0, voltage_mv, current_ca, remaining,
        drop_share_c_pct(r), u16(r.bad), u16(r.rx_bad), u16(r.rejected), u16(r.denied), u16(r.sim_bad), 0, 0, 0)


def input_totals(src):
    """``NAMED_VALUE_INT`` ``RX_BAD`` (all bad input so far) and ``RX_DROP`` (ground datagrams
    dropped unparsed so far): running totals that do not saturate."""
    from mavreact.vehicle.link.input_counters import i32
    t = src.input_totals()
    t_ms = codec.usec_to_ms_u32(src.state.time_usec) if src.state is not None else 0
    return [mavlink.MAVLink_named_value_int_message(t_ms, b"RX_BAD", i32(t.bad)),
            mavlink.MAVLink_named_value_int_message(t_ms, b"RX_DROP", i32(t.rx_dropped))]


def attitude(src):
    s = src.state
    if s is None:
        return None
    roll, pitch, yaw = to_euler(s.q)
    p, q, r = s.omega_b_rad_s
    return mavlink.MAVLink_attitude_message(codec.usec_to_ms_u32(s.time_usec), roll, pitch, yaw, p, q, r)


def attitude_quaternion(src):
    s = src.state
    if s is None:
        return None
    p, q, r = s.omega_b_rad_s
    return mavlink.MAVLink_attitude_quaternion_message(codec.usec_to_ms_u32(s.time_usec), *s.q, p, q, r, [0.0] * 4)


def local_position_ned(src):
    s = src.state
    if s is None:
        return None
    return mavlink.MAVLink_local_position_ned_message(codec.usec_to_ms_u32(s.time_usec), *s.pos_ned_m, *s.vel_ned_m_s)


def global_position_int(src):
    s = src.state
    if s is None:
        return None
    home_alt = src.home_alt_m()
    vn, ve, vd = s.vel_ned_m_s
    return mavlink.MAVLink_global_position_int_message(
        codec.usec_to_ms_u32(s.time_usec), codec.deg_to_e7(s.lat_deg), codec.deg_to_e7(s.lon_deg),
        codec.m_to_mm(s.alt_m), codec.m_to_mm(s.alt_m - home_alt),
        codec.m_s_to_cm_s(vn), codec.m_s_to_cm_s(ve), codec.m_s_to_cm_s(vd), codec.heading_cdeg(to_euler(s.q)[2]))


def gps_raw_int(src):
    s = src.state
    if s is None:
        return None
    vn, ve, _ = s.vel_ned_m_s
    speed = math.hypot(vn, ve)
    cog = codec.heading_cdeg(math.atan2(ve, vn)) if speed > 0.1 else codec.UINT16_MAX
    return mavlink.MAVLink_gps_raw_int_message(
        s.time_usec, 3, codec.deg_to_e7(s.lat_deg), codec.deg_to_e7(s.lon_deg), codec.m_to_mm(s.alt_m),
        100, 100, codec.m_s_to_cm_s_u16(speed), cog, 12)


def vfr_hud(src):
    s = src.state
    if s is None:
        return None
    vn, ve, vd = s.vel_ned_m_s
    speed = math.hypot(vn, ve)
    throttle = int(round(100.0 * sum(src.motors) / 4.0))
    return mavlink.MAVLink_vfr_hud_message(speed, speed, codec.heading_deg(to_euler(s.q)[2]), throttle, s.alt_m, -vd)


def home_position(src):
    home = src.home_geodetic()
    if home is None:
        return None
    x, y, z = src.autopilot.home_ned_m
    return mavlink.MAVLink_home_position_message(
        codec.deg_to_e7(home.lat_deg), codec.deg_to_e7(home.lon_deg), codec.m_to_mm(home.alt_m),
        x, y, z, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, src.state.time_usec if src.state is not None else 0)


def extended_sys_state(src):
    return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, int(src.autopilot.landed))


def servo_output_raw(src):
    s = src.state
    pwm = [codec.motor_to_pwm_us(u) for u in src.motors]
    t = codec.usec_to_u32(s.time_usec) if s is not None else 0
    aux = src.payload.servo_pwm()  # outputs 5..16 (payload.actuators)
    return mavlink.MAVLink_servo_output_raw_message(t, 0, *pwm, *aux)


def mission_current(src):
    fields = src.mission_current()
    if fields is None:
        return None
    return mavlink.MAVLink_mission_current_message(*fields)


def reactive_law(src):
    """What the law commands, for dashboards and reports: NAMED_VALUE_FLOAT ``RCT_T`` (N),
    ``RCT_TX``/``RCT_TY``/``RCT_TZ`` (N m) and ``RCT_ERR`` (||p_d - p||, m), sim-time stamped."""
    s, out, ref = src.state, src.control_output, src.reference
    if s is None:
        return None
    t_ms = codec.usec_to_ms_u32(s.time_usec)
    thrust, tx, ty, tz = out if out is not None else (0.0, 0.0, 0.0, 0.0)
    msgs = [mavlink.MAVLink_named_value_float_message(t_ms, name.encode(), float(v))
            for name, v in (("RCT_T", thrust), ("RCT_TX", tx), ("RCT_TY", ty), ("RCT_TZ", tz))]
    if ref is not None:
        err = math.dist(ref.pos_ned_m, s.pos_ned_m)
        msgs.append(mavlink.MAVLink_named_value_float_message(t_ms, b"RCT_ERR", err))
    return msgs


_TARGET_IGNORE_YAW = 0b110000000000  # type_mask: yaw and yaw rate not set


def position_target_local_ned(src):
    """The set-point the tracking law follows (p_d, ṗ_d, p̈_d), as PX4 reports its target."""
    s, ref = src.state, src.reference
    if s is None or ref is None:
        return None
    return mavlink.MAVLink_position_target_local_ned_message(
        codec.usec_to_ms_u32(s.time_usec), mavlink.MAV_FRAME_LOCAL_NED, _TARGET_IGNORE_YAW,
        *ref.pos_ned_m, *ref.vel_ned_m_s, *ref.acc_ned_m_s2, 0.0, 0.0)


def nav_controller_output(src):
    """Distance to the point the vehicle flies to (``wp_dist``, m): the current mission item's
    goal in mission mode, the reference position otherwise; bearing to it in degrees."""
    s, ref = src.state, src.reference
    if s is None or ref is None:
        return None
    goal = src.mission.goal_ned_m()
    goal = goal if goal is not None else ref.pos_ned_m
    dn, de, dd = (g - p for g, p in zip(goal, s.pos_ned_m))
    bearing = int(round(math.degrees(math.atan2(de, dn)))) if math.hypot(dn, de) > 0.1 else 0
    roll, pitch, _ = to_euler(s.q)
    return mavlink.MAVLink_nav_controller_output_message(
        math.degrees(roll), math.degrees(pitch), bearing, bearing,
        min(int(round(math.sqrt(dn * dn + de * de + dd * dd))), 65535), -dd, 0.0, 0.0)


def battery_status(src):
    """The simulated pack (``mavreact.vehicle.services.battery``): cell voltages, current, charge used,
    remaining, time remaining at the present current, charge state (PX4's warning levels)."""
    b = src.battery
    from mavreact.vehicle.services.battery import CHARGE_STATE
    p = src.params
    cells = int(p["BAT1_N_CELLS"])
    cell_mv = max(0, min(0xFFFE, int(round(b.voltage_v / cells * 1000))))
    voltages = [cell_mv if k < cells else 0xFFFF for k in range(10)]
    voltages_ext = [cell_mv if 10 + k < cells else 0 for k in range(4)]
    left_mah = b.remaining * p["BAT1_CAPACITY"]
    time_left_s = int(left_mah / (b.current_a * 1000.0) * 3600.0) if b.current_a > 0.01 else 0
    return mavlink.MAVLink_battery_status_message(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 0x7FFF, voltages,
        max(-1, min(32767, int(round(b.current_a * 100)))), int(round(b.discharged_mah)), int(round(b.energy_j / 100)),
        max(0, min(100, int(round(b.remaining * 100)))), time_left_s, CHARGE_STATE[b.warning], voltages_ext)


def autopilot_version(src):
    """Answered on request (MAV_CMD_REQUEST_MESSAGE / REQUEST_AUTOPILOT_CAPABILITIES)."""
    from mavreact import __version__
    major, minor, patch = (int(x) for x in (__version__.split(".") + ["0", "0"])[:3])
    sw = (major << 24) | (minor << 16) | (patch << 8) | 0xFF  # FIRMWARE_VERSION_TYPE_OFFICIAL
    return mavlink.MAVLink_autopilot_version_message(CAPABILITIES, sw, sw, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                     0, 0, src.sysid, [0] * 18)


def estimator_status(src):
    """ESTIMATOR_STATUS of the EKF (None when the vehicle flies on ground truth)."""
    health = src.estimator.health
    if health is None or src.state is None:
        return None
    from mavreact.estimation.health import estimator_status_message
    return estimator_status_message(src.state.time_usec, health)


def terrain_report(src):
    """TERRAIN_REPORT (as ArduPilot sends it, for QGroundControl's terrain display): the ground
    under the vehicle from ``--terrain`` (flat at home's altitude without one) and the height
    above it."""
    state, home = src.state, src.home_geodetic()
    if state is None or home is None:
        return None
    from mavreact.mission.geo import ground_amsl_m
    from mavreact.mission.items import FRAME_GLOBAL, MissionItem
    here = MissionItem(0, FRAME_GLOBAL, 16, x=codec.deg_to_e7(state.lat_deg), y=codec.deg_to_e7(state.lon_deg))
    terrain = src.terrain
    ground = ground_amsl_m(here, home, terrain)
    tiles = len(terrain.tiles) if terrain is not None else 0
    return mavlink.MAVLink_terrain_report_message(here.x, here.y, 30, ground, state.alt_m - ground, 0, tiles)


# name -> (default rate Hz, builder): the rates of the normal profile
# (``mavreact.protocol.stream_rates.NORMAL_RATES``, PX4 SITL's normal/onboard rates)
_BUILDERS = {
    "HEARTBEAT": heartbeat,
    "SYS_STATUS": sys_status,
    "FENCE_STATUS": fence_status,
    "ATTITUDE": attitude,
    "ATTITUDE_QUATERNION": attitude_quaternion,
    "LOCAL_POSITION_NED": local_position_ned,
    "GLOBAL_POSITION_INT": global_position_int,
    "GPS_RAW_INT": gps_raw_int,
    "VFR_HUD": vfr_hud,
    "HOME_POSITION": home_position,
    "EXTENDED_SYS_STATE": extended_sys_state,
    "SERVO_OUTPUT_RAW": servo_output_raw,
    "MISSION_CURRENT": mission_current,
    "NAMED_VALUE_FLOAT": reactive_law,
    "NAMED_VALUE_INT": input_totals,
    "POSITION_TARGET_LOCAL_NED": position_target_local_ned,
    "NAV_CONTROLLER_OUTPUT": nav_controller_output,
    "ESTIMATOR_STATUS": estimator_status,
    "ORBIT_EXECUTION_STATUS": orbit_execution_status,
    "BATTERY_STATUS": battery_status,
    "TERRAIN_REPORT": terrain_report,
}
_BUILDERS.update(IMU_BUILDERS)  # HIGHRES_IMU, SCALED_IMU, RAW_IMU (mavreact.vehicle.link.imu_streams)
STREAMS = {name: (NORMAL_RATES[name], builder) for name, builder in _BUILDERS.items()}

# messages a ground station may ask for once (MAV_CMD_REQUEST_MESSAGE)
ON_REQUEST = {name: builder for name, (_, builder) in STREAMS.items()}
ON_REQUEST["AUTOPILOT_VERSION"] = autopilot_version

MSG_ID = {**STREAM_MSG_ID, "AUTOPILOT_VERSION": mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION}
MSG_NAME = {v: k for k, v in MSG_ID.items()}


MAX_INTERVAL_US = codec.INT32_MAX  # MESSAGE_INTERVAL.interval_us is an int32 (35.8 min)



class Scheduler:
    """Wall-clock schedule of the streams of one link; ``due(now)`` yields the names to send now.

    ``rates``: the default rate of each stream (Hz) when they are not the streams' own (a
    profile, ``stream_rates.PROFILES``); a stream it does not name is off until asked for.

    The due times are kept in a heap (``next_s`` holds each stream's, the heap the same as
    (time, order, name) entries; an entry whose time is no longer its stream's is stale and
    skipped): ``due`` looks at the streams that are due and at no other, where it looked at
    every stream of the link on every tick. Streams due together come in their declared order."""

    def __init__(self, streams: dict = STREAMS, rates: dict | None = None, profile: str = "normal") -> None:
        self.streams = streams
        self.profile = profile
        self.rates = {name: (rates.get(name, 0.0) if rates is not None else rate)
                      for name, (rate, _) in streams.items()}
        self.interval_s = {name: self._default_s(name) for name in streams}
        self._order = {name: k for k, name in enumerate(streams)}
        # a stream that is off waits for ever (it has no entry in the heap)
        self.next_s = {name: 0.0 if iv != math.inf else math.inf for name, iv in self.interval_s.items()}
        self._heap: list = []
        self._rebuild()

    def _rebuild(self) -> None:
        order = self._order
        self._heap = [(t, order[n], n) for n, t in self.next_s.items() if t != math.inf]
        heapq.heapify(self._heap)

    def _set_next(self, name: str, t: float) -> None:
        self.next_s[name] = t
        if t != math.inf:
            heapq.heappush(self._heap, (t, self._order[name], name))

    @classmethod
    def for_profile(cls, profile: str) -> Scheduler:
        """The schedule of the vehicle's streams under ``profile`` (``stream_rates.PROFILES``)."""
        return cls(STREAMS, profile_rates(profile), profile)

    def _default_s(self, name: str) -> float:
        rate = self.rates[name]
        return 1.0 / rate if rate > 0 else math.inf  # 0 Hz: off until asked for

    def default_interval_us(self, name: str) -> float:
        return self._default_s(name) * 1e6

    def set_interval(self, name: str, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 disable, 0 default, > 0 microseconds, at least
        1 ms and at most ``MAX_INTERVAL_US`` (the longest MESSAGE_INTERVAL can report)."""
        if name not in self.streams:
            return False
        if interval_us < 0:
            self.interval_s[name] = math.inf
        elif interval_us == 0:
            self.interval_s[name] = self._default_s(name)
        else:
            self.interval_s[name] = min(max(interval_us, 1e3), MAX_INTERVAL_US) * 1e-6
        self._set_next(name, 0.0 if self.interval_s[name] != math.inf else math.inf)
        return True

    def send_soon(self, name: str) -> None:
        """Make ``name`` due now (unless disabled): one extra send; the regular ones keep their phase."""
        if name in self.next_s and not math.isinf(self.interval_s[name]):
            self._set_next(name, 0.0)

    def interval_us(self, name: str) -> int:
        iv = self.interval_s.get(name, math.inf)
        return -1 if math.isinf(iv) else int(round(iv * 1e6))

    def _advance(self, name: str, t: float, now_s: float) -> float:
        iv = self.interval_s[name]
        # keep the phase, but never send a burst to catch up
        return max(t + iv, now_s) if now_s - t < iv else now_s + iv

    def due(self, now_s: float) -> list[str]:
        next_s = self.next_s
        heap = self._heap
        out: list[str] = []
        while heap and heap[0][0] <= now_s:
            t, _, name = heapq.heappop(heap)
            if next_s[name] != t or name in out:
                continue  # stale: the stream was rescheduled since
            next_s[name] = self._advance(name, t, now_s)
            out.append(name)
        for name in out:
            heapq.heappush(heap, (next_s[name], self._order[name], name))
        if len(out) > 1:
            order = self._order
            out.sort(key=order.__getitem__)
        return out

    def next_deadline(self) -> float:
        heap, next_s = self._heap, self.next_s
        while heap and next_s[heap[0][2]] != heap[0][0]:
            heapq.heappop(heap)  # stale
        return heap[0][0] if heap else math.inf  # a stream that is off waits at inf

"""``TelemetryTracker``: consumes pymavlink messages with their wall time, produces snapshots.

Feeding is cheap (a dispatch on the message type, a few assignments) so that every message
of a fleet can go through it; ``snapshot(wall_s)`` does the rest (rates, ages, copies) and is
meant to be called at the display rate, not per message.

MAVLink integer scalings (degE7, mm, cm/s, µs PWM) are undone here, at the boundary.
Tracking error and commanded wrench come from the vehicle's ``NAMED_VALUE_FLOAT`` values
``RCT_ERR`` (m), ``RCT_T`` (N), ``RCT_TX``/``RCT_TY``/``RCT_TZ`` (N m); without ``RCT_ERR``
the error is the distance between ``LOCAL_POSITION_NED`` and ``POSITION_TARGET_LOCAL_NED``.
"""
from __future__ import annotations

import collections
import math
import struct
from collections.abc import Iterable, Sequence
from typing import Any

from mavreact.contract import GCS_SYSID, is_vehicle_heartbeat
from sitl.units import e7_to_deg, mm_to_m

from .px4_modes import is_armed, px4_mode_name, system_status_name
from .snapshot import (
    DEFAULT_ALPHA_NM,
    DEFAULT_K_OMEGA,
    ERR_WINDOW_S,
    LINK_LOST_S,
    LinkSnapshot,
    SigningState,
    TelemetrySnapshot,
    VehicleSnapshot,
)

RATE_WINDOW_S = 2.0  # message rates are counted over this many wall seconds
RTF_WINDOW_S = 3.0  # real-time factor: sim seconds over wall seconds across this window
COPY_WINDOW = 128  # frames remembered to drop their copies (one vehicle heard on two links); < 256, a sequence number's cycle
STATUSTEXT_KEPT = 5
PARAM_RETRY_S = 2.0
PARAMS_WANTED = ("RCT_ALPHA", "RCT_KW")
INERTIA_PARAMS = ("RCT_JXX", "RCT_JYY", "RCT_JZZ")  # the inertia the feed-forward law's rate bound uses
# asked a few times only: not every vehicle has them
PARAMS_OPTIONAL = ("GF_ACTION", "RCT_CTRL", "RCT_FF_WMAX", "RCT_FF_TMAX") + INERTIA_PARAMS
OPTIONAL_TRIES = 3
GEOFENCE_BIT = 1 << 20  # MAV_SYS_STATUS_GEOFENCE
GPS_BIT = 1 << 5  # MAV_SYS_STATUS_SENSOR_GPS
MAVLINK_IFLAG_SIGNED = 0x01
PWM_MIN_US, PWM_MAX_US = 1000.0, 2000.0


def pwm_to_unit(pwm_us: float) -> float:
    """SERVO_OUTPUT_RAW microseconds (1000-2000) to a motor command in [0, 1]."""
    return min(1.0, max(0.0, (pwm_us - PWM_MIN_US) / (PWM_MAX_US - PWM_MIN_US)))


class _Vehicle:
    """Mutable per-vehicle state; only the tracker touches it."""

    def __init__(self, sysid: int) -> None:
        self.sysid = sysid
        self.crash: str | None = None  # the simulator's "crash: ..." STATUSTEXT, once heard
        self.mode = "?"
        self.armed = False
        self.system_status = "?"
        self.hb_wall: float | None = None
        self.sim_s: float | None = None
        self.rtf_samples: collections.deque = collections.deque()
        self.pos: tuple[float, float, float] | None = None
        self.vel: tuple[float, float, float] | None = None
        self.geo: tuple[float, float, float, float] | None = None  # lat, lon, amsl, rel
        self.att: tuple[float, float, float] | None = None
        self.rate: float | None = None
        self.params: dict[str, float] = {}
        self.param_asked: dict[str, float] = {}
        self.param_tries: dict[str, int] = {}
        self.fence: tuple[bool, bool] = (False, False)  # (enabled, breached) from SYS_STATUS
        self.fence_breaches: int | None = None
        self.estimator: tuple | None = None  # ESTIMATOR_STATUS (flags, vel, pos_h, pos_v, mag ratios, eph m)
        self.gps_ok: bool | None = None  # SYS_STATUS GPS health, when the bit is present
        self.named: dict[str, float] = {}
        self.motors: tuple[float, ...] | None = None
        self.mission_seq: int | None = None
        self.mission_total: int | None = None
        self.wp_dist: float | None = None
        self.waypoints: Sequence[tuple[float, float, float] | None] = ()
        self.target: tuple[float, float, float] | None = None
        self.err: float | None = None
        self.err_hist: collections.deque = collections.deque()
        self.statustext: collections.deque = collections.deque(maxlen=STATUSTEXT_KEPT)
        self.statustext_parts: dict[int, dict[int, str]] = {}  # long texts being reassembled, by id
        self.frames = 0
        self.lost = 0
        self.signed = 0
        self.last_seq: dict[int, int] = {}
        self.recent: collections.deque = collections.deque()  # the last frames' bytes, to drop their copies
        self.recent_set: set[bytes] = set()
        self.arrivals: dict[str, collections.deque] = {}
        self.first_wall: float | None = None
        self.last_wall: float | None = None


class TelemetryTracker:
    """Telemetry of every vehicle heard from (by sysid), built from pymavlink messages.

    ``sysids``: only these vehicles (None: all); ``own_sysid``: our own system id, ignored.
    """

    def __init__(self, sysids: Iterable[int] | None = None, own_sysid: int = GCS_SYSID) -> None:
        self._only = frozenset(sysids) if sysids is not None else None
        self._own = own_sysid
        self._vehicles: dict[int, _Vehicle] = {}
        self.ignored: set[int] = set()  # vehicles heard but left out by ``sysids`` (a wrong --sysid?)
        self._handlers = {
            "HEARTBEAT": self._heartbeat,
            "ATTITUDE": self._attitude,
            "LOCAL_POSITION_NED": self._local_position,
            "GLOBAL_POSITION_INT": self._global_position,
            "SERVO_OUTPUT_RAW": self._servo,
            "MISSION_CURRENT": self._mission_current,
            "NAV_CONTROLLER_OUTPUT": self._nav_controller,
            "POSITION_TARGET_LOCAL_NED": self._position_target,
            "NAMED_VALUE_FLOAT": self._named_value,
            "PARAM_VALUE": self._param_value,
            "STATUSTEXT": self._statustext,
            "SYS_STATUS": self._sys_status,
            "FENCE_STATUS": self._fence_status,
            "ESTIMATOR_STATUS": self._estimator_status,
        }

    # ---- input -------------------------------------------------------------------------
    def feed(self, msg: Any, wall_s: float) -> None:
        """Take one pymavlink message received at wall time ``wall_s`` (s)."""
        sysid = msg.get_srcSystem()
        if sysid == self._own or sysid == 0:
            return
        if self._only is not None and sysid not in self._only:
            if msg.get_type() == "HEARTBEAT" and is_vehicle_heartbeat(msg):
                self.ignored.add(sysid)
            return
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            return
        if mtype == "HEARTBEAT" and not is_vehicle_heartbeat(msg):
            return  # another ground station or a non-autopilot component
        v = self._vehicles.get(sysid)
        if v is None:
            v = self._vehicles[sysid] = _Vehicle(sysid)
        if not self._count(v, msg, mtype, wall_s):
            return  # a copy of a frame already taken (the vehicle heard on two links)
        handler = self._handlers.get(mtype)
        if handler is not None:
            handler(v, msg, wall_s)

    def set_mission(self, sysid: int, waypoints_ned_m: Sequence[tuple[float, float, float] | None]) -> None:
        """The positions (NED m) of the mission items by sequence number, None for items
        without one; used for the distance to the next item when the vehicle sends no
        ``NAV_CONTROLLER_OUTPUT``."""
        self._vehicle(sysid).waypoints = tuple(waypoints_ned_m)

    def params_to_request(self, wall_s: float) -> list[tuple[int, str]]:
        """(sysid, parameter name) pairs to ask for with PARAM_REQUEST_READ now: the paper's
        bounds alpha and k_omega, once per vehicle, retried every few seconds until answered."""
        out = []
        for v in self._vehicles.values():
            if v.hb_wall is None:
                continue
            for name in PARAMS_WANTED + PARAMS_OPTIONAL:
                if name not in v.params and wall_s - v.param_asked.get(name, -math.inf) >= PARAM_RETRY_S:
                    if name in PARAMS_OPTIONAL and v.param_tries.get(name, 0) >= OPTIONAL_TRIES:
                        continue
                    v.param_asked[name] = wall_s
                    v.param_tries[name] = v.param_tries.get(name, 0) + 1
                    out.append((v.sysid, name))
        return out

    def forget(self, sysid: int) -> None:
        """Drop vehicle ``sysid`` (it left: e.g. its bus liveliness token is gone); it comes
        back as new with its next message."""
        self._vehicles.pop(sysid, None)

    @property
    def sysids(self) -> list[int]:
        return sorted(self._vehicles)

    @property
    def wanted(self) -> tuple[int, ...]:
        """The sysids the view is limited to (empty: all)."""
        return tuple(sorted(self._only or ()))

    def waiting_text(self) -> str:
        """What the view says while no vehicle it shows has been heard."""
        if self._only is None:
            return "waiting for a vehicle heartbeat ..."
        want = ", ".join(map(str, sorted(self._only)))
        if self.ignored:
            return (f"waiting for sysid {want} (heard sysid {', '.join(map(str, sorted(self.ignored)))}: "
                    "check --sysid) ...")
        return f"waiting for a heartbeat from sysid {want} ..."

    # ---- output ------------------------------------------------------------------------
    def snapshot(self, wall_s: float, sysids: Iterable[int] | None = None) -> TelemetrySnapshot:
        """Every vehicle's telemetry (or of ``sysids`` only: those on screen) as of wall time
        ``wall_s`` (s)."""
        chosen = sorted(self._vehicles) if sysids is None else sorted(s for s in sysids if s in self._vehicles)
        return TelemetrySnapshot(wall_s, tuple(self._vehicle_snapshot(self._vehicles[s], wall_s) for s in chosen))

    def skip(self, sysid: int, compid: int, seq: int, wall_s: float) -> None:
        """A frame of a vehicle off screen, left undecoded (the dashboard decodes what it draws):
        its sequence number still counts (a gap is loss, as when decoded) and the link stays
        alive; nothing else of it is taken."""
        v = self._vehicles.get(sysid)
        if v is None:
            return  # known only from its first decoded heartbeat
        last = v.last_seq.get(compid)
        gap = None if last is None else (seq - last) % 256
        if gap is None or 0 < gap <= 128:
            v.lost += gap - 1 if gap else 0
            v.last_seq[compid] = seq
        v.last_wall = wall_s
        v.frames += 1

    def _vehicle_snapshot(self, v: _Vehicle, wall_s: float) -> VehicleSnapshot:
        alpha = v.params.get("RCT_ALPHA", DEFAULT_ALPHA_NM)
        k_omega = v.params.get("RCT_KW", DEFAULT_K_OMEGA)
        named = v.named
        torque = None
        if "RCT_TX" in named and "RCT_TY" in named and "RCT_TZ" in named:
            torque = (named["RCT_TX"], named["RCT_TY"], named["RCT_TZ"])
        speed = math.sqrt(sum(c * c for c in v.vel)) if v.vel is not None else None
        dist, eta = self._to_next(v, speed)
        lat, lon, amsl, rel = v.geo if v.geo is not None else (None, None, None, None)
        return VehicleSnapshot(
            sysid=v.sysid, mode=v.mode, armed=v.armed, system_status=v.system_status,
            sim_time_s=v.sim_s, rtf=_rtf(v.rtf_samples, wall_s), pos_ned_m=v.pos,
            lat_deg=lat, lon_deg=lon, alt_amsl_m=amsl, rel_alt_m=rel, speed_m_s=speed,
            attitude_deg=v.att, rate_rad_s=v.rate, alpha_nm=alpha, k_omega=k_omega,
            params_from_vehicle=all(n in v.params for n in PARAMS_WANTED),
            thrust_n=named.get("RCT_T"), torque_nm=torque, motors=v.motors,
            mission_seq=v.mission_seq, mission_total=v.mission_total,
            dist_to_next_m=dist, time_to_next_s=eta, err_m=v.err,
            err_history=tuple(v.err_hist), statustext=tuple(v.statustext), crash=v.crash,
            link=self._link_snapshot(v, wall_s), fence_enabled=v.fence[0], fence_breached=v.fence[1],
            fence_breaches=v.fence_breaches, estimator=v.estimator, gps_ok=v.gps_ok,
            fence_action=int(v.params["GF_ACTION"]) if "GF_ACTION" in v.params else None,
            controller=int(v.params["RCT_CTRL"]) if "RCT_CTRL" in v.params else None,
            ff_rate_max_rad_s=v.params.get("RCT_FF_WMAX"), ff_torque_max_nm=v.params.get("RCT_FF_TMAX"),
            ff_inertia_kg_m2=tuple(v.params[n] for n in INERTIA_PARAMS) if all(
                v.params.get(n, 0.0) > 0.0 for n in INERTIA_PARAMS) else None)

    def _link_snapshot(self, v: _Vehicle, wall_s: float) -> LinkSnapshot:
        horizon = wall_s - RATE_WINDOW_S
        # a vehicle heard for less than the window is rated over the time it has been heard
        window = min(RATE_WINDOW_S, max(0.5, wall_s - (v.first_wall if v.first_wall is not None else wall_s)))
        rates = []
        for name, times in v.arrivals.items():
            while times and times[0] < horizon:
                times.popleft()
            if times:
                rates.append((name, len(times) / window))
        rates.sort(key=lambda r: (-r[1], r[0]))
        age = wall_s - v.hb_wall if v.hb_wall is not None else None
        if v.signed == 0:
            signing = SigningState.UNSIGNED
        elif v.signed == v.frames:
            signing = SigningState.SIGNED
        else:
            signing = SigningState.MIXED
        return LinkSnapshot(frames=v.frames, lost=v.lost, rate_hz=sum(r for _, r in rates),
                            rates_hz=tuple(rates), heartbeat_age_s=age,
                            lost_link=age is None or age > LINK_LOST_S,
                            signing=signing, signed_frames=v.signed)

    @staticmethod
    def _to_next(v: _Vehicle, speed: float | None) -> tuple[float | None, float | None]:
        seq = v.mission_seq
        wp = v.waypoints[seq] if seq is not None and 0 <= seq < len(v.waypoints) else None
        if wp is not None and v.pos is not None:
            d = tuple(w - p for w, p in zip(wp, v.pos))
            dist = math.sqrt(sum(c * c for c in d))
            closing = sum(a * b for a, b in zip(d, v.vel)) / dist if v.vel is not None and dist > 1e-6 else 0.0
            return dist, (dist / closing if closing > 0.1 else None)
        if v.wp_dist is not None:
            return v.wp_dist, (v.wp_dist / speed if speed is not None and speed > 0.1 else None)
        return None, None

    def _vehicle(self, sysid: int) -> _Vehicle:
        v = self._vehicles.get(sysid)
        if v is None:
            v = self._vehicles[sysid] = _Vehicle(sysid)
        return v

    # ---- per-message handlers ----------------------------------------------------------
    @staticmethod
    def _count(v: _Vehicle, msg: Any, mtype: str, wall_s: float) -> bool:
        """Count one frame; False for a copy of one of the last ``COPY_WINDOW`` frames (the same
        bytes: the vehicle heard on two links), neither counted nor lost. A frame behind the last
        one (late, reordered) is taken but counts no loss."""
        if v.last_wall is not None and wall_s - v.last_wall > LINK_LOST_S:
            # the vehicle comes back after an outage (perhaps restarted): start the sequence,
            # rate and clock bookkeeping afresh so the outage is not counted as lost frames
            v.last_seq.clear()
            v.recent.clear()
            v.recent_set.clear()
            v.rtf_samples.clear()
            v.first_wall = None
        header = msg.get_header()
        if header is not None:
            comp, seq = msg.get_srcComponent(), msg.get_seq()
            buf = msg.get_msgbuf()
            frame = bytes(buf) if buf is not None else None  # a copy is the same bytes (its sequence number included)
            if frame is not None:
                if frame in v.recent_set:
                    return False
                v.recent.append(frame)
                v.recent_set.add(frame)
                if len(v.recent) > COPY_WINDOW:
                    v.recent_set.discard(v.recent.popleft())
            last = v.last_seq.get(comp)
            gap = None if last is None else (seq - last) % 256
            if gap is None or 0 < gap <= 128:  # ahead: the frames skipped are lost
                v.lost += gap - 1 if gap else 0
                v.last_seq[comp] = seq
        v.last_wall = wall_s
        v.frames += 1
        if v.first_wall is None:
            v.first_wall = wall_s
        times = v.arrivals.get(mtype)
        if times is None:
            times = v.arrivals[mtype] = collections.deque()
        times.append(wall_s)
        if header is not None and header.incompat_flags & MAVLINK_IFLAG_SIGNED:
            v.signed += 1
        return True

    @staticmethod
    def _sys_status(v: _Vehicle, msg: Any, wall_s: float) -> None:
        on = bool(msg.onboard_control_sensors_present & msg.onboard_control_sensors_enabled & GEOFENCE_BIT)
        v.fence = (on, on and not msg.onboard_control_sensors_health & GEOFENCE_BIT)
        if msg.onboard_control_sensors_present & GPS_BIT:
            v.gps_ok = bool(msg.onboard_control_sensors_health & GPS_BIT)

    @staticmethod
    def _estimator_status(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.estimator = (int(msg.flags), msg.vel_ratio, msg.pos_horiz_ratio, msg.pos_vert_ratio, msg.mag_ratio,
                       msg.pos_horiz_accuracy)

    @staticmethod
    def _fence_status(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.fence_breaches = int(msg.breach_count)

    @staticmethod
    def _heartbeat(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.hb_wall = wall_s
        v.mode = px4_mode_name(msg.base_mode, msg.custom_mode)
        v.armed = is_armed(msg.base_mode)
        v.system_status = system_status_name(msg.system_status)

    @staticmethod
    def _sim_time(v: _Vehicle, sim_s: float, wall_s: float) -> None:
        if v.sim_s is not None and sim_s < v.sim_s - 1.0:  # the vehicle restarted
            v.rtf_samples.clear()
            v.err_hist.clear()
        v.sim_s = sim_s
        samples = v.rtf_samples
        if not samples or wall_s - samples[-1][0] >= 0.1:
            samples.append((wall_s, sim_s))
            while wall_s - samples[0][0] > RTF_WINDOW_S:
                samples.popleft()

    def _attitude(self, v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.att = (math.degrees(msg.roll), math.degrees(msg.pitch), math.degrees(msg.yaw))
        v.rate = math.sqrt(msg.rollspeed ** 2 + msg.pitchspeed ** 2 + msg.yawspeed ** 2)
        self._sim_time(v, msg.time_boot_ms * 1e-3, wall_s)

    def _local_position(self, v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.pos = (msg.x, msg.y, msg.z)
        v.vel = (msg.vx, msg.vy, msg.vz)
        self._sim_time(v, msg.time_boot_ms * 1e-3, wall_s)
        if v.target is not None and "RCT_ERR" not in v.named:
            err = math.sqrt(sum((a - b) ** 2 for a, b in zip(v.pos, v.target)))
            _push_err(v, v.sim_s, err)

    @staticmethod
    def _global_position(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.geo = (e7_to_deg(msg.lat), e7_to_deg(msg.lon), mm_to_m(msg.alt), mm_to_m(msg.relative_alt))

    @staticmethod
    def _servo(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.motors = (pwm_to_unit(msg.servo1_raw), pwm_to_unit(msg.servo2_raw),
                    pwm_to_unit(msg.servo3_raw), pwm_to_unit(msg.servo4_raw))

    @staticmethod
    def _mission_current(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.mission_seq = msg.seq
        total = getattr(msg, "total", 0)
        v.mission_total = total if total not in (0, 0xFFFF) else None

    @staticmethod
    def _nav_controller(v: _Vehicle, msg: Any, wall_s: float) -> None:
        v.wp_dist = float(msg.wp_dist)

    @staticmethod
    def _position_target(v: _Vehicle, msg: Any, wall_s: float) -> None:
        if not msg.type_mask & 0b111:  # position fields in use
            v.target = (msg.x, msg.y, msg.z)

    def _named_value(self, v: _Vehicle, msg: Any, wall_s: float) -> None:
        name = msg.name.rstrip("\x00") if isinstance(msg.name, str) else msg.name.decode(errors="replace")
        v.named[name] = msg.value
        if name == "RCT_ERR":
            sim_s = msg.time_boot_ms * 1e-3
            self._sim_time(v, sim_s, wall_s)
            _push_err(v, sim_s, msg.value)

    @staticmethod
    def _param_value(v: _Vehicle, msg: Any, wall_s: float) -> None:
        name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
        if name in PARAMS_WANTED and math.isfinite(msg.param_value) and msg.param_value > 0:
            v.params[name] = float(msg.param_value)
        elif name in PARAMS_OPTIONAL:  # integers, sent byte-wise as PX4 does (MAV_PARAM_TYPE_INT32 = 6)
            value = msg.param_value
            if getattr(msg, "param_type", 9) == 6:
                value = struct.unpack("<i", struct.pack("<f", value))[0]
            if math.isfinite(value):
                v.params[name] = float(value)

    @staticmethod
    def _statustext(v: _Vehicle, msg: Any, wall_s: float) -> None:
        from mavreact.protocol.statustext import reassemble
        text = reassemble(v.statustext_parts, msg)  # a long text (MAVLink 2): one line once its last chunk is in
        if text is not None:
            v.statustext.append((int(msg.severity), text))
            if v.crash is None and text.startswith("crash:"):  # the simulator's ground impact (sitl.motor_faults)
                v.crash = text


def _push_err(v: _Vehicle, sim_s: float | None, err_m: float) -> None:
    v.err = err_m
    if sim_s is None or not math.isfinite(err_m):
        return
    hist = v.err_hist
    if hist and sim_s < hist[-1][0]:
        hist.clear()
    hist.append((sim_s, err_m))
    while sim_s - hist[0][0] > ERR_WINDOW_S:
        hist.popleft()


def _rtf(samples: collections.deque, wall_s: float) -> float | None:
    """Sim seconds per wall second over the recent samples; None when too few or stale."""
    if len(samples) < 2:
        return None
    (w0, s0), (w1, s1) = samples[0], samples[-1]
    if w1 - w0 < 0.5 or wall_s - w1 > LINK_LOST_S:
        return None
    return (s1 - s0) / (w1 - w0)

"""The sim link's codec boundary: lean MAVLink 2 framing of the four simulator messages.

The simulator sends ``HIL_SENSOR``, ``HIL_GPS`` and ``HIL_STATE_QUATERNION`` and reads
``HIL_ACTUATOR_CONTROLS``; everything else on the link is skipped. Both ends use it: the
simulator (``Encoder`` of the state, ``ControlsReader``) and the controller (``StateReader``,
``Encoder.hil_actuator_controls``). Frames are the exact
bytes pymavlink (``pymavlink.dialects.v20.common``) produces (MAVLink 2, trailing zero
payload bytes truncated, X.25 CRC with the message's CRC_EXTRA), written here with one
``struct`` and one CRC per message because the lockstep loop pays for every microsecond.
Unit tests check both directions against pymavlink.

This module is also where the simulator's SI values become MAVLink's integer scalings, through
``sitl.units`` (degE7, mm, cm/s) and ``G_PER_MG`` (mG): nothing else in ``sitl`` applies them.

Part of sitl's client API (``sitl.CLIENT_API``): the sim link's protocol.
"""
from __future__ import annotations

import math
import struct
from typing import NamedTuple

from .contract import MAV_AUTOPILOT_INVALID
from .units import INT16_MAX, INT16_MIN, geodetic_to_e7_e7_mm, m_s_to_cm_s_3, saturate_int

try:  # pymavlink depends on fastcrc; keep a pure-Python fallback for robustness
    from fastcrc.crc16 import mcrf4xx as _crc
except ImportError:  # pragma: no cover - exercised only without fastcrc
    def _crc(data, initial=0xFFFF):
        crc = initial
        for b in data:
            tmp = b ^ (crc & 0xFF)
            tmp = (tmp ^ (tmp << 4)) & 0xFF
            crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
        return crc

STX_V2 = 0xFD
HEADER_LEN = 10  # STX .. msgid
SIGNATURE_LEN = 13
INCOMPAT_SIGNED = 0x01

MSG_ID_HIL_ACTUATOR_CONTROLS = 93
# HIL_ACTUATOR_CONTROLS controls[] beyond the four motors that the simulator acts on (the sim
# link's contract, both ends): controls[10] (output 11) > 0.5 opens the drag canopy (sitl.canopy);
CANOPY_CONTROL_INDEX = 10
# controls[8] (output 9, the gripper) > 0.5 releases the payload the gripper holds (--payload-kg)
GRIPPER_CONTROL_INDEX = 8
MSG_ID_HIL_SENSOR = 107
MSG_ID_HIL_GPS = 113
MSG_ID_HIL_STATE_QUATERNION = 115
MSG_ID_ODOMETRY = 331
# The sim link's commands (the simulator applies what only the plant can: MAV_CMD_INJECT_FAILURE
# of a motor), their answers, and the simulator's own texts (a crash): COMMAND_LONG controller ->
# simulator, COMMAND_ACK and STATUSTEXT simulator -> controller.
MSG_ID_COMMAND_LONG = 76
MSG_ID_COMMAND_ACK = 77
MSG_ID_STATUSTEXT = 253
MSG_ID_PARAM_SET = 23  # controller -> simulator: the simulator's own parameters (SIM_WIND_*)
# simulator -> controller while the simulator is held by its sim-time gate (``sitl.gate``): no
# state comes, and the heartbeat says the simulator is there
MSG_ID_HEARTBEAT = 0
CRC_EXTRA = {0: 50, 23: 168, 76: 152, 77: 143, 93: 47, 107: 108, 113: 124, 115: 4, 253: 83, 331: 91}
_EXTRA_BYTES = {k: bytes((v,)) for k, v in CRC_EXTRA.items()}
MAV_FRAME_LOCAL_NED = 1

_HEADER_AFTER_STX = struct.Struct("<BBBBBBHB")  # len, incompat, compat, seq, sysid, compid, msgid (24 bits)
_HIL_SENSOR = struct.Struct("<QfffffffffffffIB")
_HIL_GPS = struct.Struct("<QiiiHHHhhhHBBBH")
_HIL_STATE_QUATERNION = struct.Struct("<QfffffffiiihhhHHhhh")
_HIL_ACTUATOR_CONTROLS = struct.Struct("<QQ16fB")
_ODOMETRY = struct.Struct("<Qfff4fffffff21f21fBBBBb")
# HIL_ACTUATOR_CONTROLS with controls[4..15] = 0.0 (all-zero bytes), and its header after the STX
_CONTROLS4 = struct.Struct("<QQ4f48xB")
_CONTROLS_HEAD = struct.Struct("<B2xBBBHx")  # len, (incompat, compat), seq, sysid, compid, msgid 24 bits
_CRC = struct.Struct("<H")
# The simulator's hot frames whole, as ``Encoder.frame`` makes them, in one pack and one CRC: the
# header after the STX (its payload length fixed), the payload as truncated, and the CRC_EXTRA
# byte the CRC covers (the frame keeps all but that byte, then the CRC). HIL_SENSOR with
# FIELDS_IMU_MAG_BARO: the id (0) and fields_updated's two zero high bytes truncated, 62 bytes.
_HIL_SENSOR_FRAME = struct.Struct("<BBBBBBHBQfffffffffffffHB")
_HIL_SENSOR_FRAME_LEN = _HIL_SENSOR_FRAME.size - HEADER_LEN  # 62: 9 header bytes after the STX, CRC_EXTRA
# HIL_GPS with satellites > 0: the id and yaw (0) truncated, 36 bytes
_HIL_GPS_FRAME = struct.Struct("<BBBBBBHBQiiiHHHhhhHBBB")
_HIL_GPS_FRAME_LEN = _HIL_GPS_FRAME.size - HEADER_LEN
# HIL_STATE_QUATERNION whole (64 bytes): taken when its last byte (zacc's high byte) is not zero
_HIL_STATE_QUATERNION_FRAME = struct.Struct("<BBBBBBHBQfffffffiiihhhHHhhhB")
_HIL_STATE_QUATERNION_FRAME_LEN = _HIL_STATE_QUATERNION.size
_EXTRA_HIL_SENSOR = CRC_EXTRA[MSG_ID_HIL_SENSOR]
_EXTRA_HIL_GPS = CRC_EXTRA[MSG_ID_HIL_GPS]
_EXTRA_HIL_STATE_QUATERNION = CRC_EXTRA[MSG_ID_HIL_STATE_QUATERNION]
_COMMAND_LONG = struct.Struct("<7fHBBB")
_COMMAND_ACK = struct.Struct("<HBBiBB")
_STATUSTEXT = struct.Struct("<B50sHB")
_PARAM_SET = struct.Struct("<fBB16sB")
_HEARTBEAT = struct.Struct("<IBBBBB")  # custom_mode, type, autopilot, base_mode, system_status, mavlink_version
MAV_TYPE_GENERIC, MAV_STATE_STANDBY = 0, 3
MAV_PARAM_TYPE_REAL32 = 9
STATUSTEXT_LEN = 50
_NO_COVARIANCE = (float("nan"),) + (0.0,) * 20  # first element NaN: covariance unknown

# HIL_SENSOR_UPDATED_FLAGS: accel, gyro, mag (bits 0-8), abs pressure, pressure alt, temperature.
FIELDS_IMU_MAG_BARO = 0x1FF | 0x200 | 0x800 | 0x1000
GPS_FIX_3D = 3
MAV_MODE_FLAG_SAFETY_ARMED = 128
G_PER_MG = 9.80665e-3  # 1 mG in m/s^2 (standard gravity)


class Controls(NamedTuple):
    """A decoded ``HIL_ACTUATOR_CONTROLS``: sim time it answers (µs), 16 controls, mode, flags."""

    time_usec: int
    controls: tuple
    mode: int
    flags: int


class CommandLong(NamedTuple):
    """A decoded ``COMMAND_LONG`` on the sim link."""

    params: tuple
    command: int
    target_system: int
    target_component: int
    confirmation: int

    def get_type(self) -> str:
        return "COMMAND_LONG"


class ParamSet(NamedTuple):
    """A decoded ``PARAM_SET`` on the sim link (a REAL32 value: the simulator's parameters are)."""

    name: str
    value: float

    def get_type(self) -> str:
        return "PARAM_SET"


class CommandAck(NamedTuple):
    command: int
    result: int
    progress: int
    result_param2: int
    target_system: int
    target_component: int

    def get_type(self) -> str:
        return "COMMAND_ACK"


class Heartbeat(NamedTuple):
    """The simulator's HEARTBEAT on the sim link: sent only while its gate holds it."""
    system_status: int

    def get_type(self) -> str:
        return "HEARTBEAT"


class StatusText(NamedTuple):
    severity: int
    text: str

    def get_type(self) -> str:
        return "STATUSTEXT"


class HilStateQuaternion(NamedTuple):
    """A decoded ``HIL_STATE_QUATERNION``, field names and values as pymavlink's (integers in
    MAVLink's scalings: degE7, mm, cm/s, mG; ``attitude_quaternion`` a 4-tuple)."""

    time_usec: int
    attitude_quaternion: tuple
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    lat: int
    lon: int
    alt: int
    vx: int
    vy: int
    vz: int
    ind_airspeed: int
    true_airspeed: int
    xacc: int
    yacc: int
    zacc: int

    def get_type(self) -> str:
        return "HIL_STATE_QUATERNION"


class HilSensor(NamedTuple):
    """A decoded ``HIL_SENSOR``, field names and values as pymavlink's (already SI: m/s², rad/s,
    gauss, hPa, m, °C; ``mavreact.vehicle.simlink.sensors`` turns it into a typed sample)."""

    time_usec: int
    xacc: float
    yacc: float
    zacc: float
    xgyro: float
    ygyro: float
    zgyro: float
    xmag: float
    ymag: float
    zmag: float
    abs_pressure: float
    diff_pressure: float
    pressure_alt: float
    temperature: float
    fields_updated: int
    id: int

    def get_type(self) -> str:
        return "HIL_SENSOR"


class HilGps(NamedTuple):
    """A decoded ``HIL_GPS``, field names and values as pymavlink's (MAVLink's integer scalings:
    degE7, mm, cm, cm/s, cdeg)."""

    time_usec: int
    fix_type: int
    lat: int
    lon: int
    alt: int
    eph: int
    epv: int
    vel: int
    vn: int
    ve: int
    vd: int
    cog: int
    satellites_visible: int
    id: int
    yaw: int

    def get_type(self) -> str:
        return "HIL_GPS"


class Odometry(NamedTuple):
    """A decoded ``ODOMETRY``, field names and values as pymavlink's (arrays as tuples)."""

    time_usec: int
    frame_id: int
    child_frame_id: int
    x: float
    y: float
    z: float
    q: tuple
    vx: float
    vy: float
    vz: float
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    pose_covariance: tuple
    velocity_covariance: tuple
    reset_counter: int
    estimator_type: int
    quality: int

    def get_type(self) -> str:
        return "ODOMETRY"


def _i16(v: float) -> int:
    """Round to a saturated int16 (NaN -> 0): the state never breaks a frame."""
    return saturate_int(v, INT16_MIN, INT16_MAX)


def _i16_3(a: float, b: float, c: float) -> tuple:
    """``_i16`` of three values in one call (inside the range ``round``, else ``saturate_int``)."""
    lo, hi = INT16_MIN, INT16_MAX
    return (round(a) if lo < a < hi else saturate_int(a, lo, hi),
            round(b) if lo < b < hi else saturate_int(b, lo, hi),
            round(c) if lo < c < hi else saturate_int(c, lo, hi))


def _u16(v: float) -> int:
    if v != v:
        return 0
    return 0 if v < 0.0 else 65535 if v > 65535.0 else int(round(v))


class Encoder:
    """Frames messages from one (sysid, compid) with a running sequence number."""

    def __init__(self, sysid: int, compid: int) -> None:
        self.sysid = sysid
        self.compid = compid
        self.seq = 0

    def frame(self, msg_id: int, payload: bytes) -> bytes:
        """One MAVLink 2 frame of an encoded payload (trailing zeros truncated, >= 1 byte)."""
        payload = payload.rstrip(b"\x00") or b"\x00"
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        body = _HEADER_AFTER_STX.pack(len(payload), 0, 0, seq, self.sysid, self.compid,
                                      msg_id & 0xFFFF, msg_id >> 16) + payload
        return b"\xfd" + body + _CRC.pack(_crc(body + _EXTRA_BYTES[msg_id]))

    def hil_sensor(self, time_usec: int, acc_frd_m_s2, gyro_frd_rad_s, mag_frd_gauss, abs_pressure_hpa: float,
                   pressure_alt_m: float, temperature_c: float, fields_updated: int = FIELDS_IMU_MAG_BARO) -> bytes:
        if fields_updated == FIELDS_IMU_MAG_BARO:
            return self.hil_sensor_values(time_usec, *acc_frd_m_s2, *gyro_frd_rad_s, *mag_frd_gauss,
                                          abs_pressure_hpa, pressure_alt_m, temperature_c)
        return self.frame(MSG_ID_HIL_SENSOR, _HIL_SENSOR.pack(
            time_usec, acc_frd_m_s2[0], acc_frd_m_s2[1], acc_frd_m_s2[2],
            gyro_frd_rad_s[0], gyro_frd_rad_s[1], gyro_frd_rad_s[2],
            mag_frd_gauss[0], mag_frd_gauss[1], mag_frd_gauss[2],
            abs_pressure_hpa, 0.0, pressure_alt_m, temperature_c, fields_updated, 0))

    def hil_sensor_values(self, time_usec: int, ax: float, ay: float, az: float, gx: float, gy: float, gz: float,
                          mx: float, my: float, mz: float, abs_pressure_hpa: float, pressure_alt_m: float,
                          temperature_c: float) -> bytes:
        """``hil_sensor`` of FIELDS_IMU_MAG_BARO, every reading a number of its own (the hot loop's)."""
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        body = _HIL_SENSOR_FRAME.pack(_HIL_SENSOR_FRAME_LEN, 0, 0, seq, self.sysid, self.compid, MSG_ID_HIL_SENSOR, 0,
                                      time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, abs_pressure_hpa, 0.0,
                                      pressure_alt_m, temperature_c, FIELDS_IMU_MAG_BARO & 0xFFFF, _EXTRA_HIL_SENSOR)
        return b"\xfd" + body[:-1] + _CRC.pack(_crc(body))

    def hil_gps(self, time_usec: int, lat_deg: float, lon_deg: float, alt_m: float, vel_ned_m_s,
                eph: int = 100, epv: int = 100, satellites: int = 10, fix_type: int = GPS_FIX_3D) -> bytes:
        vn, ve, vd = vel_ned_m_s
        ground_speed = math.hypot(vn, ve)
        if ground_speed > 0.01:
            cog = _u16(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0) % 36000
        else:
            cog = 65535  # unknown
        lat, lon, alt = geodetic_to_e7_e7_mm(lat_deg, lon_deg, alt_m)
        vx, vy, vz = m_s_to_cm_s_3(vel_ned_m_s)
        if satellites:  # the frame as truncated: up to the satellite count
            seq = self.seq
            self.seq = (seq + 1) & 0xFF
            body = _HIL_GPS_FRAME.pack(_HIL_GPS_FRAME_LEN, 0, 0, seq, self.sysid, self.compid, MSG_ID_HIL_GPS, 0,
                                       time_usec, lat, lon, alt, eph, epv, _u16(ground_speed * 100.0), vx, vy, vz,
                                       cog, fix_type, satellites, _EXTRA_HIL_GPS)
            return b"\xfd" + body[:-1] + _CRC.pack(_crc(body))
        return self.frame(MSG_ID_HIL_GPS, _HIL_GPS.pack(
            time_usec, lat, lon, alt, eph, epv, _u16(ground_speed * 100.0), vx, vy, vz, cog,
            fix_type, satellites, 0, 0))

    def hil_state_quaternion(self, time_usec: int, q_nb, rates_frd_rad_s, lat_deg: float, lon_deg: float,
                             alt_m: float, vel_ned_m_s, acc_frd_m_s2) -> bytes:
        return self.hil_state_quaternion_values(time_usec, *q_nb, *rates_frd_rad_s, lat_deg, lon_deg, alt_m,
                                                *vel_ned_m_s, *acc_frd_m_s2)

    def hil_state_quaternion_values(self, time_usec: int, qw: float, qx: float, qy: float, qz: float,
                                    p: float, q: float, r: float, lat_deg: float, lon_deg: float, alt_m: float,
                                    vn: float, ve: float, vd: float, ax: float, ay: float, az: float) -> bytes:
        """``hil_state_quaternion``, every value a number of its own (the hot loop's)."""
        lat, lon, alt = geodetic_to_e7_e7_mm(lat_deg, lon_deg, alt_m)
        vx, vy, vz = m_s_to_cm_s_3((vn, ve, vd))
        ax, ay, az = ax / G_PER_MG, ay / G_PER_MG, az / G_PER_MG  # _i16_3 of them, written out
        lo, hi = INT16_MIN, INT16_MAX
        xacc = round(ax) if lo < ax < hi else saturate_int(ax, lo, hi)
        yacc = round(ay) if lo < ay < hi else saturate_int(ay, lo, hi)
        zacc = round(az) if lo < az < hi else saturate_int(az, lo, hi)
        seq = self.seq
        body = _HIL_STATE_QUATERNION_FRAME.pack(
            _HIL_STATE_QUATERNION_FRAME_LEN, 0, 0, seq, self.sysid, self.compid, MSG_ID_HIL_STATE_QUATERNION, 0,
            time_usec, qw, qx, qy, qz, p, q, r, lat, lon, alt, vx, vy, vz, 0, 0, xacc, yacc, zacc, _EXTRA_HIL_STATE_QUATERNION)
        if body[-2]:  # nothing to truncate
            self.seq = (seq + 1) & 0xFF
            return b"\xfd" + body[:-1] + _CRC.pack(_crc(body))
        return self.frame(MSG_ID_HIL_STATE_QUATERNION, _HIL_STATE_QUATERNION.pack(
            time_usec, qw, qx, qy, qz, p, q, r, lat, lon, alt, vx, vy, vz, 0, 0, xacc, yacc, zacc))

    def odometry(self, time_usec: int, pos_ned_m, q_nb, vel_ned_m_s, rates_frd_rad_s) -> bytes:
        """``ODOMETRY`` of the ground truth in float32: pose and velocity in MAV_FRAME_LOCAL_NED
        (relative to home), body rates FRD. Covariances unknown."""
        return self.frame(MSG_ID_ODOMETRY, _ODOMETRY.pack(
            time_usec, pos_ned_m[0], pos_ned_m[1], pos_ned_m[2], q_nb[0], q_nb[1], q_nb[2], q_nb[3],
            vel_ned_m_s[0], vel_ned_m_s[1], vel_ned_m_s[2],
            rates_frd_rad_s[0], rates_frd_rad_s[1], rates_frd_rad_s[2],
            *_NO_COVARIANCE, *_NO_COVARIANCE, MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_NED, 0, 0, 0))

    def hil_actuator_controls(self, time_usec: int, u1: float, u2: float, u3: float, u4: float,
                              mode: int, flags: int) -> bytes:
        """``HIL_ACTUATOR_CONTROLS`` with ``controls[0..3] = u1..u4`` (the rest 0.0), as the
        controller answers each state; the bytes pymavlink's ``hil_actuator_controls_encode`` packs."""
        payload = _CONTROLS4.pack(time_usec, flags, u1, u2, u3, u4, mode)
        if not mode:
            payload = payload.rstrip(b"\x00") or b"\x00"
        seq = self.seq
        self.seq = (seq + 1) & 0xFF
        body = _CONTROLS_HEAD.pack(len(payload), seq, self.sysid, self.compid, MSG_ID_HIL_ACTUATOR_CONTROLS) + payload
        crc = _crc(body + b"\x2f")  # CRC_EXTRA 47
        return b"\xfd" + body + _CRC.pack(crc)


    def hil_actuator_controls_all(self, time_usec: int, controls, mode: int, flags: int) -> bytes:
        """``HIL_ACTUATOR_CONTROLS`` with all 16 ``controls`` (the motors and the auxiliary
        outputs, e.g. the parachute's ``sitl.canopy.CANOPY_CONTROL_INDEX``)."""
        return self.frame(MSG_ID_HIL_ACTUATOR_CONTROLS,
                          _HIL_ACTUATOR_CONTROLS.pack(time_usec, flags, *controls, mode))


def encode_command_long(enc: Encoder, command: int, params, target_system: int = 0, target_component: int = 0) -> bytes:
    """One ``COMMAND_LONG`` frame (seven params, missing ones 0)."""
    p = tuple(float(v) for v in params) + (0.0,) * (7 - len(params))
    return enc.frame(MSG_ID_COMMAND_LONG, _COMMAND_LONG.pack(*p[:7], command, target_system, target_component, 0))


def encode_command_ack(enc: Encoder, command: int, result: int, target_system: int = 0,
                       target_component: int = 0) -> bytes:
    return enc.frame(MSG_ID_COMMAND_ACK, _COMMAND_ACK.pack(command, result, 0, 0, target_system, target_component))


def encode_statustext(enc: Encoder, severity: int, text: str) -> bytes:
    """One ``STATUSTEXT`` (the text cut to its 50 bytes: the simulator's texts are short)."""
    return enc.frame(MSG_ID_STATUSTEXT, _STATUSTEXT.pack(severity, text.encode("utf-8")[:STATUSTEXT_LEN], 0, 0))


def encode_heartbeat(enc: Encoder) -> bytes:
    """The held simulator's HEARTBEAT (generic type, no autopilot, standby)."""
    return enc.frame(MSG_ID_HEARTBEAT, _HEARTBEAT.pack(0, MAV_TYPE_GENERIC, MAV_AUTOPILOT_INVALID, 0,
                                                       MAV_STATE_STANDBY, 3))


def encode_param_set(enc: Encoder, name: str, value: float) -> bytes:
    """One ``PARAM_SET`` of a REAL32 value (the simulator's SIM_* parameters)."""
    return enc.frame(MSG_ID_PARAM_SET, _PARAM_SET.pack(float(value), 0, 0, name.encode("ascii")[:16],
                                                       MAV_PARAM_TYPE_REAL32))


def _param_set(payload: bytes) -> ParamSet:
    f = _PARAM_SET.unpack(payload)
    return ParamSet(f[3].split(b"\x00", 1)[0].decode("ascii", "replace"), f[0])


def _command_long(payload: bytes) -> CommandLong:
    f = _COMMAND_LONG.unpack(payload)
    return CommandLong(f[0:7], *f[7:])


def _command_ack(payload: bytes) -> CommandAck:
    return CommandAck._make(_COMMAND_ACK.unpack(payload))


def _heartbeat(payload: bytes) -> Heartbeat:
    return Heartbeat(_HEARTBEAT.unpack(payload)[4])


def _statustext(payload: bytes) -> StatusText:
    f = _STATUSTEXT.unpack(payload)
    return StatusText(f[0], f[1].split(b"\x00", 1)[0].decode("utf-8", "replace"))


def _payload(buf, start: int, plen: int, size: int) -> bytes:
    """The ``size`` payload bytes of a frame at ``buf[start:start + plen]``, zero-padded as
    MAVLink 2 truncation requires (extra bytes of a longer payload ignored, as pymavlink does)."""
    if plen >= size:
        return bytes(buf[start:start + size])
    return bytes(buf[start:start + plen]) + bytes(size - plen)


class _FrameReader:
    """Accumulates received bytes and yields the valid frames in them that ``_decode`` knows.

    Other messages are skipped whole; bytes that do not form a frame with a correct CRC
    (garbage, truncated or corrupted frames, MAVLink 1) are skipped one byte at a time, so
    the reader resynchronises on the next real frame. Signed frames are accepted (the
    signature is not checked: the sim link is a loopback link).
    """

    MAX_BUFFER = 1 << 16

    def __init__(self) -> None:
        self.buf = bytearray()
        self.skipped_bytes = 0
        self.frames = 0

    def _decode(self, msg_id: int, buf, start: int, plen: int):  # pragma: no cover - abstract
        """The decoded message of a valid frame's payload ``buf[start:start + plen]``, or None."""
        raise NotImplementedError

    def _scan(self, data: bytes, routed: bool = False) -> list:
        """The general path: append ``data``, return every complete frame decoded, keep the rest
        (``routed``: as ``(sysid, message)`` pairs, the sysid of the frame's header)."""
        buf = self.buf
        buf += data
        out: list = []
        i = 0
        n = len(buf)
        while True:
            j = buf.find(b"\xfd", i)
            if j < 0:
                self.skipped_bytes += n - i
                i = n
                break
            self.skipped_bytes += j - i
            i = j
            status, flen, msg_id = _probe(buf, i, n)
            if status is _INCOMPLETE:
                # A real frame still arriving, or a garbage STX claiming a long frame: if a valid
                # frame of ours starts later in the buffer, the bytes here were garbage.
                k = _next_valid(buf, i + 1, n)
                if k < 0:
                    break
                self.skipped_bytes += k - i
                i = k
                continue
            if status is _INVALID:
                self.skipped_bytes += 1
                i += 1
                continue
            if status is _OTHER:
                # an unchecked frame (no CRC_EXTRA) that hides a valid frame of ours was garbage
                k = _next_valid(buf, i + 1, n, i + flen)
                if k >= 0:
                    self.skipped_bytes += k - i
                    i = k
                    continue
            self.frames += 1
            if status is _VALID:
                m = self._decode(msg_id, buf, i + HEADER_LEN, buf[i + 1])
                if m is not None:
                    out.append((buf[i + 5], m) if routed else m)
            i += flen
        del buf[:i]
        if len(buf) > self.MAX_BUFFER:  # a flood of junk that never forms a frame
            self.skipped_bytes += len(buf) - HEADER_LEN
            del buf[:-HEADER_LEN]
        return out


def _controls(payload: bytes) -> Controls:
    f = _HIL_ACTUATOR_CONTROLS.unpack(payload)
    return Controls(f[0], f[2:18], f[18], f[1])


class ControlsReader(_FrameReader):
    """The simulator's reader: the valid ``HIL_ACTUATOR_CONTROLS`` (``Controls``),
    ``COMMAND_LONG`` (``CommandLong``) and ``PARAM_SET`` (``ParamSet``) in the received bytes."""

    def _decode(self, msg_id: int, buf, start: int, plen: int):
        if msg_id == MSG_ID_HIL_ACTUATOR_CONTROLS:
            return _controls(_payload(buf, start, plen, _HIL_ACTUATOR_CONTROLS.size))
        if msg_id == MSG_ID_COMMAND_LONG:
            return _command_long(_payload(buf, start, plen, _COMMAND_LONG.size))
        if msg_id == MSG_ID_PARAM_SET:
            return _param_set(_payload(buf, start, plen, _PARAM_SET.size))
        return None

    def _one_controls(self, data: bytes) -> Controls | None:
        """The lockstep case: ``data`` is exactly one unsigned controls frame (same checks as the
        scan, less work); None when it is anything else."""
        n = len(data)
        if not self.buf and n > HEADER_LEN and data[0] == STX_V2 and n == HEADER_LEN + data[1] + 2 \
                and data[7] == MSG_ID_HIL_ACTUATOR_CONTROLS and data[8] == 0 and data[9] == 0 and not data[2] & 1:
            end = n - 2
            if _crc(data[1:end] + b"\x2f") == data[end] | (data[end + 1] << 8):  # CRC_EXTRA 47
                self.frames += 1
                return _controls(_payload(data, HEADER_LEN, data[1], _HIL_ACTUATOR_CONTROLS.size))
        return None

    def feed(self, data: bytes) -> list:
        """Append ``data`` and return the controls and command frames completed by it, in order."""
        m = self._one_controls(data)
        return [m] if m is not None else self._walk(data, False)

    def feed_routed(self, data: bytes) -> list:
        """As ``feed``, each message paired with the sysid of its frame's header: ``(sysid, m)``
        (a link carrying several vehicles' frames is demultiplexed by it)."""
        m = self._one_controls(data)
        return [(data[5], m)] if m is not None else self._walk(data, True)

    def _walk(self, data: bytes, routed: bool) -> list:
        """A connection carrying several vehicles: whole unsigned frames back to back, walked in
        place (what ``_scan`` finds in them, with less work); from the first byte that is not
        such a frame of ours, the general way."""
        if self.buf:
            return self._scan(data, routed)
        out = []
        i = 0
        n = len(data)
        frames = 0
        size = _HIL_ACTUATOR_CONTROLS.size
        while i < n:
            if n - i < HEADER_LEN or data[i] != STX_V2 or data[i + 2] & INCOMPAT_SIGNED:
                break
            plen = data[i + 1]
            end = i + HEADER_LEN + plen
            if data[i + 7] != MSG_ID_HIL_ACTUATOR_CONTROLS or data[i + 8] or data[i + 9] or end + 2 > n \
                    or _crc(data[i + 1:end] + b"\x2f") != data[end] | (data[end + 1] << 8):  # CRC_EXTRA 47
                break
            frames += 1
            m = _controls(data[i + HEADER_LEN:end] if plen == size else _payload(data, i + HEADER_LEN, plen, size))
            out.append((data[i + 5], m) if routed else m)
            i = end + 2
        self.frames += frames
        if i < n:
            out += self._scan(data[i:], routed)
        return out


def _hil_state_quaternion(payload: bytes) -> HilStateQuaternion:
    f = _HIL_STATE_QUATERNION.unpack(payload)
    return HilStateQuaternion(f[0], f[1:5], *f[5:])


def _odometry(payload: bytes) -> Odometry:
    f = _ODOMETRY.unpack(payload)
    return Odometry(f[0], f[56], f[57], f[1], f[2], f[3], f[4:8], f[8], f[9], f[10], f[11], f[12], f[13],
                    f[14:35], f[35:56], f[58], f[59], f[60])


def _hil_sensor(payload: bytes) -> HilSensor:
    return HilSensor._make(_HIL_SENSOR.unpack(payload))


def _hil_gps(payload: bytes) -> HilGps:
    f = _HIL_GPS.unpack(payload)  # wire order: time, lat, lon, alt, eph, epv, vel, vn, ve, vd, cog, fix, sats, id, yaw
    return HilGps(f[0], f[11], *f[1:11], *f[12:15])


_STATE_DECODERS = {MSG_ID_HIL_STATE_QUATERNION: (_hil_state_quaternion, _HIL_STATE_QUATERNION.size),
                   MSG_ID_ODOMETRY: (_odometry, _ODOMETRY.size),
                   MSG_ID_HIL_SENSOR: (_hil_sensor, _HIL_SENSOR.size),
                   MSG_ID_HIL_GPS: (_hil_gps, _HIL_GPS.size),
                   MSG_ID_COMMAND_ACK: (_command_ack, _COMMAND_ACK.size),
                   MSG_ID_STATUSTEXT: (_statustext, _STATUSTEXT.size),
                   MSG_ID_HEARTBEAT: (_heartbeat, _HEARTBEAT.size)}


class StateReader(_FrameReader):
    """The controller's reader: the valid ``HIL_SENSOR``, ``HIL_GPS``, ``ODOMETRY`` and
    ``HIL_STATE_QUATERNION`` in the received bytes, in order, as ``HilSensor`` / ``HilGps`` /
    ``Odometry`` / ``HilStateQuaternion`` (one ``struct.unpack`` each), and the simulator's
    ``COMMAND_ACK`` / ``STATUSTEXT`` / ``HEARTBEAT`` (a held simulator, ``sitl.gate``) as
    ``CommandAck`` / ``StatusText`` / ``Heartbeat``."""

    def _decode(self, msg_id: int, buf, start: int, plen: int):
        d = _STATE_DECODERS.get(msg_id)
        return d[0](_payload(buf, start, plen, d[1])) if d is not None else None

    def feed(self, data: bytes) -> list:
        """Append ``data`` and return the state messages completed by it, in order."""
        return self._walk(data, False)

    def feed_routed(self, data: bytes) -> list:
        """As ``feed``, each message paired with the sysid of its frame's header: ``(sysid, m)``
        (a sim link connection carrying several vehicles' states is demultiplexed by it)."""
        return self._walk(data, True)

    def _walk(self, data: bytes, routed: bool) -> list:
        if self.buf:
            return self._scan(data, routed)
        # The lockstep case: whole unsigned frames of ours, back to back. Walk them in place;
        # anything else (a partial, signed, unknown or corrupted frame) goes the general way.
        out = []
        i = 0
        n = len(data)
        frames = 0
        while i < n:
            if n - i < HEADER_LEN or data[i] != STX_V2 or data[i + 2] & INCOMPAT_SIGNED:
                break
            plen = data[i + 1]
            end = i + HEADER_LEN + plen
            msg_id = data[i + 7] | (data[i + 8] << 8) | (data[i + 9] << 16)
            extra = _EXTRA_BYTES.get(msg_id)
            if end + 2 > n or extra is None or _crc(data[i + 1:end] + extra) != data[end] | (data[end + 1] << 8):
                break
            frames += 1
            d = _STATE_DECODERS.get(msg_id)
            if d is not None:
                m = d[0](_payload(data, i + HEADER_LEN, plen, d[1]))
                out.append((data[i + 5], m) if routed else m)
            i = end + 2
        self.frames += frames
        if i < n:
            out += self._scan(data[i:], routed)
        return out


_INCOMPLETE, _INVALID, _VALID, _OTHER = "incomplete", "invalid", "valid", "other"


def _probe(buf, i: int, n: int):
    """What the bytes at ``buf[i]`` (an STX) are: (status, frame length, msg id).

    ``_VALID``: a complete frame of a message we know with a correct CRC. ``_OTHER``: a
    complete frame of another message followed by an STX or the end of the data (its CRC
    cannot be checked without its CRC_EXTRA). ``_INVALID``: not a frame. ``_INCOMPLETE``:
    more bytes needed to decide.
    """
    if n - i < HEADER_LEN:
        return _INCOMPLETE, 0, -1
    plen = buf[i + 1]
    flen = HEADER_LEN + plen + 2 + (SIGNATURE_LEN if buf[i + 2] & INCOMPAT_SIGNED else 0)
    msg_id = buf[i + 7] | (buf[i + 8] << 8) | (buf[i + 9] << 16)
    if n - i < flen:
        return _INCOMPLETE, flen, msg_id
    extra = CRC_EXTRA.get(msg_id)
    if extra is None:
        nxt = i + flen
        return (_OTHER if nxt == n or buf[nxt] == STX_V2 else _INVALID), flen, msg_id
    end = i + HEADER_LEN + plen
    crc = _crc(bytes(buf[i + 1:end]) + bytes((extra,)))
    if crc != (buf[end] | (buf[end + 1] << 8)):
        return _INVALID, flen, msg_id
    return _VALID, flen, msg_id


def _next_valid(buf, start: int, n: int, before: int | None = None) -> int:
    """Index of the first complete, CRC-valid frame of ours at or after ``start`` (and starting
    before ``before``, if given), or -1."""
    end = n if before is None else before
    k = buf.find(b"\xfd", start, end)
    while k >= 0:
        if _probe(buf, k, n)[0] is _VALID:
            return k
        k = buf.find(b"\xfd", k + 1, end)
    return -1

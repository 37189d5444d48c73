"""Real MAVLink 2 frames for the dashboard tests: encoded by one pymavlink MAVLink object per
vehicle (so sequence numbers advance as on the wire) and parsed back by another."""
from __future__ import annotations

import io

from pymavlink.dialects.v20 import common as mavlink

PX4_AUTO, PX4_OFFBOARD = 4, 6
SUB_TAKEOFF, SUB_LOITER, SUB_MISSION, SUB_RTL, SUB_LAND = 2, 3, 4, 5, 6
BASE_ARMED = 0x80 | 0x01 | 0x04 | 0x08 | 0x10
BASE_DISARMED = 0x01 | 0x04 | 0x08 | 0x10


class Vehicle:
    """Encodes messages as vehicle ``sysid`` (compid 1) would send them."""

    def __init__(self, sysid: int, signing_key: bytes | None = None) -> None:
        self.buf = io.BytesIO()
        self.mav = mavlink.MAVLink(self.buf, srcSystem=sysid, srcComponent=1)
        if signing_key is not None:
            self.mav.signing.secret_key = signing_key
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = 1
            self.mav.signing.sign_outgoing = True

    def frame(self, msg) -> bytes:
        self.buf.seek(0)
        self.buf.truncate()
        self.mav.send(msg)
        return self.buf.getvalue()

    def skip(self, n: int) -> None:
        """Lose ``n`` frames on the way: the sequence number jumps."""
        self.mav.seq = (self.mav.seq + n) % 256


class Ground:
    """Parses frames as a ground station does."""

    def __init__(self) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)

    def parse(self, frame: bytes):
        msgs = self.mav.parse_buffer(frame) or []
        assert len(msgs) == 1, msgs
        return msgs[0]


def heartbeat(main: int = PX4_AUTO, sub: int = SUB_MISSION, armed: bool = True, status: int = 4):
    return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                             BASE_ARMED if armed else BASE_DISARMED, (main << 16) | (sub << 24),
                                             status, 3)


def attitude(t_ms: int, roll: float, pitch: float, yaw: float, p: float = 0.0, q: float = 0.0, r: float = 0.0):
    return mavlink.MAVLink_attitude_message(t_ms, roll, pitch, yaw, p, q, r)


def local_position(t_ms: int, x: float, y: float, z: float, vx: float = 0.0, vy: float = 0.0, vz: float = 0.0):
    return mavlink.MAVLink_local_position_ned_message(t_ms, x, y, z, vx, vy, vz)


def global_position(t_ms: int, lat_e7: int, lon_e7: int, alt_mm: int, rel_mm: int):
    return mavlink.MAVLink_global_position_int_message(t_ms, lat_e7, lon_e7, alt_mm, rel_mm, 0, 0, 0, 0)


def servo(t_us: int, pwm: tuple[int, int, int, int]):
    return mavlink.MAVLink_servo_output_raw_message(t_us, 0, *pwm, 0, 0, 0, 0)


def named(t_ms: int, name: str, value: float):
    return mavlink.MAVLink_named_value_float_message(t_ms, name.encode(), value)


def mission_current(seq: int, total: int):
    return mavlink.MAVLink_mission_current_message(seq, total, 2, 0)


def statustext(severity: int, text: str):
    return mavlink.MAVLink_statustext_message(severity, text.encode())


def param_value(name: str, value: float):
    return mavlink.MAVLink_param_value_message(name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32, 30, 0)

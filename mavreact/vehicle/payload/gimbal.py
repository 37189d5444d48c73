"""The simulated gimbal: a pitch/yaw mount whose angles follow their targets at a limited rate,
on sim time. Pure: no IO.

Angles are degrees, pitch positive up (MAVLink's convention: -90 looks straight down), yaw
relative to the vehicle's heading (positive clockwise seen from above) unless ``yaw_lock``
holds it in the earth frame (north = 0). Roll is always held level. A target comes as angles
(``DO_GIMBAL_MANAGER_PITCHYAW``, ``DO_MOUNT_CONTROL``, ``GIMBAL_MANAGER_SET_ATTITUDE``), as
rates (the same messages with angles NaN), or from a region of interest (``roi``): the point
the camera looks at, re-aimed at every step as the vehicle moves.
"""
from __future__ import annotations

import math

PITCH_MIN_DEG, PITCH_MAX_DEG = -90.0, 30.0
YAW_MIN_DEG, YAW_MAX_DEG = -180.0, 180.0
RATE_MAX_DEG_S = 60.0  # how fast the mount turns to a target


def wrap_deg(a: float) -> float:
    """An angle in (-180, 180]."""
    a = math.fmod(a + 180.0, 360.0)
    if a <= 0.0:
        a += 360.0
    return a - 180.0


def clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else min(v, hi)


def look_at(pos_ned_m, target_ned_m) -> tuple[float, float, float]:
    """(bearing rad from north, pitch deg from the horizontal, horizontal distance m) from
    ``pos_ned_m`` to ``target_ned_m``; pitch is negative when the target is below."""
    dn = target_ned_m[0] - pos_ned_m[0]
    de = target_ned_m[1] - pos_ned_m[1]
    dd = target_ned_m[2] - pos_ned_m[2]
    horizontal = math.hypot(dn, de)
    bearing = math.atan2(de, dn)
    pitch = -math.degrees(math.atan2(dd, horizontal))
    return bearing, pitch, horizontal


class Gimbal:
    def __init__(self, rate_max_deg_s: float = RATE_MAX_DEG_S) -> None:
        self.rate_max_deg_s = rate_max_deg_s
        self.pitch_deg = 0.0
        self.yaw_deg = 0.0  # relative to the vehicle
        self.pitch_rate_deg_s = 0.0
        self.yaw_rate_deg_s = 0.0
        self.target_pitch_deg: float | None = 0.0
        self.target_yaw_deg: float | None = 0.0  # relative, or earth frame with yaw_lock
        self.rate_pitch_deg_s: float | None = None  # commanded rates (angles None)
        self.rate_yaw_deg_s: float | None = None
        self.yaw_lock = False
        self.roi_ned_m: tuple | None = None
        self._t_s: float | None = None

    def set_angles(self, pitch_deg: float | None, yaw_deg: float | None, yaw_lock: bool = False) -> None:
        """Aim at angles (None: keep that axis where it is). Cancels a region of interest."""
        self.roi_ned_m = None
        self.rate_pitch_deg_s = self.rate_yaw_deg_s = None
        if pitch_deg is not None:
            self.target_pitch_deg = clamp(pitch_deg, PITCH_MIN_DEG, PITCH_MAX_DEG)
        if yaw_deg is not None:
            self.target_yaw_deg = wrap_deg(yaw_deg)
            self.yaw_lock = yaw_lock

    def set_rates(self, pitch_rate_deg_s: float | None, yaw_rate_deg_s: float | None) -> None:
        self.roi_ned_m = None
        self.target_pitch_deg = self.target_yaw_deg = None
        self.rate_pitch_deg_s = clamp(pitch_rate_deg_s or 0.0, -self.rate_max_deg_s, self.rate_max_deg_s)
        self.rate_yaw_deg_s = clamp(yaw_rate_deg_s or 0.0, -self.rate_max_deg_s, self.rate_max_deg_s)

    def set_roi(self, roi_ned_m) -> None:
        """Look at a point (NED m) until told otherwise; None: back to neutral."""
        self.rate_pitch_deg_s = self.rate_yaw_deg_s = None
        self.yaw_lock = False
        self.roi_ned_m = tuple(roi_ned_m) if roi_ned_m is not None else None
        if roi_ned_m is None:
            self.target_pitch_deg, self.target_yaw_deg = 0.0, 0.0

    def neutral(self) -> None:
        self.set_roi(None)

    @property
    def moving(self) -> bool:
        """Does a step change anything (else the caller may skip it: ``idle``)?"""
        return (self.roi_ned_m is not None or self.yaw_lock or self.target_pitch_deg is None
                or self.target_yaw_deg is None or self.target_pitch_deg != self.pitch_deg
                or self.target_yaw_deg != self.yaw_deg)

    @property
    def at_rest(self) -> bool:
        return self._t_s is None

    def idle(self) -> None:
        """At rest on its targets: no rate, and the next step starts a new time line."""
        self.pitch_rate_deg_s = self.yaw_rate_deg_s = 0.0
        self._t_s = None

    def step(self, t_s: float, pos_ned_m, vehicle_yaw_rad: float) -> None:
        """Move the angles towards their targets over the sim time since the last step."""
        dt = 0.0 if self._t_s is None else max(0.0, t_s - self._t_s)
        self._t_s = t_s
        if self.roi_ned_m is not None:
            bearing, pitch, _ = look_at(pos_ned_m, self.roi_ned_m)
            self.target_pitch_deg = clamp(pitch, PITCH_MIN_DEG, PITCH_MAX_DEG)
            self.target_yaw_deg = wrap_deg(math.degrees(bearing - vehicle_yaw_rad))
        limit = self.rate_max_deg_s * dt
        if self.target_pitch_deg is not None:
            move = clamp(self.target_pitch_deg - self.pitch_deg, -limit, limit)
        else:
            move = (self.rate_pitch_deg_s or 0.0) * dt
        new_pitch = clamp(self.pitch_deg + move, PITCH_MIN_DEG, PITCH_MAX_DEG)
        if self.target_yaw_deg is not None:
            target = self.target_yaw_deg
            if self.yaw_lock:  # earth frame: the relative target follows the vehicle's turns
                target = wrap_deg(target - math.degrees(vehicle_yaw_rad))
            move_yaw = clamp(wrap_deg(target - self.yaw_deg), -limit, limit)
        else:
            move_yaw = (self.rate_yaw_deg_s or 0.0) * dt
        new_yaw = wrap_deg(self.yaw_deg + move_yaw)
        if dt > 0.0:
            self.pitch_rate_deg_s = (new_pitch - self.pitch_deg) / dt
            self.yaw_rate_deg_s = wrap_deg(new_yaw - self.yaw_deg) / dt
        self.pitch_deg, self.yaw_deg = new_pitch, new_yaw

    def quaternion(self) -> tuple[float, float, float, float]:
        """The mount's attitude relative to the vehicle (roll 0, pitch, yaw), w x y z."""
        p, y = math.radians(self.pitch_deg) / 2.0, math.radians(self.yaw_deg) / 2.0
        cp, sp, cy, sy = math.cos(p), math.sin(p), math.cos(y), math.sin(y)
        return (cp * cy, -sp * sy, sp * cy, cp * sy)

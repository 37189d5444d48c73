"""The simulator's calibration fixture: a pair of hands that hold the resting vehicle on any
side, or turn it about a body axis, as a user does for PX4's accelerometer and magnetometer
calibrations (QGroundControl: "place the vehicle on its left side", "rotate the vehicle").

Commands (one UDP datagram of text to 127.0.0.1:4560+I, the simulator's own port number; the
answer comes back to the sender): ``hold ROLL PITCH YAW`` (degrees: held still in that attitude,
half a metre above where it was), ``turn P Q R`` (deg/s about the body axes, from the attitude held
now), ``release`` (the vehicle drops back on the ground), ``status``. The hands let go by
themselves when the motors spin up (a command above 5 %). While held, the vehicle is at rest: the
accelerometer reads the specific force of gravity alone, the gyroscope the turn rates.
``mavreact rig`` sends these commands. Commands whose first word is ``gate`` go to the
simulator's sim-time gate instead (``sitl.gate``).
"""
from __future__ import annotations

import math

from .quaternion import from_euler, kinematics, normalize, to_euler

LIFT_M = 0.5
MOTOR_RELEASE = 0.05


def refusal(values) -> str | None:
    """Why the fixture refuses these numbers of a command (None: it takes them)."""
    if any(not math.isfinite(v) for v in values):
        return "values must be finite"
    return None


class Rig:
    def __init__(self) -> None:
        self.active = False
        self.q = (1.0, 0.0, 0.0, 0.0)
        self.rate_rad_s = (0.0, 0.0, 0.0)
        self.pos = None

    def command(self, text: str, x) -> str:
        """Apply one text command to the state ``x`` (for the held position); the reply."""
        words = text.strip().split()
        if not words:
            return "error: empty command"
        verb, args = words[0].lower(), words[1:]
        try:
            values = [float(a) for a in args]
        except ValueError:
            return f"error: {text.strip()!r}: numbers expected after {verb}"
        why = refusal(values)
        if why:
            return f"error: {why}"
        if verb == "hold" and len(values) == 3:
            if not self.active:
                self.pos = (x[0], x[1], min(x[2], 0.0) - LIFT_M)
            self.active = True
            self.q = from_euler(*(math.radians(v) for v in values))
            self.rate_rad_s = (0.0, 0.0, 0.0)
            return "ok holding " + " ".join(f"{v:g}" for v in values)
        if verb == "turn" and len(values) == 3:
            if not self.active:
                self.pos = (x[0], x[1], min(x[2], 0.0) - LIFT_M)
                self.q = (x[3], x[4], x[5], x[6])
            self.active = True
            self.rate_rad_s = tuple(math.radians(v) for v in values)
            return "ok turning " + " ".join(f"{v:g}" for v in values)
        if verb == "release" and not values:
            self.active = False
            return "ok released"
        if verb == "status" and not values:
            if not self.active:
                return "ok free"
            r, p, y = (math.degrees(a) for a in to_euler(self.q))
            return f"ok held at roll {r:.1f} pitch {p:.1f} yaw {y:.1f}"
        return f"error: unknown command {text.strip()!r} (hold R P Y | turn P Q R | release | status)"

    def apply(self, x, controls, dt_s: float):
        """The state after ``dt_s`` in the hands (``x`` unchanged when free)."""
        if not self.active:
            return x
        if max(controls) > MOTOR_RELEASE:
            self.active = False
            return x
        if any(self.rate_rad_s):
            dq = kinematics(self.q, self.rate_rad_s)
            self.q = normalize(tuple(a + b * dt_s for a, b in zip(self.q, dq)))
        return (*self.pos, *self.q, 0.0, 0.0, 0.0, *self.rate_rad_s, *x[13:])


# the attitude (roll, pitch, yaw degrees) that puts the vehicle on each of PX4's calibration sides
SIDE_ATTITUDE_DEG = {"down": (0.0, 0.0, 0.0), "up": (180.0, 0.0, 0.0), "left": (-90.0, 0.0, 0.0),
                     "right": (90.0, 0.0, 0.0), "front": (0.0, -90.0, 0.0), "back": (0.0, 90.0, 0.0)}
# the body axis that is vertical on each side (a magnetometer calibration turns about it)
SIDE_AXIS = {"down": 2, "up": 2, "left": 1, "right": 1, "front": 0, "back": 0}


def send(host: str, port: int, text: str, timeout_s: float = 2.0) -> str:
    """Send one fixture command to a simulator; its reply (raises OSError / TimeoutError)."""
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.settimeout(timeout_s)
        s.sendto(text.encode(), (host, port))
        return s.recvfrom(512)[0].decode("utf-8", "replace")

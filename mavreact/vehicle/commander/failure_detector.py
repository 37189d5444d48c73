"""PX4's attitude failure detector (``commander/failure_detector/FailureDetector.cpp``) and
what the commander does about it (``commander/failsafe/failsafe.cpp``).

Roll beyond ``FD_FAIL_R`` for ``FD_FAIL_R_TTRI`` seconds, or pitch beyond ``FD_FAIL_P`` for
``FD_FAIL_P_TTRI`` (Euler angles of the attitude, PX4's ``matrix::Eulerf``; 0 turns a check
off) is an attitude failure, said as a critical STATUSTEXT. PX4's action: disarm while in the
first ``COM_SPOOLUP_TIME`` + 3 s after arming; flight termination when the circuit breaker
``CBRK_FLIGHTTERM`` is not engaged (not 121212); otherwise, PX4's default, a warning only. The
flag clears when the attitude is back inside (a hysteresis of the same time, as PX4's
``systemlib::Hysteresis`` set on the way in only: it clears at once).
"""
from __future__ import annotations

import math

CBRK_FLIGHTTERM_KEY = 121212
EARLY_TAKEOFF_S = 3.0  # after COM_SPOOLUP_TIME: the early takeoff phase in which a failure disarms
SEVERITY_CRITICAL = 2


class FailureDetector:
    def __init__(self, params, statustext=lambda text, severity=6: None) -> None:
        self.params = params
        self.statustext = statustext
        self.failed = False
        self._roll_since: float | None = None  # sim time the angle went beyond its limit
        self._pitch_since: float | None = None
        self._roll_rad = self._pitch_rad = 0.0  # of the last sample
        self._version = None  # the parameters' version of ``_limits``
        self._limits = (math.inf, 0.0, math.inf, 0.0)

    @property
    def last_angles_deg(self) -> tuple[float, float]:
        """Roll and pitch (deg) of the last sample."""
        return math.degrees(self._roll_rad), math.degrees(self._pitch_rad)

    def reset(self) -> None:
        """Disarmed: the check stops, as PX4's when attitude control is off."""
        self.failed = False
        self._roll_since = self._pitch_since = None

    def _read_limits(self) -> tuple:
        """(roll limit rad, its trigger time s, pitch limit rad, its time); a limit of 0 (off) as
        an infinite one, which no angle is beyond."""
        p = self.params
        r, pt = p["FD_FAIL_R"], p["FD_FAIL_P"]
        return (math.radians(r) if r > 0.0 else math.inf, p["FD_FAIL_R_TTRI"],
                math.radians(pt) if pt > 0.0 else math.inf, p["FD_FAIL_P_TTRI"])

    def step(self, t_s: float, q) -> bool:
        """One attitude sample; True at the moment a failure is detected (said then)."""
        w, x, y, z = q  # roll and pitch as ``sitl.quaternion.to_euler`` computes them
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
        self._roll_rad, self._pitch_rad = roll, pitch
        if self._version != self.params.version:  # the limits only change with a parameter
            self._version = self.params.version
            self._limits = self._read_limits()
        roll_max, roll_ttri, pitch_max, pitch_ttri = self._limits
        flagged = False
        if abs(roll) > roll_max:
            since = self._roll_since
            if since is None:
                self._roll_since = since = t_s
            if t_s - since >= roll_ttri:
                flagged = True
        else:
            self._roll_since = None
        if abs(pitch) > pitch_max:
            since = self._pitch_since
            if since is None:
                self._pitch_since = since = t_s
            if t_s - since >= pitch_ttri:
                flagged = True
        else:
            self._pitch_since = None
        if flagged and not self.failed:
            self.failed = True
            return True
        if not flagged:
            self.failed = False
        return False

    def action(self, armed_for_s: float) -> str:
        """``disarm``, ``terminate`` or ``warn`` (PX4's ``Failsafe::checkStateAndMode``), said."""
        p = self.params
        if armed_for_s < p["COM_SPOOLUP_TIME"] + EARLY_TAKEOFF_S:
            action, what = "disarm", "disarming (early takeoff)"
        elif int(p["CBRK_FLIGHTTERM"]) != CBRK_FLIGHTTERM_KEY:
            action, what = "terminate", "flight termination"
        else:
            action, what = "warn", "warning only (flight termination off: CBRK_FLIGHTTERM)"
        roll, pitch = self.last_angles_deg
        self.statustext(f"Attitude failure detected: roll {roll:.0f} deg, pitch {pitch:.0f} deg; {what}",
                        SEVERITY_CRITICAL)
        return action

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

from sitl.quaternion import to_euler

CBRK_FLIGHTTERM_KEY = 121212
EARLY_TAKEOFF_S = 3.0  # after COM_SPOOLUP_TIME: the early takeoff phase in which a failure disarms
SEVERITY_CRITICAL = 2


class FailureDetector:
    def __init__(self, params, statustext=lambda text, severity=6: None) -> None:
        self.params = params
        self.statustext = statustext
        self.failed = False
        self._beyond_since: dict[str, float | None] = {"roll": None, "pitch": None}
        self.last_angles_deg = (0.0, 0.0)

    def reset(self) -> None:
        """Disarmed: the check stops, as PX4's when attitude control is off."""
        self.failed = False
        self._beyond_since = {"roll": None, "pitch": None}

    def step(self, t_s: float, q) -> bool:
        """One attitude sample; True at the moment a failure is detected (said then)."""
        roll, pitch, _ = to_euler(q)
        p = self.params
        checks = (("roll", roll, p["FD_FAIL_R"], p["FD_FAIL_R_TTRI"]),
                  ("pitch", pitch, p["FD_FAIL_P"], p["FD_FAIL_P_TTRI"]))
        flagged = False
        for axis, angle, limit_deg, ttri_s in checks:
            beyond = limit_deg > 0.0 and abs(angle) > math.radians(limit_deg)
            if not beyond:
                self._beyond_since[axis] = None
                continue
            since = self._beyond_since[axis]
            if since is None:
                self._beyond_since[axis] = since = t_s
            if t_s - since >= ttri_s:
                flagged = True
        self.last_angles_deg = (math.degrees(roll), math.degrees(pitch))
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

"""Motor failures the simulator applies, and the ground impact that ends a flight as a crash.

**Failures** come over the sim link as ``MAV_CMD_INJECT_FAILURE`` (the controller forwards what
a ground station sends it, as PX4's commander hands the command to its simulator), with PX4's
parameters (``src/modules/commander/failure_detector/FailureInjector.cpp``): param1 the unit,
``FAILURE_UNIT_SYSTEM_MOTOR`` (101); param2 the type; param3 the instance, 1..4 a motor, 0 all.
Types:

- ``FAILURE_TYPE_OK`` (0): the motor works again;
- ``FAILURE_TYPE_OFF`` (1): the motor stops (its command is 0; the rotor spins down through the
  motor lag);
- ``FAILURE_TYPE_STUCK`` (2): the motor holds the speed it has now, whatever it is commanded;
- ``FAILURE_TYPE_WRONG`` (4) with param4 = P in (0, 100): the motor gives P % of the thrust it is
  commanded (its rotor speed scaled by sqrt(P / 100), thrust and drag torque being quadratic in
  it), so also P % of its full thrust: ArduPilot's ``SIM_ENGINE_MUL``. param4 is this project's
  (PX4 sends 0 there and has no reduced-thrust type): WRONG without it is denied.

The answer is the ``COMMAND_ACK`` the simulator sends back (ACCEPTED, DENIED for a bad motor or
percentage, UNSUPPORTED for another unit or type).

**Crash.** When the vehicle reaches the ground from the air faster than ``CRASH_SPEED_M_S``
(vertically or horizontally) or tilted more than ``CRASH_TILT_DEG``, it has crashed: the
simulator says so (``STATUSTEXT`` CRITICAL to the controller, a line on its stdout, the truth
CSV's ``crash`` column) and the wreck stays where it hit, its motors dead. A landing descends at
0.5-1 m/s; a drop from the calibration fixture's 0.5 m lands at 3.1 m/s, not a crash; a descent
under the parachute (``sitl.canopy``, 4.5 m/s by design) is a recovery and is not checked.
"""
from __future__ import annotations

import math

MAV_CMD_INJECT_FAILURE = 420
FAILURE_UNIT_SYSTEM_MOTOR = 101
FAILURE_TYPE_OK, FAILURE_TYPE_OFF, FAILURE_TYPE_STUCK, FAILURE_TYPE_WRONG = 0, 1, 2, 4
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED = 0, 2, 3
MAV_SEVERITY_CRITICAL, MAV_SEVERITY_WARNING, MAV_SEVERITY_NOTICE, MAV_SEVERITY_INFO = 2, 4, 5, 6
N_MOTORS = 4
CRASH_SPEED_M_S = 4.0
CRASH_TILT_DEG = 60.0


class MotorFaults:
    """The failure of each motor: None (working), ``("off",)``, ``("stuck", u)`` or ``("thrust", k)``."""

    def __init__(self) -> None:
        self.modes: list = [None] * N_MOTORS

    @property
    def any(self) -> bool:
        return self.modes.count(None) != len(self.modes)  # one C call: the simulator asks every step

    def inject(self, params, rotor_speeds_rad_s, s_max_rad_s: float) -> tuple[int, str]:
        """Apply one ``MAV_CMD_INJECT_FAILURE``'s params; (MAV_RESULT, a text saying what happened)."""
        unit, ftype, instance, pct = (float(params[i]) for i in range(4))
        if not all(math.isfinite(v) for v in (unit, ftype, instance)):
            return MAV_RESULT_DENIED, "failure: non-finite parameters"
        unit, ftype, instance = int(unit + 0.5), int(ftype + 0.5), int(instance + 0.5)
        if unit != FAILURE_UNIT_SYSTEM_MOTOR:
            return MAV_RESULT_UNSUPPORTED, f"failure: unit {unit} is not the simulator's"
        if ftype not in (FAILURE_TYPE_OK, FAILURE_TYPE_OFF, FAILURE_TYPE_STUCK, FAILURE_TYPE_WRONG):
            return MAV_RESULT_UNSUPPORTED, f"failure: motor failure type {ftype} unsupported"
        if not 0 <= instance <= N_MOTORS:
            return MAV_RESULT_DENIED, f"failure: no motor {instance} (1..{N_MOTORS}, 0 all)"
        if ftype == FAILURE_TYPE_WRONG and not (math.isfinite(pct) and 0.0 < pct < 100.0):
            return MAV_RESULT_DENIED, "failure: thrust needs param4 in (0, 100) %"
        motors = range(N_MOTORS) if instance == 0 else (instance - 1,)
        for i in motors:
            if ftype == FAILURE_TYPE_OK:
                self.modes[i] = None
            elif ftype == FAILURE_TYPE_OFF:
                self.modes[i] = ("off",)
            elif ftype == FAILURE_TYPE_STUCK:
                self.modes[i] = ("stuck", min(max(rotor_speeds_rad_s[i] / s_max_rad_s, 0.0), 1.0))
            else:
                self.modes[i] = ("thrust", math.sqrt(pct / 100.0))
        which = "all motors" if instance == 0 else f"motor {instance}"
        what = {FAILURE_TYPE_OK: "ok", FAILURE_TYPE_OFF: "off", FAILURE_TYPE_STUCK: "stuck",
                FAILURE_TYPE_WRONG: f"at {pct:g} % thrust"}[ftype]
        return MAV_RESULT_ACCEPTED, f"failure: {which} {what}"

    def apply(self, u: tuple) -> tuple:
        """The commands the motors get: ``u`` with each failure applied."""
        out = list(u)
        for i, m in enumerate(self.modes):
            if m is None:
                continue
            if m[0] == "off":
                out[i] = 0.0
            elif m[0] == "stuck":
                out[i] = m[1]
            else:
                out[i] = out[i] * m[1]
        return tuple(out)


def impact(x_before, x_after) -> tuple | None:
    """At the step the vehicle reached the ground from the air: (vertical speed m/s, horizontal
    speed m/s, tilt deg) just before; None when it did not touch down in this step."""
    if not (x_before[2] < 0.0 and x_after[2] == 0.0):
        return None
    qx, qy = x_before[4], x_before[5]
    cos_tilt = min(max(1.0 - 2.0 * (qx * qx + qy * qy), -1.0), 1.0)
    return x_before[9], math.hypot(x_before[7], x_before[8]), math.degrees(math.acos(cos_tilt))


def is_crash(vertical_m_s: float, horizontal_m_s: float, tilt_deg: float) -> bool:
    return vertical_m_s > CRASH_SPEED_M_S or horizontal_m_s > CRASH_SPEED_M_S or tilt_deg > CRASH_TILT_DEG

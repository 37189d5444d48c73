"""The vehicle's auxiliary outputs, on sim time: servos, relays, their repeat cycles, the
gripper, the winch and the parachute. Pure: no IO.

Outputs 1-4 are the motors. The auxiliary outputs 5-16 carry PWM (µs, 0 = not driven) and go
out in ``SERVO_OUTPUT_RAW`` servo5..16 and, normalised to [0, 1] ((pwm - 1000) / 1000), in
``HIL_ACTUATOR_CONTROLS`` controls[4..15] to the simulator. Fixed functions:

| output | function | PWM |
| --- | --- | --- |
| 9 | gripper | 1100 grabbed (closed), 1900 released (open: the simulator drops its ``--payload-kg`` load) |
| 10 | winch | 1500 stopped, 1000-2000 paying out / reeling in at -/+ the maximum rate |
| 11 | parachute | 1000 stowed, 2000 released (the simulator opens its drag canopy) |
| 13-16 | relays 0-3 | 1000 off, 2000 on |

Outputs 5-8 and 12 are free for ``DO_SET_SERVO``.
"""
from __future__ import annotations

from sitl.wire import CANOPY_CONTROL_INDEX, GRIPPER_CONTROL_INDEX

N_OUTPUTS = 16
FIRST_AUX = 5
GRIPPER_OUTPUT = GRIPPER_CONTROL_INDEX + 1  # 9: the simulator drops its --payload-kg load when it opens
WINCH_OUTPUT = 10
PARACHUTE_OUTPUT = CANOPY_CONTROL_INDEX + 1  # the simulator's canopy channel (controls[10])
RELAY_OUTPUTS = (13, 14, 15, 16)
FIXED_OUTPUTS = frozenset({GRIPPER_OUTPUT, WINCH_OUTPUT, PARACHUTE_OUTPUT, *RELAY_OUTPUTS})
PWM_MIN, PWM_MAX = 800, 2200
PWM_OFF, PWM_ON = 1000, 2000
GRIPPER_GRAB_PWM, GRIPPER_RELEASE_PWM = 1100, 1900
WINCH_MAX_RATE_M_S = 1.0
WINCH_LINE_M = 30.0  # line on the drum
MAX_REPEAT_CYCLES = 1000


class Repeat:
    """``DO_REPEAT_SERVO`` / ``RELAY``: ``count`` cycles of ``period_s`` between two values
    (the first half at ``on``, the second back at ``off``)."""

    def __init__(self, output: int, on: int, off: int, count: int, period_s: float, t0_s: float) -> None:
        self.output, self.on, self.off = output, on, off
        self.count, self.period_s, self.t0_s = count, period_s, t0_s

    def value(self, t_s: float) -> int | None:
        """The output now, or None once the cycles are over (then it rests at ``off``)."""
        k, phase = divmod(t_s - self.t0_s, self.period_s)
        if k >= self.count:
            return None
        return self.on if phase < self.period_s / 2.0 else self.off


class Winch:
    """A line on a drum: its length follows a target or a rate, within the drum's rate."""

    def __init__(self) -> None:
        self.length_m = 0.0
        self.target_m: float | None = None
        self.target_rate_m_s = WINCH_MAX_RATE_M_S  # how fast it goes to ``target_m``
        self.rate_m_s = 0.0  # commanded (rate mode)
        self.speed_m_s = 0.0  # actual, + paying out
        self.locked = True

    def step(self, dt_s: float) -> None:
        if self.target_m is not None:
            err = self.target_m - self.length_m
            rate = self.target_rate_m_s
            step = max(-rate * dt_s, min(rate * dt_s, err))
            self.speed_m_s = step / dt_s if dt_s > 0 else 0.0
            self.length_m += step
            if abs(self.target_m - self.length_m) < 1e-9:
                self.target_m = None
                self.speed_m_s = 0.0
        elif not self.locked:
            self.speed_m_s = self.rate_m_s
            self.length_m = min(WINCH_LINE_M, max(0.0, self.length_m + self.rate_m_s * dt_s))
            if self.length_m in (0.0, WINCH_LINE_M):
                self.speed_m_s = 0.0
        else:
            self.speed_m_s = 0.0

    @property
    def pwm(self) -> int:
        return int(round(1500 - 500 * self.speed_m_s / WINCH_MAX_RATE_M_S))


class Actuators:
    def __init__(self) -> None:
        self.pwm = [0] * (N_OUTPUTS + 1)  # index = output number; 0 and 1-4 unused here
        self.relays = [False] * len(RELAY_OUTPUTS)
        self.repeats: dict[int, Repeat] = {}
        self.gripper_grabbed: bool | None = None  # None: never commanded
        self.winch = Winch()
        self.parachute_enabled = True
        self.parachute_released = False
        self.pwm[PARACHUTE_OUTPUT] = PWM_OFF
        self._t_s: float | None = None

    # ------------------------------------------------------------------ commands
    def set_servo(self, output: int, pwm: int) -> None:
        self.repeats.pop(output, None)
        self.pwm[output] = pwm

    def set_relay(self, relay: int, on: bool) -> None:
        out = RELAY_OUTPUTS[relay]
        self.repeats.pop(out, None)
        self.relays[relay] = on
        self.pwm[out] = PWM_ON if on else PWM_OFF

    def repeat_servo(self, output: int, pwm: int, count: int, period_s: float, t_s: float) -> None:
        off = self.pwm[output] or 1500
        self.repeats[output] = Repeat(output, pwm, off, count, period_s, t_s)

    def repeat_relay(self, relay: int, count: int, period_s: float, t_s: float) -> None:
        out = RELAY_OUTPUTS[relay]
        on = not self.relays[relay]  # toggle from where it is, as ArduPilot does
        self.repeats[out] = Repeat(out, PWM_ON if on else PWM_OFF, self.pwm[out] or PWM_OFF, count, period_s, t_s)

    def gripper(self, grab: bool) -> None:
        self.gripper_grabbed = grab
        self.pwm[GRIPPER_OUTPUT] = GRIPPER_GRAB_PWM if grab else GRIPPER_RELEASE_PWM

    def release_parachute(self) -> None:
        self.parachute_released = True
        self.pwm[PARACHUTE_OUTPUT] = PWM_ON

    # ------------------------------------------------------------------ the control step
    def step(self, t_s: float) -> None:
        dt = 0.0 if self._t_s is None else max(0.0, t_s - self._t_s)
        self._t_s = t_s
        if self.repeats:
            for out, rep in list(self.repeats.items()):
                v = rep.value(t_s)
                if v is None:
                    self.pwm[out] = rep.off
                    del self.repeats[out]
                else:
                    self.pwm[out] = v
                if out in RELAY_OUTPUTS:
                    self.relays[RELAY_OUTPUTS.index(out)] = self.pwm[out] == PWM_ON
        w = self.winch
        if dt > 0 and (w.target_m is not None or not w.locked or w.speed_m_s):
            w.step(dt)
        if w.target_m is not None or not w.locked or self.pwm[WINCH_OUTPUT]:
            self.pwm[WINCH_OUTPUT] = w.pwm

    @property
    def busy(self) -> bool:
        """Anything that changes with time (a step is needed)?"""
        w = self.winch
        return bool(self.repeats) or w.target_m is not None or not w.locked or w.speed_m_s != 0.0

    def aux_pwm(self) -> list[int]:
        """PWM of outputs 5..16 (0 = not driven)."""
        return self.pwm[FIRST_AUX:]

    def aux_controls(self) -> tuple | None:
        """controls[4..15] for the simulator ((pwm - 1000) / 1000, 0 when not driven), or None
        when every output is at rest (the simulator's fast path)."""
        vals = tuple(0.0 if p == 0 else min(1.0, max(0.0, (p - 1000) / 1000.0)) for p in self.pwm[FIRST_AUX:])
        return vals if any(vals) else None

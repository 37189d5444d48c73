"""Sensor calibration as PX4's commander runs it (``MAV_CMD_PREFLIGHT_CALIBRATION``), with PX4's
``[cal]`` STATUSTEXT protocol that QGroundControl and MAVSDK's calibration plugin parse:
``[cal] calibration started: 2 <type>``, ``[cal] progress <N>``, ``[cal] <side> orientation
detected``, ``[cal] <side> side calibration: progress <N>``, ``[cal] <side> side done, rotate to a
different side``, ``[cal] pending: ...``, ``[cal] calibration done: <type>`` /
``[cal] calibration failed: <why>`` / ``[cal] calibration cancelled``.

- gyro (param1 = 1): the mean rate over ``GYRO_SAMPLES`` still samples -> ``CAL_GYRO0_[XYZ]OFF``
  (refused with motion, as PX4: the spread of the samples must stay small).
- accelerometer (param5 = 1): the six sides (PX4's names: down = level, up = upside down, left,
  right, front = nose down, back = tail down), each detected from the gravity vector once the
  vehicle is still on it, averaged -> per-axis offset ``(a+ + a-)/2`` and scale ``2 g/(a+ - a-)``
  (``CAL_ACC0_*``).
- magnetometer (param2 = 1): the vehicle turned around the vertical axis of each of the six
  sides; a least-squares axis-aligned ellipsoid fit of all samples -> hard-iron offsets and
  per-axis scales (``CAL_MAG0_*``).
- level horizon (param5 = 2): the tilt of the calibrated specific force over a still second ->
  ``SENS_BOARD_X_OFF`` / ``Y_OFF`` (degrees), so the board reads level.
- all parameters 0: cancel the calibration in progress.

A calibration is refused while armed (DENIED) or while another runs (TEMPORARILY_REJECTED);
otherwise ACCEPTED at once and run on the IMU samples (sim time), as PX4 answers the command and
then calibrates in its worker. Turning the simulated vehicle: ``mavreact rig`` (the simulator's
calibration fixture). Waiting for the user to turn the vehicle times out after
``ORIENTATION_TIMEOUT_S`` of wall time.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from mavreact.control.law import WORLD_GRAVITY_M_S2
from mavreact.vehicle.commander.state_machine import MavResult
from mavreact.vehicle.simlink.correction import AXES, Calibration, correct

GYRO_SAMPLES = 500          # 2 s at 250 Hz
GYRO_MAX_SPREAD_RAD_S = 0.05
LEVEL_SAMPLES = 250
LEVEL_MAX_TILT_DEG = 20.0
SIDE_SAMPLES = 250          # per accelerometer side, once still
STILL_SAMPLES = 50          # the gravity vector steady this long: the vehicle rests on a side
STILL_TOLERANCE_M_S2 = 0.25  # standard deviation over the window (PX4's still threshold)
MAG_SIDE_TURN_RAD = 2.0 * math.pi * 0.9  # turned most of a revolution around the side's vertical axis
ORIENTATION_TIMEOUT_S = 60.0
SIDES = ("back", "front", "left", "right", "up", "down")  # PX4's order in "[cal] pending: ..."
SEV_INFO, SEV_CRITICAL = 6, 2


def detect_side(acc) -> str | None:
    """PX4's ``detect_orientation``: the side the vehicle rests on from the specific force (the
    axis pointing up reads +g), or None when no axis is within 3 m/s² of ±g and the others near 0."""
    for i, (plus, minus) in enumerate((("back", "front"), ("left", "right"), ("up", "down"))):
        others = [abs(acc[j]) for j in range(3) if j != i]
        if max(others) < 3.0:
            if abs(acc[i] - WORLD_GRAVITY_M_S2) < 3.0:
                return plus
            if abs(acc[i] + WORLD_GRAVITY_M_S2) < 3.0:
                return minus
    return None


def accel_solution(means: dict) -> tuple[tuple, tuple]:
    """(offsets, scales) from the mean specific force on each side (pure)."""
    up_axis = {"back": (0, 1), "front": (0, -1), "left": (1, 1), "right": (1, -1), "up": (2, 1), "down": (2, -1)}
    plus, minus = [0.0] * 3, [0.0] * 3
    for side, acc in means.items():
        axis, sign = up_axis[side]
        (plus if sign > 0 else minus)[axis] = acc[axis]
    offsets = tuple((plus[i] + minus[i]) / 2.0 for i in range(3))
    scales = tuple(2.0 * WORLD_GRAVITY_M_S2 / (plus[i] - minus[i]) for i in range(3))
    return offsets, scales


def ellipsoid_fit(points) -> tuple[tuple, tuple]:
    """Least-squares axis-aligned ellipsoid through ``points``: (centre, radii). Solves
    ``a x² + b y² + c z² + d x + e y + f z = 1`` (exact for points on a sphere, whatever part of
    it the turns covered)."""
    import numpy as np
    p = np.asarray(points, dtype=float)
    a = np.column_stack([p * p, p])
    sol, *_ = np.linalg.lstsq(a, np.ones(len(p)), rcond=None)
    quad, lin = sol[:3], sol[3:]
    if np.any(quad <= 0):
        raise ValueError("the samples do not lie on an ellipsoid")
    centre = -lin / (2.0 * quad)
    g = 1.0 + float(np.sum(lin * lin / (4.0 * quad)))
    radii = np.sqrt(g / quad)
    return tuple(float(c) for c in centre), tuple(float(r) for r in radii)


class _Routine:
    kind = ""

    def __init__(self, cal) -> None:
        self.cal = cal
        self._progress = -1

    def progress(self, pct: int, side: str | None = None) -> None:
        pct = max(0, min(100, int(pct)))
        if pct // 10 != self._progress // 10 or (pct == 100 and self._progress != 100):
            self._progress = pct
            self.cal.say(f"[cal] {side} side calibration: progress <{pct}>" if side else f"[cal] progress <{pct}>")


class GyroRoutine(_Routine):
    kind = "gyro"

    def __init__(self, cal) -> None:
        super().__init__(cal)
        self.samples = []

    def feed(self, imu, wall_s: float):
        self.samples.append(imu.gyro_frd_rad_s)
        self.progress(100 * len(self.samples) // GYRO_SAMPLES)
        if len(self.samples) < GYRO_SAMPLES:
            return None
        n = len(self.samples)
        mean = [sum(s[i] for s in self.samples) / n for i in range(3)]
        spread = max(max(abs(s[i] - mean[i]) for s in self.samples) for i in range(3))
        if spread > GYRO_MAX_SPREAD_RAD_S:
            return "motion during the gyro calibration, hold the vehicle still"
        for a, m in zip(AXES, mean):
            self.cal.params.set(f"CAL_GYRO0_{a}OFF", m)
        return ""


class LevelRoutine(_Routine):
    kind = "level"

    def __init__(self, cal) -> None:
        super().__init__(cal)
        self.samples = []

    def feed(self, imu, wall_s: float):
        c = Calibration.from_params(self.cal.params)
        acc, _, _ = correct(c, imu.acc_frd_m_s2, (0, 0, 0), (0, 0, 0))
        self.samples.append(acc)
        self.progress(100 * len(self.samples) // LEVEL_SAMPLES)
        if len(self.samples) < LEVEL_SAMPLES:
            return None
        n = len(self.samples)
        ax, ay, az = (sum(s[i] for s in self.samples) / n for i in range(3))
        roll = math.degrees(math.atan2(-ay, -az))
        pitch = math.degrees(math.atan2(ax, math.hypot(ay, az)))
        if abs(roll) > LEVEL_MAX_TILT_DEG or abs(pitch) > LEVEL_MAX_TILT_DEG:
            return f"the vehicle is tilted {roll:.0f} deg roll, {pitch:.0f} deg pitch: put it level"
        p = self.cal.params
        for name, delta in (("SENS_BOARD_X_OFF", roll), ("SENS_BOARD_Y_OFF", pitch)):
            p.set(name, max(-45.0, min(45.0, p[name] + delta)))
        return ""


class SidesRoutine(_Routine):
    """The six-sided procedures (accelerometer, magnetometer)."""

    def __init__(self, cal, wall_s: float) -> None:
        super().__init__(cal)
        self.done: dict = {}
        self.side = None
        self.still = []
        self.collected = []
        self.deadline = wall_s + ORIENTATION_TIMEOUT_S
        self.announce_pending()

    def announce_pending(self) -> None:
        pending = " ".join(s for s in SIDES if s not in self.done)
        self.cal.say(f"[cal] pending: {pending}")
        self.cal.say("[cal] hold vehicle still on a pending side")

    def feed(self, imu, wall_s: float):
        acc = imu.acc_frd_m_s2
        if self.side is None:
            if wall_s > self.deadline:
                return "timeout: no new side detected, turn the vehicle onto a pending side"
            self.still.append(acc)
            if len(self.still) > STILL_SAMPLES:
                self.still.pop(0)
            if len(self.still) < STILL_SAMPLES:
                return None
            n = len(self.still)
            mean = [sum(s[i] for s in self.still) / n for i in range(3)]
            spread = max(math.sqrt(sum((s[i] - mean[i]) ** 2 for s in self.still) / n) for i in range(3))
            side = detect_side(mean)
            if spread > STILL_TOLERANCE_M_S2 or side is None:  # PX4: a still vehicle, dispersion < 0.25 m/s²
                return None
            if side in self.done:
                self.cal.say(f"[cal] {side} side already completed")
                self.still = []
                return None
            self.side, self.collected, self._progress, self._window = side, [], -1, []
            self.cal.say(f"[cal] {side} orientation detected")
            self.start_side(side)
            return None
        if detect_side(self._recent(acc)) != self.side:
            self.cal.say(f"[cal] {self.side} side: moved off it, measuring again")
            self.side, self.still = None, []
            return None
        result = self.collect(imu)
        if result is None:
            return None
        self.done[self.side] = result
        self.progress(100, self.side)
        self.cal.say(f"[cal] {self.side} side done, rotate to a different side")
        self.side, self.still = None, []
        self.deadline = wall_s + ORIENTATION_TIMEOUT_S
        if len(self.done) == len(SIDES):
            return self.finish()
        self.announce_pending()
        return None


    def _recent(self, acc) -> tuple:
        """The mean of the last few readings (one noisy sample does not leave a side)."""
        self._window = (getattr(self, "_window", []) + [acc])[-10:]
        n = len(self._window)
        return tuple(sum(s[i] for s in self._window) / n for i in range(3))


class AccelRoutine(SidesRoutine):
    kind = "accel"

    def start_side(self, side: str) -> None:
        self.cal.say(f"[cal] Hold still, measuring {side} side")

    def collect(self, imu):
        self.collected.append(imu.acc_frd_m_s2)
        self.progress(100 * len(self.collected) // SIDE_SAMPLES, self.side)
        if len(self.collected) < SIDE_SAMPLES:
            return None
        n = len(self.collected)
        mean = tuple(sum(s[i] for s in self.collected) / n for i in range(3))
        self.cal.say(f"[cal] {self.side} side result: [{mean[0]:.3f} {mean[1]:.3f} {mean[2]:.3f}]")
        return mean

    def finish(self):
        offsets, scales = accel_solution(self.done)
        if any(not 0.5 <= s <= 1.5 for s in scales) or any(abs(o) > 20.0 for o in offsets):
            return f"the accelerometer readings are implausible (scales {scales})"
        p = self.cal.params
        for a, o, s in zip(AXES, offsets, scales):
            p.set(f"CAL_ACC0_{a}OFF", o)
            p.set(f"CAL_ACC0_{a}SCALE", s)
        return ""


class MagRoutine(SidesRoutine):
    kind = "mag"

    def __init__(self, cal, wall_s: float) -> None:
        self.samples = []
        super().__init__(cal, wall_s)

    def start_side(self, side: str) -> None:
        self.turned = 0.0
        self.last_t = None
        self.cal.say("[cal] Rotate vehicle around the detected side")  # PX4's text, cut to one STATUSTEXT

    def collect(self, imu):
        axis = {"back": 0, "front": 0, "left": 1, "right": 1, "up": 2, "down": 2}[self.side]
        if self.last_t is not None:
            self.turned += abs(imu.gyro_frd_rad_s[axis]) * (imu.time_usec - self.last_t) * 1e-6
        self.last_t = imu.time_usec
        self.samples.append(imu.mag_frd_gauss)
        self.progress(100 * self.turned / MAG_SIDE_TURN_RAD, self.side)
        return True if self.turned >= MAG_SIDE_TURN_RAD else None

    def finish(self):
        try:
            centre, radii = ellipsoid_fit(self.samples)
        except ValueError as exc:
            return str(exc)
        radius = sum(radii) / 3.0
        if not 0.05 < radius < 2.0 or max(radii) > 2.0 * min(radii):
            return f"the magnetometer fit is implausible (radii {', '.join(f'{r:.2f}' for r in radii)} gauss)"
        p = self.cal.params
        for a, c, r in zip(AXES, centre, radii):
            p.set(f"CAL_MAG0_{a}OFF", c)
            p.set(f"CAL_MAG0_{a}SCALE", max(0.1, min(10.0, radius / r)))
        return ""


class CalibrationService:
    """A vehicle service: the command, then the routine fed from the control steps. Its texts
    go to every link and to the sender of the command (``to``: admitted or not, as every answer):
    they are the command's answer, spread over the steps it takes."""

    _requester = None  # the command being answered (an Inbound)

    def __init__(self, ctx, clock=None) -> None:
        import time
        self.ctx = ctx
        self.params = ctx.params
        self.clock = clock or time.monotonic
        self.routine = None
        self._count = 0
        self.commands = {mavlink.MAV_CMD_PREFLIGHT_CALIBRATION: self.command}  # declared to the registry

    def say(self, text: str, severity: int = SEV_INFO) -> None:
        """One [cal] STATUSTEXT. The protocol's texts fit one message (50 characters), as PX4's
        calibration_log_info sends them: clients parse each message on its own."""
        self.ctx.statustext(text, severity, to=self._requester)

    def command(self, ctx, cmd, link):
        p1, p2, _, _, p5, _, _ = (x if isinstance(x, (int, float)) and math.isfinite(x) else 0 for x in cmd.params)
        if not any((p1, p2, p5)) and not any(cmd.params[2:4]) and not any(cmd.params[5:7]):
            if self.routine is not None:
                self.routine = None
                self._requester = ctx.requester()
                self.say("[cal] calibration cancelled")
            return MavResult.ACCEPTED, ""
        if self.ctx.autopilot.armed:
            return MavResult.DENIED, "[cal] calibration denied: system armed"
        if self.routine is not None:
            return MavResult.TEMPORARILY_REJECTED, "[cal] calibration denied: another calibration is running"
        if self.ctx.sensors is None or self.ctx.sensors.imu_count == 0:
            return MavResult.TEMPORARILY_REJECTED, "[cal] calibration denied: no sensor data yet"
        self._requester = ctx.requester()  # who gets this calibration's texts (a refusal keeps the running one's)
        now = self.clock()
        if p1 == 1:
            self.routine = GyroRoutine(self)
        elif p2 == 1:
            self.routine = None
            self.say("[cal] calibration started: 2 mag")
            self.routine = MagRoutine(self, now)
            self._count = self.ctx.sensors.imu_count
            return MavResult.ACCEPTED, ""
        elif p5 == 1:
            self.say("[cal] calibration started: 2 accel")
            self.routine = AccelRoutine(self, now)
            self._count = self.ctx.sensors.imu_count
            return MavResult.ACCEPTED, ""
        elif p5 == 2:
            self.routine = LevelRoutine(self)
        else:
            return MavResult.UNSUPPORTED, "[cal] calibration: only gyro, mag, accel and level are supported"
        self.say(f"[cal] calibration started: 2 {self.routine.kind}")
        self._count = self.ctx.sensors.imu_count
        return MavResult.ACCEPTED, ""

    def on_state(self, state, vehicle) -> None:
        r = self.routine
        if r is None:
            return
        sensors = vehicle.sensors
        if sensors.imu_count == self._count:
            return
        self._count = sensors.imu_count
        if vehicle.autopilot.armed:
            self.routine = None
            self.say("[cal] calibration failed: the vehicle was armed", SEV_CRITICAL)
            return
        outcome = r.feed(sensors.imu, self.clock())
        if outcome is None:
            return
        self.routine = None
        if outcome:
            self.say(f"[cal] calibration failed: {outcome}", SEV_CRITICAL)
        else:
            self.say(f"[cal] calibration done: {r.kind}")

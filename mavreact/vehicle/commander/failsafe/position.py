"""The estimator's events and PX4's position-loss failsafe, on sim time.

Run on every control step when the vehicle flies on the EKF (``EkfEstimator``):

- GPS fusion stopping (no fix fused for 0.5 s) is announced: the estimator dead-reckons on the
  IMU from there; GPS fused again is announced too.
- The IMU stopping (no gyro or no accelerometer sample within the sensor timeout) is announced
  as critical: the filter cannot predict, so its attitude, velocity and position stand still
  while the vehicle does not (ESTIMATOR_STATUS and SYS_STATUS clear their bits). With its one
  IMU the vehicle cannot be flown, as a PX4 vehicle with one IMU cannot.
- GPS fixes frozen (``estimation.frozen_gps``: repeated bit for bit while the baro moves) are
  announced as critical: they are refused, so GPS fusion stops as below; and their end.
- EKF2's bad vertical accelerometer flag (a stuck accelerometer: the baro and GPS agree the
  vehicle climbs or sinks away from the inertial solution) is announced as critical, and its end.
- The horizontal position turning invalid (``EstimatorHealth.position_valid``: no aiding for
  ``COM_POS_FS_DELAY``, or its 1-sigma beyond ``COM_POS_FS_EPH``) while armed in the air is PX4's
  "no global position" failsafe: the vehicle holds its altitude for ``COM_FAIL_ACT_T`` (PX4's
  hold before the action, so the pilot can take over), then lands (PX4's action without a
  position: land, with the descent held by the baro). A critical STATUSTEXT says why at each
  step; SYS_STATUS and ESTIMATOR_STATUS carry the cleared bits. Once counting down, the landing
  stands: a position that comes and goes during the hold (GPS rejected, accepted, rejected)
  neither puts it off nor says it again.
"""
from __future__ import annotations

from mavreact.protocol.modes import FlightMode
from mavreact.vehicle.commander.state_machine import LandedState
from mavreact.vehicle.navigator.plan import Hold

MAV_SEVERITY_CRITICAL, MAV_SEVERITY_WARNING, MAV_SEVERITY_INFO = 2, 4, 6
# The estimator's flags said once at each change: (EstimatorHealth attribute, its text and
# severity when it turns true, when it turns false), in the order they are said
FLAG_TEXTS = (
    ("bad_acc_vertical", ("EKF: bad vertical accel: height from baro and GPS", MAV_SEVERITY_CRITICAL),
     ("EKF: vertical accelerometer data consistent again", MAV_SEVERITY_INFO)),
    ("gps_frozen", ("EKF: GPS data frozen: the same fix repeats, not used", MAV_SEVERITY_CRITICAL),
     ("EKF: GPS data live again", MAV_SEVERITY_INFO)),
    ("gps_fusing", ("EKF: GPS fused: position aided", MAV_SEVERITY_INFO),
     ("EKF: GPS data stopped: dead reckoning on the IMU", MAV_SEVERITY_WARNING)),
)


class PositionFailsafe:
    def __init__(self, autopilot, params, statustext) -> None:
        self.autopilot = autopilot
        self.params = params
        self.statustext = statustext
        self._imu = ""  # the IMU units that stopped ("" all reporting)
        self._said = {name: False for name, _, _ in FLAG_TEXTS}  # each flag as last said
        self._valid = False
        self.land_at_s: float | None = None  # sim time the hold ends in a landing
        self.triggered = False

    def step(self, t_s: float, health) -> None:
        ap = self.autopilot
        gyro_ok, accel_ok = health.gyro_ok(), health.accel_ok()
        imu = "" if gyro_ok and accel_ok else " and ".join(
            n for n, ok in (("gyro", gyro_ok), ("accelerometer", accel_ok)) if not ok)
        if imu != self._imu:
            if imu:
                self.statustext(f"EKF: {imu} data stopped: no attitude estimate", MAV_SEVERITY_CRITICAL)
            else:
                self.statustext("EKF: IMU data back", MAV_SEVERITY_INFO)
            self._imu = imu
        said = self._said
        for name, on, off in FLAG_TEXTS:
            value = getattr(health, name)
            if value != said[name]:
                said[name] = value
                self.statustext(*(on if value else off))
        valid = health.position_valid
        if valid != self._valid:
            self._valid = valid
            if valid and self.triggered:
                self.statustext("EKF: position estimate valid again", MAV_SEVERITY_INFO)
            elif not valid and self.land_at_s is not None:
                pass  # lost again during the hold: the landing already counting down is not put off
            elif not valid and ap.armed and ap.landed == LandedState.IN_AIR and ap.mode is not FlightMode.LAND:
                self.triggered = True
                delay = self.params["COM_FAIL_ACT_T"]
                self.land_at_s = t_s + delay
                ap._enter(FlightMode.HOLD, Hold(ap._pos()))
                self.statustext(f"Failsafe: no global position (GPS lost): holding altitude, landing in "
                                f"{delay:g} s", MAV_SEVERITY_CRITICAL)
        if self.land_at_s is not None and t_s >= self.land_at_s:
            self.land_at_s = None
            if ap.armed and ap.mode is FlightMode.HOLD:
                ap.land()
                self.statustext("Failsafe: no global position: landing", MAV_SEVERITY_CRITICAL)

"""``--sensors`` and ``--estimator``: one definition for ``fly``, ``up`` and ``bench lockstep``.

``add_arguments(parser, sensors=..., estimator=...)`` declares both with the command's defaults
(``fly`` and ``up``: realistic sensors and the EKF; ``bench lockstep``: ideal and truth, the
figure it has always measured). Each command passes them on to its simulators (``--sensors``) and
controllers (``--estimator``).
"""
from __future__ import annotations

SENSOR_CHOICES = ("ideal", "realistic")
ESTIMATOR_CHOICES = ("truth", "ekf")


def add_arguments(p, sensors: str, estimator: str) -> None:
    p.add_argument("--sensors", choices=SENSOR_CHOICES, default=sensors,
                   help="the simulator's sensors: 'ideal' (exact readings) or 'realistic' (the airframe's error "
                        f"models: IMU noise and biases, magnetometer, baro drift, GPS wander) (default {sensors})")
    p.add_argument("--estimator", choices=ESTIMATOR_CHOICES, default=estimator,
                   help="what the controller flies on: 'truth' (the simulator's HIL_STATE_QUATERNION) or 'ekf' "
                        f"(the error-state EKF on HIL_SENSOR and HIL_GPS) (default {estimator})")

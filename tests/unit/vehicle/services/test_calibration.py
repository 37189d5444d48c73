"""The calibration maths against constructed sensors with known biases and scales, and the
routines' PX4 [cal] protocol on a fake vehicle."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mavreact.control.law import WORLD_GRAVITY_M_S2
from mavreact.vehicle.services import calibration as cal
from mavreact.vehicle.services.params import ParamTable
from mavreact.vehicle.simlink.correction import Calibration, correct
from mavreact.vehicle.simlink.sensors import ImuSample
from sitl.rig import SIDE_ATTITUDE_DEG

G = WORLD_GRAVITY_M_S2  # the plant's accelerometer reads the world's g at rest
UP = {"back": (G, 0, 0), "front": (-G, 0, 0), "left": (0, G, 0), "right": (0, -G, 0), "up": (0, 0, G), "down": (0, 0, -G)}


@pytest.mark.parametrize("side", list(UP))
def test_that_each_side_is_detected_from_the_gravity_vector(side):
    assert cal.detect_side(UP[side]) == side
    assert cal.detect_side((G * 0.7, G * 0.7, 0.0)) is None  # on an edge: no side


def test_that_the_six_side_solution_recovers_a_biased_scaled_accelerometer_and_correct_undoes_it():
    bias, scale = (0.3, -0.2, 0.5), (1.02, 0.97, 1.05)
    means = {s: tuple(f / k + b for f, k, b in zip(UP[s], scale, bias)) for s in UP}  # raw = f/scale + bias
    off, sc = cal.accel_solution(means)
    assert off == pytest.approx(bias) and sc == pytest.approx(scale)
    c = Calibration(off, sc, (0, 0, 0), (0, 0, 0), (1, 1, 1), (0, 0, 0))
    for s in UP:
        assert correct(c, means[s], (0, 0, 0), (0, 0, 0))[0] == pytest.approx(UP[s])


def test_that_the_ellipsoid_fit_finds_hard_iron_offsets_and_axis_scales():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(400, 3))
    field = 0.48 * v / np.linalg.norm(v, axis=1)[:, None]
    centre, radii = (0.05, -0.08, 0.12), (0.5, 0.45, 0.52)
    raw = field / 0.48 * np.array(radii) + np.array(centre)
    c, r = cal.ellipsoid_fit(raw)
    assert c == pytest.approx(centre, abs=1e-9) and r == pytest.approx(radii, abs=1e-9)


class _Ctx:
    def __init__(self):
        self.params = ParamTable()
        self.texts = []

    def statustext(self, text, severity=6, to=None):
        self.texts.append(text)


def _imu(t_us, acc=(0.0, 0.0, -G), gyro=(0.001, -0.002, 0.003)):
    return ImuSample(t_us, acc, gyro, (0.21, 0.018, 0.43), 955.0, 488.0, 20.0, 0x1FFF)


def test_that_the_gyro_routine_stores_the_mean_rate_and_reports_progress():
    svc = cal.CalibrationService.__new__(cal.CalibrationService)
    ctx = _Ctx()
    svc.ctx, svc.params, svc.routine = ctx, ctx.params, None
    r = cal.GyroRoutine(svc)
    outcome = None
    for k in range(cal.GYRO_SAMPLES):
        outcome = r.feed(_imu(k * 4000), 0.0)
    assert outcome == ""
    assert [ctx.params[f"CAL_GYRO0_{a}OFF"] for a in "XYZ"] == pytest.approx([0.001, -0.002, 0.003])
    assert ctx.texts[0] == "[cal] progress <0>" and ctx.texts[-1] == "[cal] progress <100>"


def test_that_a_moving_vehicle_fails_the_gyro_calibration():
    svc = cal.CalibrationService.__new__(cal.CalibrationService)
    ctx = _Ctx()
    svc.ctx, svc.params = ctx, ctx.params
    r = cal.GyroRoutine(svc)
    outcome = None
    for k in range(cal.GYRO_SAMPLES):
        outcome = r.feed(_imu(k * 4000, gyro=(0.5 * math.sin(k / 20), 0, 0)), 0.0)
    assert outcome and "motion" in outcome and ctx.params["CAL_GYRO0_XOFF"] == 0.0


def test_that_the_rig_sides_put_the_right_axis_up():
    from sitl.quaternion import from_euler
    from sitl.sensors import specific_force_frd
    for side, rpy in SIDE_ATTITUDE_DEG.items():
        q = from_euler(*(math.radians(a) for a in rpy))
        assert cal.detect_side(specific_force_frd(q, (0.0, 0.0, 0.0), G)) == side


def test_that_the_magnetometer_routine_stores_its_fit_in_cal_mag0():
    """The hard iron and the axis scales land in PX4's CAL_MAG0_{X,Y,Z}{OFF,SCALE}: the parameters
    the sensor correction reads (a misspelt name would store nothing QGroundControl or the EKF sees)."""
    svc = cal.CalibrationService.__new__(cal.CalibrationService)
    ctx = _Ctx()
    svc.ctx, svc.params = ctx, ctx.params
    r = cal.MagRoutine.__new__(cal.MagRoutine)
    r.cal = svc
    rng = np.random.default_rng(2)
    v = rng.normal(size=(400, 3))
    centre, radii = (0.05, -0.08, 0.12), (0.5, 0.45, 0.52)
    r.samples = [tuple(row) for row in v / np.linalg.norm(v, axis=1)[:, None] * np.array(radii) + np.array(centre)]
    assert r.finish() == ""
    mean_radius = sum(radii) / 3.0
    assert [ctx.params[f"CAL_MAG0_{a}OFF"] for a in "XYZ"] == pytest.approx(centre, abs=1e-6)
    assert [ctx.params[f"CAL_MAG0_{a}SCALE"] for a in "XYZ"] == pytest.approx([mean_radius / x for x in radii], abs=1e-6)

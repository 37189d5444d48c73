"""``EkfEstimator``: the EKF fed by the IMU and GPS samples of the sim link, as the vehicle flies on it.

The vehicle calls ``on_imu(sample)`` and ``on_gps(sample)`` for every sample it keeps (SI samples,
``mavreact.estimation.samples``, decoded from HIL_SENSOR / HIL_GPS by
``mavreact.vehicle.simlink.sensors`` after any injected fault), then ``update(hil_state)`` once per
exchange, as it calls the truth estimator: it returns the ``VehicleState`` the law flies on,
or None while the filter is aligning.

- **Alignment** (on the ground, at rest): 1 s of IMU and magnetometer samples give the tilt (mean
  specific force), the heading (levelled magnetometer plus ``EKF2_MAG_DECL``), the gyro bias
  (mean rate, as PX4's at-rest gyro calibration learns it) and the baro reference; the horizontal
  position starts at the latest GPS fix (the origin when there is none). The window starts again
  if the vehicle moves. Until GPS is used the filter holds that position (constant position mode).
- **Running**: the nominal state is integrated at every IMU sample, the covariance every
  ``EKF2_PREDICT_US``; baro height and magnetic heading are fused at 25 Hz, GPS position and
  velocity at each fix once the fix has passed EKF2's checks (3-D fix, ``EKF2_REQ_NSATS``,
  ``EKF2_REQ_EPH/EPV``) for 10 s. Without a fused fix for 0.5 s the filter dead-reckons.
- The body rates the law sees are the gyro's minus the estimated bias; position, velocity and
  attitude are the nominal state's. ``health`` (``mavreact.estimation.health``) reports it.
"""
from __future__ import annotations

import math

from mavreact.control.law import WORLD_GRAVITY_M_S2
from mavreact.estimation.samples import GpsSample, ImuSample
from mavreact.estimation.state import LocalFrame, VehicleState, state_from_hil
from sitl.geodesy import Home, metres_per_degree

from .ekf import (
    IBA,
    IBB,
    IBG,
    IP,
    ITH,
    IV,
    ErrorStateEkf,
    Leveller,
    NoiseModel,
    mag_heading,
    quat_from_euler,
    quat_to_dcm,
    tilt_from_accel,
    yaw_of,
)
from .frozen_gps import FrozenFixWatch
from .health import EstimatorHealth
from .params import ALIGN_US, AUX_PERIOD_US, GPS_HEALTHY_US, GPS_TIMEOUT_US, EkfConfig

HIL_ACCEL, HIL_GYRO, HIL_MAG, HIL_BARO = 0x007, 0x038, 0x1C0, 0x200 | 0x800 | 0x1000
HIL_ALL = HIL_ACCEL | HIL_GYRO | HIL_MAG | HIL_BARO  # what the simulator sends in every HIL_SENSOR
REST_ACC_TOL_M_S2 = 1.0  # |specific force| within this of g, and
REST_GYRO_TOL_RAD_S = 0.1  # rates below this: at rest (alignment)
FAKE_POS_GROUND_M = 0.5  # constant position mode before the first GPS fix is used
GPS_REJECT_RESET_US = 1_000_000  # GPS rejected this long: reset velocity and position to it
# the baro (the height reference, EKF2_HGT_REF) rejected this long: reset the height to it
# (EKF2's hgt_fusion_timeout_max, 5 s, then its reset to the reference sensor). GPS height does
# not hold it off: fused with its wander's inflated variance it barely moves the height.
BARO_REJECT_RESET_US = 5_000_000
# EKF2's bad vertical accelerometer check (Ekf::estimateInertialNavFallingLikelihood, PX4-Autopilot
# src/modules/ekf2/EKF/height_control.cpp): the inertial solution is falling (only falling: a positive
# innovation, predicted minus measured down) when one reference's normalised innovation
# ``innov / sqrt(innov_var)`` passes VERT_INNOV_TEST_LIM while a reference of another kind passes
# VERT_INNOV_TEST_MIN (EKF2's vert_innov_test_lim 3 and vert_innov_test_min 1, EKF/common.h). The
# references are EKF2's: the baro height (PRESSURE), and the GPS height and the GPS down velocity
# (both of kind GNSS, so they never confirm each other: only the baro confirms a GPS one and the
# other way round). Each innovation variance is the filter's state variance plus the observation
# variance EKF2 fuses with its noise defaults (params_barometer.yaml EKF2_BARO_NOISE 3.5 m;
# params_gnss.yaml EKF2_GPS_V_NOISE 0.3 m/s and EKF2_GPS_P_NOISE 0.5 m):
# - baro: EKF2_BARO_NOISE^2;
# - GPS down velocity: (1.5 max(sacc, EKF2_GPS_V_NOISE))^2 (aid_sources/gnss/gnss_velocity.cpp,
#   ``vel_obs_var(vel_var, vel_var, vel_var * sq(1.5f))``; HIL_GPS carries no sacc, so the noise);
# - GPS height: max(vacc, 1.5 EKF2_GPS_P_NOISE)^2 (aid_sources/gnss/gnss_height_control.cpp, "1.5 as a
#   typical ratio of vacc/hacc"; vacc is the fix's epv).
# Those are sized for real airframes; our filter's own figures are the simulated sensors'
# (params.py), against which a 3-and-1 sigma test fires on sensor noise alone (about 90 times an
# hour), so the check takes EKF2's (BADACC_*_NOISE_*) with the filter's own state variance. The
# filter then trusts the accelerometer far less (BADACC_ACCEL_NOISE, EKF2's BADACC_BIAS_PNOISE) for
# at least BADACC_PROBATION_US after the last such sample, so the measurements carry the vertical.
# A stuck accelerometer in a hover shows in no innovation until the vehicle has begun to fall
# (about 11 s after the fault, seeded): PX4 catches it first in its sensors' data validator
# (DataValidator::put, src/modules/sensors/data_validator/DataValidator.cpp): each axis whose value
# is within 1e-6 of the last adds one to a counter the three axes share, an axis that differs sets it
# to 0, and confidence() flags ERROR_FLAG_STALE_DATA once the counter is above
# VALUE_EQUAL_COUNT_DEFAULT (100, DataValidator.hpp: "accumulated also between axes";
# voted_sensors_update.cpp sets another threshold only for the magnetometer, 1000). A reading stuck
# on all three axes is stale at its 34th repeat (102 > 100). PX4 skips the check when SIH's noise
# scale is zero (constant data expected); ours counts only while the gyro's reading moves, for the
# same reason (a noise-free simulated accelerometer at rest repeats itself).
ACCEL_EQUAL_COUNT_MAX = 100
ACCEL_EQUAL_EPS = 1e-6
VERT_INNOV_TEST_LIM = 3.0
VERT_INNOV_TEST_MIN = 1.0
BADACC_BARO_NOISE_M = 3.5
BADACC_GPS_VD_NOISE_M_S = 1.5 * 0.3
BADACC_GPS_HGT_NOISE_M = 1.5 * 0.5  # the floor: the fix's epv when larger
BADACC_ACCEL_NOISE = 4.9  # m/s^2
BADACC_PROBATION_US = 10_000_000
HEADING_EPS_RAD = 1e-4  # step of the heading Jacobian's finite differences
GEODETIC_REFRESH = 25  # recompute the geodetic fix every this many states (linear in between)


class EkfEstimator:
    """The error-state EKF as the vehicle's estimator (see the module docstring)."""

    kind = "ekf"
    reads_sensors = True

    def __init__(self, origin: Home, params, use_bias_states: bool = True) -> None:
        self.frame = LocalFrame(origin)
        self.origin = origin
        self.params = params
        self.cfg = EkfConfig.from_params(params)
        self.use_bias_states = use_bias_states
        self.ekf: ErrorStateEkf | None = None
        self.health = EstimatorHealth()
        self.last: VehicleState | None = None  # the truth of the last exchange (HIL_STATE_QUATERNION), lazily
        self._last_msg = None
        self.estimate: VehicleState | None = None
        self._align: list = []
        self._last_imu_us: int | None = None
        self._gyro = (0.0, 0.0, 0.0)
        self._sums = [0.0] * 6  # accelerometer and gyro readings summed over the prediction interval
        self._acc_n = 0
        self._pred_dt = 0.0
        self._next_aux_us = 0
        self._baro_ref_m: float | None = None
        self._mag_ned: tuple | None = None
        self._fake_pos: tuple | None = None
        self._gps_started = False
        self._last_gps_ne: tuple | None = None
        self._gps_rejected_since_us: int | None = None
        self.resets = 0  # velocity/position resets to GPS after rejected fixes
        self.height_resets = 0  # height resets to the baro after rejected heights
        self._height_fused_us: int | None = None  # sim time the baro height was last fused
        self._gps_vd_test = None  # (sim time, innovation with EKF2's sign, filter variance) of the last GPS down velocity
        self._bad_acc_until_us = 0
        self._last_acc = None  # the last accelerometer reading, and DataValidator's equal-value count
        self._acc_equal = 0
        self._gps_hgt_test = None  # (sim time, innovation with EKF2's sign, filter variance, noise) of the last GPS height
        self._gps_good_since_us: int | None = None
        self._last_gps_fused_us: int | None = None
        self._geo_count = 0
        self._geo_anchor = None  # (pos_ned, lat, lon, alt)
        self._m_per_deg = metres_per_degree(origin.lat_deg)
        self.innovations = {"vel": (0.0, 0.0, 0.0), "pos": (0.0, 0.0, 0.0), "baro": 0.0, "heading": 0.0}
        self.gps_fixes = 0
        self.in_air = None  # in_air.InAirStart: start from the first samples, the vehicle flies
        self.started_in_air = False
        self._first_baro_seen = False  # the first baro sample decides between the ground and the air
        self._frozen_gps = FrozenFixWatch()
        self._baro_alt_m: float | None = None  # the last baro altitude fused (AMSL), for the frozen-GPS check
        self._seed = None  # stored.StoredEstimate: the estimate to start from after a restart, if fresh
        self._gps_trusted_until_us = -1  # started from a stored estimate: a good fix until then is used at once
        self.started_from_store = False

    def start_in_air(self, after_s: float, window_s: float) -> None:
        """The vehicle is flying (a restarted controller's storage says so): start from the first
        samples stamped within ``window_s`` of sim time after ``after_s`` (``in_air``)."""
        from .in_air import InAirStart
        if self.ekf is None:
            self.in_air = InAirStart(int(after_s * 1e6), int(window_s * 1e6))

    def start_from_stored(self, stored) -> None:
        """A restarted controller's stored estimate (``stored.StoredEstimate``): the filter starts
        from it at its first IMU sample if that is at most ``stored.FRESH_S`` of sim time later
        (``stored.fresh_gap_s``), else as it would without it."""
        if self.ekf is None:
            self._seed = stored

    def stored_estimate(self, wall_s: float):
        """The estimate to store (``stored.StoredEstimate``), None while the filter is not running."""
        from .stored import of_filter
        return of_filter(self, wall_s)

    @property
    def in_air_pending(self) -> bool:
        """Waiting for the first samples of an in-air start (the vehicle holds hover thrust)."""
        return self.ekf is None and self.in_air is not None

    # ----------------------------------------------------------------- inputs
    def on_imu(self, msg: ImuSample) -> None:
        """One IMU sample, calibrated as the vehicle hands it over (``simlink.correction.HilCorrector``
        applies CAL_* / SENS_BOARD_* before the estimator, as PX4's sensors module feeds EKF2)."""
        t = msg.time_usec
        prev = self._last_imu_us
        fields = msg.fields_updated
        ekf = self.ekf
        h = self.health
        if fields == HIL_ALL and ekf is not None and prev is not None and t > prev:
            h.all_time_us = t  # the lockstep case: every sensor in this sample, the filter running
        else:
            if prev is not None and t < prev:  # sim time went back: a new simulation
                self.__init__(self.origin, self.params, self.use_bias_states)  # align again, on the ground
                prev, ekf, h = None, None, self.health
            self._stamp(h, t, fields)
            if ekf is None:
                if self._seed is not None and fields & (HIL_GYRO | HIL_ACCEL) == HIL_GYRO | HIL_ACCEL:
                    from .stored import fresh_gap_s
                    seed, self._seed = self._seed, None
                    gap = fresh_gap_s(seed, t, self.origin)
                    if gap is not None:
                        self._start_from_stored(seed, gap, msg)
                        return
                if self.in_air is not None and not self.in_air.applies(t):
                    self.in_air = None  # a stored flight of another simulation: the sensors decide
                if not self._first_baro_seen and fields & HIL_BARO:
                    self._first_baro_seen = True
                    self._cue_in_air(msg)
                if self.in_air is not None:
                    self._in_air_sample(msg, fields)
                else:
                    self._aligning(msg, fields)
                return
            if prev is None or t <= prev or fields & (HIL_GYRO | HIL_ACCEL) != HIL_GYRO | HIL_ACCEL:
                self._last_imu_us = t
                return  # no interval yet, or an IMU without gyro or accelerometer: nothing to integrate
        self._last_imu_us = t
        dt = (t - prev) * 1e-6
        acc, gyro = msg.acc_frd_m_s2, msg.gyro_frd_rad_s
        ax, ay, az = acc
        gx, gy, gz = gyro
        # PX4's DataValidator (see ACCEL_EQUAL_COUNT_MAX): an accelerometer repeating its reading
        # while the gyro's moves is stale (stuck), and EKF2 then has no vertical accelerometer to trust
        la = self._last_acc
        if la is not None and gyro != self._gyro:
            n = self._acc_equal
            n = n + 1 if abs(ax - la[0]) < ACCEL_EQUAL_EPS else 0
            n = n + 1 if abs(ay - la[1]) < ACCEL_EQUAL_EPS else 0
            n = n + 1 if abs(az - la[2]) < ACCEL_EQUAL_EPS else 0
            self._acc_equal = n
            if n > ACCEL_EQUAL_COUNT_MAX:
                self._bad_acc_until_us = t + BADACC_PROBATION_US
        else:
            self._acc_equal = 0
        self._last_acc = acc
        self._gyro = (gx, gy, gz)
        ekf.predict_nominal(ax, ay, az, gx, gy, gz, dt)
        s = self._sums
        s[0] += ax; s[1] += ay; s[2] += az; s[3] += gx; s[4] += gy; s[5] += gz  # noqa: E702
        self._acc_n += 1
        self._pred_dt += dt
        if self._pred_dt * 1e6 >= self.cfg.predict_us - 1:
            n = 1.0 / self._acc_n
            ekf.predict_covariance((s[0] * n, s[1] * n, s[2] * n), (s[3] * n, s[4] * n, s[5] * n), self._pred_dt)
            self._sums, self._acc_n, self._pred_dt = [0.0] * 6, 0, 0.0
        if t >= self._next_aux_us:
            self._next_aux_us = t + AUX_PERIOD_US
            self._fuse_aux(msg, fields)
            if self._last_gps_fused_us is not None and t - self._last_gps_fused_us > GPS_TIMEOUT_US:
                h.gps_fusing = False

    @staticmethod
    def _stamp(h, t: int, fields: int) -> None:
        """The times of the sensors present in a sample whose fields are not all there."""
        if fields & HIL_GYRO == HIL_GYRO:
            h.gyro_time_us = t
        if fields & HIL_ACCEL == HIL_ACCEL:
            h.accel_time_us = t
        if fields & HIL_MAG == HIL_MAG:
            h.mag_time_us = t
        if fields & HIL_BARO:
            h.baro_time_us = t

    def on_gps(self, msg: GpsSample) -> None:
        t = msg.time_usec
        h = self.health
        cfg = self.cfg
        eph = msg.eph_m if msg.eph_m is not None else math.inf
        epv = msg.epv_m if msg.epv_m is not None else math.inf
        ok = msg.fix_type >= 3 and msg.satellites >= cfg.req_nsats and eph <= cfg.req_eph and epv <= cfg.req_epv
        from .in_air import flying_by_baro
        baro = self._baro_alt_m
        flying = baro is not None and flying_by_baro(baro, self.origin.alt_m)
        h.gps_frozen = self._frozen_gps.update(msg, t, baro, flying)
        ok = ok and not h.gps_frozen
        h.gps_time_us = t
        h.gps_fix_ok = ok
        if not ok:
            self._gps_good_since_us = None
            return
        if self._gps_good_since_us is None:  # started from a stored estimate: the flight was on GPS
            self._gps_good_since_us = t - GPS_HEALTHY_US if t <= self._gps_trusted_until_us else t
        h.gps_checks_passed = t - self._gps_good_since_us >= GPS_HEALTHY_US
        ekf = self.ekf
        if ekf is None and self.in_air is not None:
            self._in_air_fix(msg, eph, epv)
            return
        if ekf is None and self._last_gps_ne is not None:
            return  # aligning: one fix is enough to start from
        pos = self.frame.to_ned(msg.lat_deg, msg.lon_deg, msg.alt_m)
        if ekf is None or not h.gps_checks_passed:
            self._last_gps_ne = (pos[0], pos[1])  # where the filter starts (and holds) before GPS is used
            return
        vel = msg.vel_ned_m_s
        sig_h = max(cfg.gps_p_noise, eph)
        sig_v = max(cfg.gps_p_noise, epv)
        if not self._gps_started:  # EKF2 resets the horizontal position to GPS when GPS fusion starts
            self._gps_started = True
            ekf.reset_horizontal_position(pos[0], pos[1], sig_h * sig_h)
        gps_dt = 0.1 if h.gps_period_s is None else h.gps_period_s
        if h.last_gps_fix_us is not None and t > h.last_gps_fix_us:
            gps_dt = h.gps_period_s = (t - h.last_gps_fix_us) * 1e-6
        h.last_gps_fix_us = t
        inflate = max(1.0, 2.0 * cfg.gps_p_tau_s / gps_dt)
        rv = cfg.gps_v_noise * cfg.gps_v_noise
        fused_any = False
        vel_ratio = 0.0
        innov_v = []
        vd_var = float(ekf.P[IV + 2, IV + 2])
        for i in range(3):
            innov, ratio, fused = ekf.fuse_scalar_unit(IV + i, vel[i], ekf.v[i], rv, cfg.gps_v_gate)
            innov_v.append(innov)
            vel_ratio = max(vel_ratio, ratio)
            fused_any |= fused
            if i == 2:  # the down axis, for the bad vertical accelerometer check (EKF2's sign and noise)
                self._gps_vd_test = (t, -innov, vd_var)
        innov_p = []
        pos_h_ratio = pos_v_ratio = 0.0
        for i in range(3):
            sig = sig_h if i < 2 else sig_v
            if i == 2:  # GPS height, for the bad vertical accelerometer check (EKF2's sign and noise)
                pd_var = float(ekf.P[IP + 2, IP + 2])
            innov, ratio, fused = ekf.fuse_scalar_unit(IP + i, pos[i], ekf.p[i], sig * sig * inflate, cfg.gps_p_gate,
                                                       gate_var=sig * sig)
            innov_p.append(innov)
            if i == 2:
                self._gps_hgt_test = (t, -innov, pd_var, max(epv, BADACC_GPS_HGT_NOISE_M))
            if i < 2:
                pos_h_ratio = max(pos_h_ratio, ratio)
            else:
                pos_v_ratio = max(pos_v_ratio, ratio)
            fused_any |= fused
        ekf.symmetrise()
        if fused_any or self._gps_rejected_since_us is None:
            self._gps_rejected_since_us = None if fused_any else t
        elif t - self._gps_rejected_since_us > GPS_REJECT_RESET_US:
            # EKF2: GPS rejected by its innovation gates for too long: the filter, not GPS, is wrong
            ekf.reset_velocity(vel, rv)
            ekf.reset_horizontal_position(pos[0], pos[1], sig_h * sig_h)
            self._gps_rejected_since_us = None
            self.resets += 1
        self.innovations["vel"] = tuple(innov_v)
        self.innovations["pos"] = tuple(innov_p)
        h.vel_ratio, h.pos_horiz_ratio = vel_ratio, pos_h_ratio
        h.gps_hgt_ratio = pos_v_ratio
        self.gps_fixes += 1
        if fused_any:
            self._last_gps_fused_us = t
            h.gps_fusing = True
            h.last_aiding_us = t

    def _fuse_aux(self, msg: ImuSample, fields: int) -> None:
        ekf, cfg, h = self.ekf, self.cfg, self.health
        t = msg.time_usec
        if h.last_aiding_us is None or t - h.last_aiding_us > GPS_TIMEOUT_US:
            # no aiding: PX4's constant position mode, a fake fix at the last known position keeps
            # tilt and velocity from drifting (tight on the ground before GPS, EKF2_NOAID_NOISE after)
            if self._fake_pos is None:
                self._fake_pos = (ekf.p[0], ekf.p[1])
            r = FAKE_POS_GROUND_M if h.last_aiding_us is None else self.params["EKF2_NOAID_NOISE"]
            for i in range(2):
                ekf.fuse_scalar_unit(IP + i, self._fake_pos[i], ekf.p[i], r * r, 1e6)
        else:
            self._fake_pos = None
        if fields & HIL_BARO and self._baro_ref_m is not None:
            self._baro_alt_m = msg.pressure_alt_m
            height = msg.pressure_alt_m - self._baro_ref_m
            r = cfg.baro_noise * cfg.baro_noise
            P = ekf.P
            baro_var = float(P[IBB, IBB] - 2.0 * P[IBB, IP + 2] + P[IP + 2, IP + 2])
            innov, ratio, fused = ekf.fuse_baro(height, r, cfg.baro_gate)
            self.innovations["baro"] = innov
            h.pos_vert_ratio = ratio
            # EKF2's baro innovation is predicted minus measured down: ours, measured minus predicted up
            self._check_vertical_accel(t, innov, baro_var)
            if fused or self._height_fused_us is None:
                self._height_fused_us = t
            elif t - self._height_fused_us > BARO_REJECT_RESET_US:
                # the height reference refused for that long: the filter's height is what is wrong
                ekf.reset_height(ekf.bb - height, r)
                self._height_fused_us = t
                self.height_resets += 1
        if fields & HIL_MAG == HIL_MAG and self._mag_ned is not None:
            q = ekf.q
            roll, pitch = _roll_pitch(q)
            lev = Leveller(roll, pitch, cfg.declination_rad)
            yaw_m = lev.heading(*msg.mag_frd_gauss)
            # the predicted reading of the field and the heading it gives, and that heading's
            # sensitivity to each attitude error (first order: R(dθ)^T m = m - dθ x m)
            mx, my, mz = _ned_to_body(q, self._mag_ned)
            heading = lev.heading
            y0 = heading(mx, my, mz)
            e = HEADING_EPS_RAD
            h3 = ((heading(mx, my + e * mz, mz - e * my) - y0) / e,
                  (heading(mx - e * mz, my, mz + e * mx) - y0) / e,
                  (heading(mx + e * my, my - e * mx, mz) - y0) / e)
            innov = (yaw_m - y0 + math.pi) % (2.0 * math.pi) - math.pi
            innov, ratio, _ = ekf.fuse_heading(innov, h3, cfg.head_noise * cfg.head_noise, cfg.hdg_gate)
            self.innovations["heading"] = innov
            h.mag_ratio = ratio

    def _check_vertical_accel(self, t: int, baro_innov_m: float, baro_var_m2: float) -> None:
        """EKF2's bad vertical accelerometer check (see BADACC_*), at each baro fusion:
        ``baro_innov_m`` is the baro's innovation, positive when the filter is below it (EKF2's
        sign), ``baro_var_m2`` the filter's variance of the predicted baro height."""
        vd, gh, h = self._gps_vd_test, self._gps_hgt_test, self.health
        # GPS counts while it is being fused (EKF2's flags.gps, flags.gps_hgt): fixes every gate
        # rejects (a frozen receiver) are no reference for the accelerometer
        gps_falling = []
        if h.gps_fusing and vd is not None and t - vd[0] <= GPS_TIMEOUT_US:
            gps_falling.append(vd[1] / math.sqrt(max(0.0, vd[2]) + BADACC_GPS_VD_NOISE_M_S ** 2))
        if h.gps_fusing and gh is not None and t - gh[0] <= GPS_TIMEOUT_US:
            gps_falling.append(gh[1] / math.sqrt(max(0.0, gh[2]) + gh[3] ** 2))
        if gps_falling:
            baro_falling = baro_innov_m / math.sqrt(max(0.0, baro_var_m2) + BADACC_BARO_NOISE_M ** 2)
            gnss = max(gps_falling)  # the GNSS kind's most falling reference: it pairs only with the baro
            if ((baro_falling > VERT_INNOV_TEST_LIM and gnss > VERT_INNOV_TEST_MIN)
                    or (gnss > VERT_INNOV_TEST_LIM and baro_falling > VERT_INNOV_TEST_MIN)):
                self._bad_acc_until_us = t + BADACC_PROBATION_US
        bad = t < self._bad_acc_until_us
        if bad != h.bad_acc_vertical:
            h.bad_acc_vertical = bad
            self.ekf.set_accel_noise(BADACC_ACCEL_NOISE if bad else self.cfg.accel_noise)

    def _aligning(self, msg: ImuSample, fields: int) -> None:
        if fields & (HIL_ACCEL | HIL_GYRO | HIL_MAG) != HIL_ACCEL | HIL_GYRO | HIL_MAG or not fields & HIL_BARO:
            return
        acc = msg.acc_frd_m_s2
        gyro = msg.gyro_frd_rad_s
        at_rest = abs(math.sqrt(sum(a * a for a in acc)) - WORLD_GRAVITY_M_S2) < REST_ACC_TOL_M_S2 and \
            max(abs(w) for w in gyro) < REST_GYRO_TOL_RAD_S
        if not at_rest:
            self._align.clear()
            return
        self._align.append((msg.time_usec, acc, gyro, msg.mag_frd_gauss, msg.pressure_alt_m))
        if msg.time_usec - self._align[0][0] >= ALIGN_US:
            self._start(self._align)
            self._align = []

    def _start(self, window) -> None:
        n = len(window)
        def mean(k):
            return tuple(sum(s[k][i] for s in window) / n for i in range(3))
        acc, gyro, mag = mean(1), mean(2), mean(3)
        baro = sum(s[4] for s in window) / n
        roll, pitch = tilt_from_accel(acc)
        yaw = mag_heading(mag, roll, pitch, self.cfg.declination_rad)
        q = quat_from_euler(roll, pitch, yaw)
        cfg = self.cfg
        pos_d0 = self.origin.alt_m - baro  # the baro's AMSL reading puts the vehicle in the local frame
        self._baro_ref_m = baro + pos_d0  # so the baro height -p_d starts at the estimate
        gyro_sigma = cfg.gyro_noise / math.sqrt(n)
        p0 = ([1.0, 1.0, 0.5] + [0.1] * 3 + [0.03, 0.03, 0.05] + [max(gyro_sigma, 3e-4)] * 3 + [0.2] * 3 + [0.5])
        north, east = self._last_gps_ne if self._last_gps_ne is not None else (0.0, 0.0)
        ekf = ErrorStateEkf((north, east, pos_d0), (0.0, 0.0, 0.0), q, NoiseModel(
            cfg.gyro_noise, cfg.accel_noise, cfg.gyro_bias_noise, cfg.accel_bias_noise), [v * v for v in p0],
            self.use_bias_states)
        if self.use_bias_states:
            ekf.bg = list(gyro)  # at rest the mean rate is the bias (PX4's at-rest gyro calibration)
        self.ekf = ekf
        self._mag_ned = _body_to_ned(q, mag)  # the field as aligned: what the heading's Jacobian uses
        self._last_imu_us = window[-1][0]
        self._next_aux_us = window[-1][0]
        self.health.aligned_us = window[-1][0]
        self.health.tilt_aligned = self.health.yaw_aligned = True

    def catch_up(self) -> None:
        """The filter's deferred covariance work (``ErrorStateEkf.settle``): the vehicle calls
        this once an exchange's controls are out, while the simulator integrates the next step."""
        ekf = self.ekf
        if ekf is not None:
            ekf.settle()

    # ----------------------------------------------------------------- start from a stored estimate (stored)
    def _start_from_stored(self, seed, gap_s: float, msg: ImuSample) -> None:
        """Start at ``msg`` from ``seed`` carried over ``gap_s`` (``stored.carried``): GPS is then fused
        through its gates from the first good fix on (no reset onto it: the position is the estimate)."""
        from .stored import carried
        cfg = self.cfg
        pos, P = carried(seed, gap_s)
        ekf = ErrorStateEkf(pos, seed.vel_ned_m_s, seed.q, NoiseModel(
            cfg.gyro_noise, cfg.accel_noise, cfg.gyro_bias_noise, cfg.accel_bias_noise), [0.0] * len(P),
            self.use_bias_states)
        if self.use_bias_states:
            ekf.bg, ekf.ba = list(seed.gyro_bias), list(seed.accel_bias)
        else:
            P[IBG:IBA + 3, :] = 0.0
            P[:, IBG:IBA + 3] = 0.0
        ekf.bb = seed.baro_bias_m
        ekf.P = P
        self.ekf = ekf
        t = msg.time_usec
        self._baro_ref_m = self.origin.alt_m  # baro height = -p_d + b_baro, as after any start
        self._mag_ned = tuple(seed.mag_ned)
        self._last_imu_us = self._next_aux_us = t
        self._gyro = tuple(msg.gyro_frd_rad_s)
        self._gps_started = True  # the position is the estimate: GPS goes through the gates
        self._last_gps_ne = (pos[0], pos[1])
        self._gps_trusted_until_us = t + GPS_HEALTHY_US
        h = self.health
        h.aligned_us = t
        h.tilt_aligned = h.yaw_aligned = True
        h.gps_fusing = True
        h.last_aiding_us = self._last_gps_fused_us = t
        self.in_air = None
        self.started_in_air = True
        self.started_from_store = True

    # ----------------------------------------------------------------- in-air start (in_air)
    def _cue_in_air(self, msg: ImuSample) -> None:
        """No storage said the vehicle flies, but its first baro reading puts it in the air: start
        there (``in_air.flying_by_baro``) rather than cut the motors for a ground alignment."""
        from .in_air import CUE_WINDOW_S, flying_by_baro
        if self.in_air is None and flying_by_baro(msg.pressure_alt_m, self.origin.alt_m):
            self.start_in_air(msg.time_usec * 1e-6, CUE_WINDOW_S)

    def _in_air_sample(self, msg: ImuSample, fields: int) -> None:
        start = self.in_air
        if fields & (HIL_ACCEL | HIL_GYRO | HIL_MAG) != HIL_ACCEL | HIL_GYRO | HIL_MAG or not fields & HIL_BARO:
            return
        start.add(msg.time_usec, msg.acc_frd_m_s2, msg.gyro_frd_rad_s, msg.mag_frd_gauss, msg.pressure_alt_m)
        self._in_air_try()

    def _in_air_fix(self, msg: GpsSample, eph: float, epv: float) -> None:
        t = msg.time_usec
        if self._gps_good_since_us is not None:  # the flight was on GPS: a good fix is used at once
            self._gps_good_since_us = min(self._gps_good_since_us, t - GPS_HEALTHY_US)
            self.health.gps_checks_passed = True
        pos = self.frame.to_ned(msg.lat_deg, msg.lon_deg, msg.alt_m)
        self.in_air.fix = (t, pos, msg.vel_ned_m_s, eph, epv)
        self._in_air_try()

    def _in_air_try(self) -> None:
        from .in_air import initial_state
        start = self.in_air
        if not start.ready():
            return
        cfg = self.cfg
        sample = start.sample
        pos, vel, q, p0, mag = initial_state(sample, start.fix, self.origin.alt_m, cfg)
        self.ekf = ErrorStateEkf(pos, vel, q, NoiseModel(cfg.gyro_noise, cfg.accel_noise, cfg.gyro_bias_noise,
                                                         cfg.accel_bias_noise), p0, self.use_bias_states)
        t = sample[0]
        self._baro_ref_m = self.origin.alt_m  # baro height = -p_d, as after a ground alignment
        self._mag_ned = _body_to_ned(q, mag)
        self._last_imu_us = self._next_aux_us = t
        self._gps_started = True  # the position is the fix already
        self._last_gps_ne = (pos[0], pos[1])
        h = self.health
        h.aligned_us = t
        h.tilt_aligned = h.yaw_aligned = True
        h.gps_fusing = True
        h.last_aiding_us = self._last_gps_fused_us = start.fix[0]
        h.last_gps_fix_us = start.fix[0]
        self.in_air = None
        self.started_in_air = True

    # ----------------------------------------------------------------- output
    def update(self, msg, odometry=None) -> VehicleState | None:
        """The state the law flies on for this exchange (None while aligning)."""
        self._last_msg = msg
        self.last = None
        ekf = self.ekf
        if ekf is None:
            self.estimate = None
            return None
        bg = ekf.bg
        g = self._gyro
        pos = (ekf.p[0], ekf.p[1], ekf.p[2])
        lat, lon, alt = self._geodetic(pos)
        est = VehicleState(int(msg.time_usec), pos, (ekf.v[0], ekf.v[1], ekf.v[2]), ekf.q,
                           (g[0] - bg[0], g[1] - bg[1], g[2] - bg[2]), lat, lon, alt)
        self.estimate = est
        h = self.health
        if h.now_us + AUX_PERIOD_US <= msg.time_usec:  # validity and accuracies at 25 Hz
            h.update_validity(int(msg.time_usec), self)
        return est

    def truth(self) -> VehicleState | None:
        """The ground truth of the last exchange (decoded on demand: the law does not need it)."""
        if self.last is None and self._last_msg is not None:
            self.last = state_from_hil(self._last_msg, self.frame)
        return self.last

    def _geodetic(self, pos) -> tuple:
        a = self._geo_anchor
        self._geo_count += 1
        if a is None or self._geo_count >= GEODETIC_REFRESH:
            self._geo_count = 0
            lat, lon, alt = self.frame.to_geodetic(pos)
            self._geo_anchor = (pos, lat, lon, alt)
            return lat, lon, alt
        p0, lat, lon, alt = a
        m_lat, m_lon = self._m_per_deg
        return lat + (pos[0] - p0[0]) / m_lat, lon + (pos[1] - p0[1]) / m_lon, alt - (pos[2] - p0[2])

    def sigmas(self) -> dict:
        """1-sigma of the estimate: position, velocity (NED), attitude (body), biases."""
        import numpy as np
        d = np.sqrt(np.maximum(np.diag(self.ekf.P), 0.0)).tolist()
        return {"pos": d[IP:IP + 3], "vel": d[IV:IV + 3], "att": d[ITH:ITH + 3], "gyro_bias": d[IBG:IBG + 3],
                "accel_bias": d[IBA:IBA + 3], "baro_bias": d[IBB]}

    def heading_rad(self) -> float:
        return yaw_of(self.ekf.q)


def _body_to_ned(q, v) -> tuple:
    r = quat_to_dcm(q)
    return (r[0] * v[0] + r[1] * v[1] + r[2] * v[2], r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
            r[6] * v[0] + r[7] * v[1] + r[8] * v[2])


def _ned_to_body(q, v) -> tuple:
    r = quat_to_dcm(q)
    return (r[0] * v[0] + r[3] * v[1] + r[6] * v[2], r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
            r[2] * v[0] + r[5] * v[1] + r[8] * v[2])


def _roll_pitch(q) -> tuple[float, float]:
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch

"""A 16-state error-state extended Kalman filter: attitude, velocity, position, gyro and
accelerometer biases and the barometer's offset, from IMU, magnetometer heading, baro and GPS.

What it follows:

- **The error-state formulation of Sola (2017), "Quaternion kinematics for the error-state
  Kalman filter", sec. 5 and 7** (local angular error): the nominal state ``p, v, q, b_g, b_a``
  is integrated from the IMU in plain floats; the filter estimates the small error
  ``dx = [dp, dv, dtheta, db_g, db_a, db_baro]`` (16), whose covariance ``P`` is propagated with
  ``F = I + A dt`` (Sola eq. 270):
  ``dp' = dv``, ``dv' = -R [a]x dtheta - R db_a``, ``dtheta' = -[w]x dtheta - db_g``, biases random walks;
  after each correction the error is injected into the nominal state and reset to zero (eq. 282-286;
  the reset Jacobian is the identity to first order, as Sola notes is usual).
- **PX4's EKF2 for the schedule and the measurements**: the covariance is predicted on
  accumulated IMU intervals of about ``EKF2_PREDICT_US`` (10 ms, as EKF2 does), the nominal state
  at every IMU sample (PX4's output predictor plays that role); measurements are fused as
  sequential scalar updates (EKF2 fuses each GPS/baro axis separately); heading from the
  magnetometer (EKF2_MAG_TYPE 1, "heading"); each innovation passes a gate before it is fused,
  and its *test ratio* ``innov^2 / (gate^2 S)`` is what ESTIMATOR_STATUS reports.
- **A 16th state for the baro offset**, as EKF2 keeps a baro bias: the baro reads ``-p_d + b_baro``,
  so the drift of the sensor goes into ``b_baro`` while GPS height holds the absolute level.

Speed (the lockstep loop runs this at 250 Hz): the nominal integration is plain Python floats;
the covariance is a 16x16 numpy array whose prediction uses the structure of ``F`` (block
products only where ``F`` differs from the identity) and whose scalar updates with a unit
measurement row (GPS, baro) are a column, a scalar and one outer product. The covariance
prediction and each fusion's last rank-one update are *deferred*: nothing reads ``P`` before the
next measurement, so they wait for ``settle()``, which the vehicle calls once the exchange's
controls are out (the simulator integrates meanwhile, on the other CPU); every reader of ``P``
settles first, so the numbers are those of doing it at once, bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from mavreact.control.law import WORLD_GRAVITY_M_S2

N_STATES = 16
IP, IV, ITH, IBG, IBA, IBB = 0, 3, 6, 9, 12, 15  # block offsets of the error state


def _wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def quat_to_dcm(q) -> tuple:
    """Body->NED rotation matrix (row-major 9-tuple) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
            2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
            2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))


def quat_from_euler(roll: float, pitch: float, yaw: float) -> tuple:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def quat_mul_rotvec(q, rx: float, ry: float, rz: float) -> tuple:
    """``q ⊗ Exp(r)`` (exact exponential), normalised."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a < 1e-9:
        dw, dx, dy, dz = 1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz
    else:
        s = math.sin(0.5 * a) / a
        dw, dx, dy, dz = math.cos(0.5 * a), rx * s, ry * s, rz * s
    w, x, y, z = q
    nw = w * dw - x * dx - y * dy - z * dz
    nx = w * dx + x * dw + y * dz - z * dy
    ny = w * dy - x * dz + y * dw + z * dx
    nz = w * dz + x * dy - y * dx + z * dw
    n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    return (nw * n, nx * n, ny * n, nz * n)


def yaw_of(q) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def tilt_from_accel(acc_frd_m_s2) -> tuple[float, float]:
    """(roll, pitch) rad of a vehicle at rest whose accelerometer reads ``acc`` (FRD, m/s²):
    the specific force at rest is ``R^T (0, 0, -g)`` = ``g (sin θ, -sin φ cos θ, -cos φ cos θ)``."""
    fx, fy, fz = acc_frd_m_s2
    return math.atan2(-fy, -fz), math.atan2(fx, math.sqrt(fy * fy + fz * fz))


def mag_heading(mag_frd, roll: float, pitch: float, declination_rad: float) -> float:
    """Yaw (rad) from a magnetometer reading levelled by ``roll``/``pitch``, plus the declination."""
    return Leveller(roll, pitch, declination_rad).heading(*mag_frd)


class Leveller:
    """``mag_heading`` at one tilt, its sines and cosines taken once (the heading fusion asks
    for four headings at the same tilt)."""

    __slots__ = ("cp", "cr", "decl", "spcr", "spsr", "sr")

    def __init__(self, roll: float, pitch: float, declination_rad: float) -> None:
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        self.cr, self.sr, self.cp, self.spsr, self.spcr = cr, sr, cp, sp * sr, sp * cr
        self.decl = declination_rad

    def heading(self, mx: float, my: float, mz: float) -> float:
        # R_y(pitch) R_x(roll) m: the field in the yaw-only (levelled) frame
        lx = self.cp * mx + self.spsr * my + self.spcr * mz
        ly = self.cr * my - self.sr * mz
        return (math.atan2(-ly, lx) + self.decl + math.pi) % (2.0 * math.pi) - math.pi


class NoiseModel:
    """The filter's process noise, as EKF2's parameters mean it: the sigma of the IMU's rate
    (``gyro`` rad/s, ``accel`` m/s²) and of the biases' rates (``gyro_bias`` rad/s², ``accel_bias``
    m/s³, ``baro_bias`` m/s) over one prediction interval ``dt``: each adds ``(sigma dt)^2``."""

    __slots__ = ("accel", "accel_bias", "baro_bias", "gyro", "gyro_bias")

    def __init__(self, gyro=0.003, accel=0.03, gyro_bias=4.0e-4, accel_bias=0.06, baro_bias=0.05) -> None:
        self.gyro, self.accel, self.gyro_bias, self.accel_bias = gyro, accel, gyro_bias, accel_bias
        self.baro_bias = baro_bias


class ErrorStateEkf:
    """The filter's maths. ``predict_nominal`` at every IMU sample, ``predict_covariance`` on the
    accumulated interval, ``fuse_*`` for the measurements; ``use_bias_states`` False freezes the
    IMU biases (the consistency test's broken filter)."""

    def __init__(self, pos_ned_m, vel_ned_m_s, q, noise: NoiseModel, p0_diag, use_bias_states: bool = True) -> None:
        self.p = list(pos_ned_m)
        self.v = list(vel_ned_m_s)
        self.q = tuple(q)
        self.bg = [0.0, 0.0, 0.0]
        self.ba = [0.0, 0.0, 0.0]
        self.bb = 0.0  # baro offset, m
        self.noise = noise
        self.use_bias_states = use_bias_states
        self._P = np.diag(np.asarray(p0_diag, dtype=float))
        if not use_bias_states:
            self._P[IBG:IBA + 3, :] = 0.0
            self._P[:, IBG:IBA + 3] = 0.0
        # covariance work taken off the lockstep's critical path (``settle``): a prediction
        # (acc, gyro, dt, q, bg, ba) and/or the last rank-one update of a fusion (k, ph, symmetrise)
        self._pending_prediction: tuple | None = None
        self._pending_update: tuple | None = None
        self._F9 = np.eye(N_STATES)[:9].copy()  # the rows of F that differ from the identity
        cols = N_STATES
        self._f_idx = np.array([r * cols + c for r in (3, 4, 5) for c in (6, 7, 8)]
                               + [r * cols + c for r in (6, 7, 8) for c in (6, 7, 8)]
                               + ([r * cols + c for r in (3, 4, 5) for c in (12, 13, 14)] if use_bias_states else []),
                               dtype=np.intp)
        self._tmp9 = np.empty((9, N_STATES))
        self._tmp16 = np.empty((N_STATES, 9))
        self._outer = np.empty((N_STATES, N_STATES))
        self._f_dt = None
        self._eye3 = np.eye(3)
        self.acc_ned = (0.0, 0.0, 0.0)  # the last nominal acceleration (m/s², NED)

    # ----------------------------------------------------------------- the covariance, settled
    @property
    def P(self) -> np.ndarray:
        """The error covariance (16x16), with any deferred work applied first."""
        if self._pending_prediction is not None or self._pending_update is not None:
            self.settle()
        return self._P

    @P.setter
    def P(self, value) -> None:
        self.settle()
        self._P = np.asarray(value, dtype=float)

    def settle(self) -> None:
        """Apply the covariance work deferred so far, in the order it was asked for.

        ``predict_covariance`` and the last scalar update of a fusion leave their covariance
        arithmetic pending: nothing needs it before the next measurement, and the vehicle calls
        this (through ``EkfEstimator.catch_up``) once the exchange's controls are out, while the
        simulator integrates. Every reader of ``P`` settles first, so the result is the same as
        doing it at once."""
        u = self._pending_update
        if u is not None:
            self._pending_update = None
            k, ph, sym = u
            np.multiply(k[:, None], ph, out=self._outer)  # P -= k ph^T (np.outer's products)
            self._P -= self._outer
            if sym:
                P = self._P
                P += P.T
                P *= 0.5
        pr = self._pending_prediction
        if pr is not None:
            self._pending_prediction = None
            self._predict_covariance_now(*pr)

    def position_variances(self) -> tuple[float, float, float]:
        """The diagonal of ``P``'s position block (m²), without settling deferred work: from a
        pending scalar update exactly as ``settle`` will compute it, from a pending prediction as
        ``P_pp + dt (P_pv + P_vp) + dt² P_vv`` (the position rows of ``F`` are ``[I, I dt, 0]``
        and ``Q`` adds nothing to them; equal to the settled value to float rounding)."""
        P = self._P
        u = self._pending_update
        if u is not None:
            k, ph = u[0], u[1]
            return (float(P[0, 0] - k[0] * ph[0]), float(P[1, 1] - k[1] * ph[1]), float(P[2, 2] - k[2] * ph[2]))
        pr = self._pending_prediction
        if pr is not None:
            dt = pr[2]
            d = P.diagonal()
            out = []
            for i in range(3):
                j = i + IV
                out.append(float(d[i] + dt * (P[i, j] + P[j, i]) + dt * dt * d[j]))
            return out[0], out[1], out[2]
        return float(P[0, 0]), float(P[1, 1]), float(P[2, 2])

    # ----------------------------------------------------------------- prediction
    def predict_nominal(self, ax: float, ay: float, az: float, gx: float, gy: float, gz: float, dt: float) -> None:
        """Integrate the nominal state over one IMU sample (Sola eq. 260, plain floats): specific
        force ``a`` (m/s², FRD) and rates ``g`` (rad/s, FRD) as read, less the estimated biases."""
        bg, ba = self.bg, self.ba
        ax -= ba[0]
        ay -= ba[1]
        az -= ba[2]
        w, x, y, z = self.q
        # R(q) a, the rows of quat_to_dcm written out
        xx, yy, zz = x * x, y * y, z * z
        an = (1.0 - 2.0 * (yy + zz)) * ax + 2.0 * (x * y - w * z) * ay + 2.0 * (x * z + w * y) * az
        ae = 2.0 * (x * y + w * z) * ax + (1.0 - 2.0 * (xx + zz)) * ay + 2.0 * (y * z - w * x) * az
        ad = 2.0 * (x * z - w * y) * ax + 2.0 * (y * z + w * x) * ay + (1.0 - 2.0 * (xx + yy)) * az + WORLD_GRAVITY_M_S2
        p, v = self.p, self.v
        h = 0.5 * dt * dt
        v0, v1, v2 = v
        p[0] += v0 * dt + an * h
        p[1] += v1 * dt + ae * h
        p[2] += v2 * dt + ad * h
        v[0] = v0 + an * dt
        v[1] = v1 + ae * dt
        v[2] = v2 + ad * dt
        self.acc_ned = (an, ae, ad)
        # q ⊗ [1, w dt / 2], renormalised (the exponential to first order: |w dt| < 0.05 rad here)
        hx, hy, hz = 0.5 * (gx - bg[0]) * dt, 0.5 * (gy - bg[1]) * dt, 0.5 * (gz - bg[2]) * dt
        nw = w - x * hx - y * hy - z * hz
        nx = x + w * hx + y * hz - z * hy
        ny = y - x * hz + w * hy + z * hx
        nz = z + x * hy - y * hx + w * hz
        n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.q = (nw * n, nx * n, ny * n, nz * n)

    def predict_covariance(self, acc_mean_frd, gyro_mean_frd, dt: float) -> None:
        """``P <- F P F^T + Q`` over ``dt`` with the interval's mean IMU readings (bias-corrected),
        at the attitude and biases of now; the arithmetic is deferred to ``settle``."""
        if self._pending_prediction is not None or self._pending_update is not None:
            self.settle()
        self._pending_prediction = (acc_mean_frd, gyro_mean_frd, dt, self.q, tuple(self.bg), tuple(self.ba))

    def _predict_covariance_now(self, acc_mean_frd, gyro_mean_frd, dt: float, q, bg, ba) -> None:
        ax, ay, az = acc_mean_frd[0] - ba[0], acc_mean_frd[1] - ba[1], acc_mean_frd[2] - ba[2]
        wx, wy, wz = gyro_mean_frd[0] - bg[0], gyro_mean_frd[1] - bg[1], gyro_mean_frd[2] - bg[2]
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_dcm(q)
        if dt != self._f_dt:  # the blocks that depend on dt only, and Q
            self._set_dt_blocks(dt)
        # the entries of F that change with the state, written in one go (F9 row-major, 16 columns):
        # dv' = -R [a]x dtheta (rows 3-5, cols 6-8), dtheta' = -[w]x dtheta (rows 6-8, cols 6-8),
        # dv' = -R db_a (rows 3-5, cols 12-14)
        wxd, wyd, wzd = wx * dt, wy * dt, wz * dt
        vals = [-(r01 * az - r02 * ay) * dt, -(-r00 * az + r02 * ax) * dt, -(r00 * ay - r01 * ax) * dt,
                -(r11 * az - r12 * ay) * dt, -(-r10 * az + r12 * ax) * dt, -(r10 * ay - r11 * ax) * dt,
                -(r21 * az - r22 * ay) * dt, -(-r20 * az + r22 * ax) * dt, -(r20 * ay - r21 * ax) * dt,
                1.0, wzd, -wyd, -wzd, 1.0, wxd, wyd, -wxd, 1.0]
        if self.use_bias_states:
            vals += [-r00 * dt, -r01 * dt, -r02 * dt, -r10 * dt, -r11 * dt, -r12 * dt, -r20 * dt, -r21 * dt, -r22 * dt]
        F9 = self._F9
        F9.flat[self._f_idx] = vals
        # only the first 9 rows of F differ from the identity: P' = F P F^T in two block products
        P = self._P
        tmp = self._tmp9
        np.dot(F9, P, out=tmp)
        P[:9] = tmp
        np.dot(P, F9.T, out=self._tmp16)
        P[:, :9] = self._tmp16
        P.flat[self._q_idx] += self._q_val

    def _set_dt_blocks(self, dt: float) -> None:
        self._f_dt = dt
        F = self._F9
        F[IP:IP + 3, IV:IV + 3] = self._eye3 * dt
        if self.use_bias_states:
            F[ITH:ITH + 3, IBG:IBG + 3] = self._eye3 * -dt
        n = self.noise
        qv, qt = (n.accel * dt) ** 2, (n.gyro * dt) ** 2
        qg, qa = (n.gyro_bias * dt) ** 2, (n.accel_bias * dt) ** 2
        if not self.use_bias_states:
            qg = qa = 0.0
        q = [0.0] * N_STATES
        q[IV:IV + 3] = [qv] * 3
        q[ITH:ITH + 3] = [qt] * 3
        q[IBG:IBG + 3] = [qg] * 3
        q[IBA:IBA + 3] = [qa] * 3
        q[IBB] = (n.baro_bias * dt) ** 2
        self._q_idx = np.array([i * (N_STATES + 1) for i in range(N_STATES) if q[i] > 0.0], dtype=np.intp)
        self._q_val = np.array([v for v in q if v > 0.0])

    # ----------------------------------------------------------------- updates
    def _defer_update(self, k, ph) -> None:
        """``P -= k ph^T``, left for ``settle`` (the next reader of ``P`` applies it)."""
        self._pending_update = (k, ph, False)

    def _update_unit(self, i: int, innov: float, r_var: float) -> None:
        """Scalar update with the measurement row ``e_i`` (innovation already computed)."""
        P = self.P
        ph = P[:, i].copy()
        k = ph * (1.0 / (ph[i] + r_var))
        self._defer_update(k, ph)
        self._inject(k * innov)

    def fuse_scalar_unit(self, i: int, measured: float, predicted: float, r_var: float, gate: float,
                         gate_var: float | None = None) -> tuple[float, float, bool]:
        """Fuse one measurement of error-state component ``i``; returns (innovation, test ratio,
        fused). The test ratio uses ``gate_var`` (the measurement's own variance) when given."""
        innov = measured - predicted
        pii = self.P[i, i]
        ratio = innov * innov / (gate * gate * (pii + (r_var if gate_var is None else gate_var)))
        if ratio > 1.0:
            return innov, ratio, False
        self._update_unit(i, innov, r_var)
        return innov, ratio, True

    def fuse_baro(self, height_m: float, r_var: float, gate: float) -> tuple[float, float, bool]:
        """Baro height (m above the baro origin, up): ``h = -p_d + b_baro``; row ``-e_pd + e_bb``."""
        P = self.P
        innov = height_m - (-self.p[2] + self.bb)
        ph = P[:, IBB] - P[:, IP + 2]
        s = ph[IBB] - ph[IP + 2] + r_var
        ratio = innov * innov / (gate * gate * s)
        if ratio > 1.0:
            return innov, ratio, False
        k = ph / s
        self._defer_update(k, ph)
        self._inject(k * innov)
        return innov, ratio, True

    def fuse_heading(self, innov: float, h3, r_var: float, gate: float) -> tuple[float, float, bool]:
        """Magnetometer heading: ``innov`` = measured - predicted heading (wrapped), ``h3`` its
        sensitivity to ``dtheta`` (the caller's, which knows the field: the measured heading is
        levelled with the estimated tilt, so tilt errors enter it through the field's dip)."""
        P = self.P
        h = np.asarray(h3, dtype=float)
        ph = P[:, ITH:ITH + 3] @ h
        s = float(h @ ph[ITH:ITH + 3]) + r_var
        ratio = innov * innov / (gate * gate * s)
        if ratio > 1.0:
            return innov, ratio, False
        k = ph / s
        self._defer_update(k, ph)
        self._inject(k * innov)
        return innov, ratio, True

    def _inject(self, dx) -> None:
        """Add the error estimate to the nominal state (Sola eq. 282), then the error is zero."""
        dx = dx.tolist()
        p, v = self.p, self.v
        p[0] += dx[0]; p[1] += dx[1]; p[2] += dx[2]
        v[0] += dx[3]; v[1] += dx[4]; v[2] += dx[5]
        self.q = quat_mul_rotvec(self.q, dx[6], dx[7], dx[8])
        if self.use_bias_states:
            bg, ba = self.bg, self.ba
            bg[0] += dx[9]; bg[1] += dx[10]; bg[2] += dx[11]
            ba[0] += dx[12]; ba[1] += dx[13]; ba[2] += dx[14]
        self.bb += dx[15]

    def reset_horizontal_position(self, north_m: float, east_m: float, var_m2: float) -> None:
        """Jump the horizontal position to a fix, with that fix's variance and no correlations."""
        self.p[0], self.p[1] = north_m, east_m
        P = self.P
        P[0:2, :] = 0.0
        P[:, 0:2] = 0.0
        P[0, 0] = P[1, 1] = var_m2

    def set_accel_noise(self, sigma_m_s2: float) -> None:
        """The accelerometer's process noise from the next prediction on (Q is rebuilt)."""
        if sigma_m_s2 != self.noise.accel:
            self.noise.accel = sigma_m_s2
            self._f_dt = None

    def reset_height(self, down_m: float, var_m2: float) -> None:
        """Jump the down position to a measurement, with its variance and no correlations."""
        self.p[2] = down_m
        P = self.P
        P[IP + 2, :] = 0.0
        P[:, IP + 2] = 0.0
        P[IP + 2, IP + 2] = var_m2

    def reset_velocity(self, vel_ned_m_s, var_m2_s2: float) -> None:
        """Jump the velocity to a measurement, with its variance and no correlations."""
        self.v[:] = list(vel_ned_m_s)
        P = self.P
        P[IV:IV + 3, :] = 0.0
        P[:, IV:IV + 3] = 0.0
        for i in range(3):
            P[IV + i, IV + i] = var_m2_s2

    def symmetrise(self) -> None:
        """``P <- (P + P^T) / 2``, after any deferred update (itself deferred with it)."""
        u = self._pending_update
        if u is not None and self._pending_prediction is None:
            self._pending_update = (u[0], u[1], True)
            return
        P = self.P
        P += P.T
        P *= 0.5

    # ----------------------------------------------------------------- outputs
    def sigmas(self) -> tuple:
        """1-sigma of (pos NED, vel NED, attitude error body) from the diagonal of P."""
        d = np.sqrt(np.maximum(np.diag(self.P)[:9], 0.0)).tolist()
        return d

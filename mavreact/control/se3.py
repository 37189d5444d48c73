"""The geometric tracking controller on SE(3) of Lee, Leok and McClamroch (CDC 2010), as a
pure, array-generic function with the reactive law's inputs and outputs.

Frames: Lee's inertial frame has e3 pointing down and the thrust acting along −b3 (his
eq. 3: m v̇ = m g e3 − f R e3), which is exactly this codebase's NED inertial frame and FRD
body frame; ``R`` is the body→NED rotation of the quaternion ``q``. No conversion is needed.

With e_x = x − x_d, e_v = v − v_d (his eqs. 6-7)::

    A   = −k_x e_x − k_v e_v − m g e3 + m ẍ_d
    f   = −A · R e3                                   (thrust, N; clipped at 0 here)
    b3d = −A / ‖A‖,  b2d = (b3d × b1d) / ‖b3d × b1d‖,  R_d = [b2d × b3d, b2d, b3d]
    e_R = ½ (R_dᵀ R − Rᵀ R_d)^∨,   e_Ω = Ω − Rᵀ R_d Ω_d
    M   = −k_R e_R − k_Ω e_Ω + Ω × J Ω − J (Ω̂ Rᵀ R_d Ω_d − Rᵀ R_d Ω̇_d)

The desired rate and its derivative come from the reference's jerk and snap, analytically:
Ω̂_d = R_dᵀ Ṙ_d and Ω̂̇_d = R_dᵀ R̈_d − Ω̂_d², with Ṙ_d, R̈_d from Ȧ and Ä::

    ė_v = g e3 − (f/m) R e3 − ẍ_d                    (the model's acceleration)
    Ȧ   = −k_x e_v − k_v ė_v + m x_d⁽³⁾
    ḟ   = −Ȧ · R e3 − A · R Ω̂ e3
    ë_v = −(ḟ R e3 + f R Ω̂ e3)/m − x_d⁽³⁾
    Ä   = −k_x ė_v − k_v ë_v + m x_d⁽⁴⁾

and the derivatives of a normalised vector u/‖u‖ (``_unit_d2``). The desired heading b1d is
the reference's ``heading_ned`` turning at ``yaw_rate_rad_s`` (ḃ1d = ψ̇ e3 × b1d); without
one it is the vehicle's own heading (held, ḃ1d = 0), so yaw is only damped.

Lee's gains for the paper's Table I airframe (which is his: m = 4.34 kg,
J = diag(0.0820, 0.0845, 0.1377) kg m²): k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Ω = 2.54.
Unlike the reactive law, this controller needs the inertia matrix J, and it promises no bound
on ‖τ‖ or ‖Ω‖ (its attraction is "almost global" on SO(3), exponential near the reference).
``feedforward=False`` drops Ω_d and Ω̇_d (the issue's "no rate feed-forward" baseline).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.mathops import SCALAR

from .law import WORLD_GRAVITY_M_S2, ControlOutput, Reference

PAPER_INERTIA_KG_M2 = (0.082, 0.0845, 0.1377)
_TINY = 1e-12


class SE3GainsError(ValueError):
    """An SE(3) gain outside its valid range; the message names it."""


@dataclass(frozen=True)
class SE3Gains:
    """Lee et al.'s gains: k_x, k_v per kg of mass (N/m/kg, N s/m/kg, multiplied by the mass
    the controller is given), k_R (N m/rad), k_Ω (N m s/rad); the inertia J (kg m², diagonal)
    the controller assumes; ``feedforward`` turns the Ω_d / Ω̇_d terms on."""

    k_x_per_kg: float = 16.0
    k_v_per_kg: float = 5.6
    k_r: float = 8.81
    k_omega: float = 2.54
    inertia_kg_m2: tuple = PAPER_INERTIA_KG_M2
    feedforward: bool = True

    def __post_init__(self) -> None:
        for name in ("k_x_per_kg", "k_v_per_kg", "k_r", "k_omega"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise SE3GainsError(f"SE(3) gain {name} must be a finite number > 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        j = tuple(self.inertia_kg_m2)
        if len(j) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in j):
            raise SE3GainsError(f"SE(3) inertia must be three finite numbers > 0 (kg m²), got {self.inertia_kg_m2!r}")
        object.__setattr__(self, "inertia_kg_m2", tuple(float(v) for v in j))
        object.__setattr__(self, "feedforward", bool(self.feedforward))


LEE2010 = SE3Gains()


def _unit_d2(u, du, ddu, xp):
    """n = u/‖u‖ and its first two time derivatives, from u, u̇, ü (3-tuples)."""
    ux, uy, uz = u
    r = xp.sqrt(xp.maximum(ux * ux + uy * uy + uz * uz, _TINY))
    inv = 1.0 / r
    nx, ny, nz = ux * inv, uy * inv, uz * inv
    dux, duy, duz = du
    rd = nx * dux + ny * duy + nz * duz  # d‖u‖/dt
    ndx, ndy, ndz = (dux - nx * rd) * inv, (duy - ny * rd) * inv, (duz - nz * rd) * inv
    ddux, dduy, dduz = ddu
    rdd = r * (ndx * ndx + ndy * ndy + ndz * ndz) + nx * ddux + ny * dduy + nz * dduz
    return ((nx, ny, nz), (ndx, ndy, ndz),
            ((ddux - 2.0 * ndx * rd - nx * rdd) * inv, (dduy - 2.0 * ndy * rd - ny * rdd) * inv,
             (dduz - 2.0 * ndz * rd - nz * rdd) * inv))


def desired_attitude(a_vec, da_vec, dda_vec, b1d, db1d, ddb1d, xp=SCALAR):
    """R_d's columns and what Ω_d, Ω̇_d need of their derivatives, from A, Ȧ, Ä and the heading
    b1d with its derivatives: ``((b1, b2, b3), (ḃ2, ḃ3), (b̈2, b̈3))``.

    b3 = −A/‖A‖; c = b3 × b1d, b2 = c/‖c‖; b1 = b2 × b3 (each derivative by the product rule,
    written out: this runs in every control step). b1's derivatives are not needed: see
    ``desired_rates``."""
    (b3x, b3y, b3z), db3, ddb3 = _unit_d2(
        (-a_vec[0], -a_vec[1], -a_vec[2]), (-da_vec[0], -da_vec[1], -da_vec[2]),
        (-dda_vec[0], -dda_vec[1], -dda_vec[2]), xp)
    d3x, d3y, d3z = db3
    e3x, e3y, e3z = ddb3
    hx, hy, hz = b1d
    gx, gy, gz = db1d
    kx, ky, kz = ddb1d
    c = (b3y * hz - b3z * hy, b3z * hx - b3x * hz, b3x * hy - b3y * hx)
    dc = (d3y * hz - d3z * hy + b3y * gz - b3z * gy,
          d3z * hx - d3x * hz + b3z * gx - b3x * gz,
          d3x * hy - d3y * hx + b3x * gy - b3y * gx)
    ddc = (e3y * hz - e3z * hy + 2.0 * (d3y * gz - d3z * gy) + b3y * kz - b3z * ky,
           e3z * hx - e3x * hz + 2.0 * (d3z * gx - d3x * gz) + b3z * kx - b3x * kz,
           e3x * hy - e3y * hx + 2.0 * (d3x * gy - d3y * gx) + b3x * ky - b3y * kx)
    b2, db2, ddb2 = _unit_d2(c, dc, ddc, xp)
    b2x, b2y, b2z = b2
    b1 = (b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x)
    return (b1, b2, (b3x, b3y, b3z)), (db2, db3), (ddb2, ddb3)


def desired_rates(cols, dcols, ddcols):
    """Ω_d and Ω̇_d (body of R_d, rad/s and rad/s²) from R_d's columns and the derivatives of
    b2 and b3. With Ω̂_d = R_dᵀṘ_d, (R_dᵀṘ_d)_ij = b_i·ḃ_j: Ω_x = b3·ḃ2, Ω_y = b1·ḃ3 and
    Ω_z = b2·ḃ1 = −b1·ḃ2 (b1·b2 = 0). Differentiating once more, with ḃ1 = Ω_z b2 − Ω_y b3 and
    ḃ3 = Ω_y b1 − Ω_x b2: Ω̇_x = b3·b̈2 − Ω_y Ω_z, Ω̇_y = b1·b̈3 − Ω_x Ω_z, Ω̇_z = Ω_x Ω_y − b1·b̈2."""
    (b1x, b1y, b1z), _, (b3x, b3y, b3z) = cols
    (d2x, d2y, d2z), (d3x, d3y, d3z) = dcols
    (e2x, e2y, e2z), (e3x, e3y, e3z) = ddcols
    wx = b3x * d2x + b3y * d2y + b3z * d2z
    wy = b1x * d3x + b1y * d3y + b1z * d3z
    wz = -(b1x * d2x + b1y * d2y + b1z * d2z)
    return (wx, wy, wz), (b3x * e2x + b3y * e2y + b3z * e2z - wy * wz, b1x * e3x + b1y * e3y + b1z * e3z - wx * wz,
                          wx * wy - (b1x * e2x + b1y * e2y + b1z * e2z))


def _heading(ref: Reference, r00, r10, xp):
    """b1d, ḃ1d, b̈1d (NED): the reference heading turning at ψ̇, or the vehicle's own, held."""
    zero = 0.0 * r00
    if ref.heading_ned is None:
        hx, hy, rate = r00, r10, 0.0
    else:
        hx, hy, rate = ref.heading_ned[0] + zero, ref.heading_ned[1] + zero, ref.yaw_rate_rad_s
    inv = 1.0 / xp.sqrt(xp.maximum(hx * hx + hy * hy, _TINY))
    hx, hy = hx * inv, hy * inv
    return (hx, hy, zero), (-rate * hy, rate * hx, zero), (-rate * rate * hx, -rate * rate * hy, zero)


def _attitude_torque(cols, r, omega_b, wd, gains: SE3Gains) -> tuple:
    """Lee's attitude law: τ = −k_R e_R − k_Ω e_Ω + Ω × JΩ − J(Ω̂ Rᵀ R_d Ω_d − Rᵀ R_d Ω̇_d), from
    R_d's columns ``cols``, R's entries ``r`` (r00 r01 r02 r10 ... r22), the body rates and
    ``wd`` = (Ω_d, Ω̇_d); written with operators only, so scalars and arrays alike."""
    (c1x, c1y, c1z), (c2x, c2y, c2z), (c3x, c3y, c3z) = cols
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    wbx, wby, wbz = omega_b
    wdx, wdy, wdz, dwdx, dwdy, dwdz = wd
    # E = R_dᵀ R: E_ij = (R_d column i) · (R column j)
    e11 = c1x * r00 + c1y * r10 + c1z * r20
    e12 = c1x * r01 + c1y * r11 + c1z * r21
    e13 = c1x * r02 + c1y * r12 + c1z * r22
    e21 = c2x * r00 + c2y * r10 + c2z * r20
    e22 = c2x * r01 + c2y * r11 + c2z * r21
    e23 = c2x * r02 + c2y * r12 + c2z * r22
    e31 = c3x * r00 + c3y * r10 + c3z * r20
    e32 = c3x * r01 + c3y * r11 + c3z * r21
    e33 = c3x * r02 + c3y * r12 + c3z * r22
    erx, ery, erz = 0.5 * (e32 - e23), 0.5 * (e13 - e31), 0.5 * (e21 - e12)
    # Rᵀ R_d = Eᵀ applied to Ω_d and Ω̇_d (body frame)
    ux = e11 * wdx + e21 * wdy + e31 * wdz
    uy = e12 * wdx + e22 * wdy + e32 * wdz
    uz = e13 * wdx + e23 * wdy + e33 * wdz
    dux = e11 * dwdx + e21 * dwdy + e31 * dwdz
    duy = e12 * dwdx + e22 * dwdy + e32 * dwdz
    duz = e13 * dwdx + e23 * dwdy + e33 * dwdz
    jx, jy, jz = gains.inertia_kg_m2
    hx, hy, hz = jx * wbx, jy * wby, jz * wbz  # J Ω
    kr, kw = gains.k_r, gains.k_omega
    tx = -kr * erx - kw * (wbx - ux) + (wby * hz - wbz * hy) - jx * ((wby * uz - wbz * uy) - dux)
    ty = -kr * ery - kw * (wby - uy) + (wbz * hx - wbx * hz) - jy * ((wbz * ux - wbx * uz) - duy)
    tz = -kr * erz - kw * (wbz - uz) + (wbx * hy - wby * hx) - jz * ((wbx * uy - wby * ux) - duz)
    return tx, ty, tz


def se3_force(pos, vel, ref: Reference, gains: SE3Gains, mass_kg: float, g: float = WORLD_GRAVITY_M_S2) -> tuple:
    """-A of Lee et al. (N, NED, one vehicle): k_x e_x + k_v e_v + m g e3 - m ẍ_d, the force whose
    direction is b3d and whose projection on R e3 is the thrust."""
    m = mass_kg
    kx, kv = gains.k_x_per_kg * m, gains.k_v_per_kg * m
    pd, vd, ad = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
    return (kx * (pos[0] - pd[0]) + kv * (vel[0] - vd[0]) - m * ad[0],
            kx * (pos[1] - pd[1]) + kv * (vel[1] - vd[1]) - m * ad[1],
            kx * (pos[2] - pd[2]) + kv * (vel[2] - vd[2]) + m * g - m * ad[2])


def se3_control(pos, vel, q, omega_b, ref: Reference, gains: SE3Gains, mass_kg: float,
                g: float = WORLD_GRAVITY_M_S2, xp=SCALAR) -> ControlOutput:
    """Thrust (N) and body torque (N m) of Lee et al.'s controller for the measured state.
    Array-generic; for one vehicle (``xp=SCALAR``) the flat ``_se3_scalar`` runs instead."""
    if xp is SCALAR:
        return _se3_scalar(pos, vel, q, omega_b, ref, gains, mass_kg, g)
    return se3_control_generic(pos, vel, q, omega_b, ref, gains, mass_kg, g, xp)


def se3_control_generic(pos, vel, q, omega_b, ref: Reference, gains: SE3Gains, mass_kg: float,
                        g: float = WORLD_GRAVITY_M_S2, xp=SCALAR) -> ControlOutput:
    """``se3_control`` written with the helpers above, for any ``xp`` (the reference path)."""
    m = mass_kg
    kx, kv = gains.k_x_per_kg * m, gains.k_v_per_kg * m
    w, x, y, z = q
    # R (body -> NED), by columns b1, b2, b3
    r00, r10, r20 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)
    r01, r11, r21 = 2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)
    r02, r12, r22 = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
    pd, vd, ad = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
    ex, ey, ez = pos[0] - pd[0], pos[1] - pd[1], pos[2] - pd[2]
    evx, evy, evz = vel[0] - vd[0], vel[1] - vd[1], vel[2] - vd[2]
    ax = -kx * ex - kv * evx + m * ad[0]
    ay = -kx * ey - kv * evy + m * ad[1]
    az = -kx * ez - kv * evz - m * g + m * ad[2]
    f = -(ax * r02 + ay * r12 + az * r22)
    f = xp.maximum(f, 0.0 * f)
    wbx, wby, wbz = omega_b
    b1d, db1d, ddb1d = _heading(ref, r00, r10, xp)
    if gains.feedforward:
        jd, sd = ref.jerk_ned_m_s3, ref.snap_ned_m_s4
        fm = f / m
        dvx, dvy, dvz = -fm * r02 - ad[0], -fm * r12 - ad[1], g - fm * r22 - ad[2]  # ė_v
        dax = -kx * evx - kv * dvx + m * jd[0]
        day = -kx * evy - kv * dvy + m * jd[1]
        daz = -kx * evz - kv * dvz + m * jd[2]
        # ḃ3 = R (Ω × e3) = Ω_y b1 − Ω_x b2
        db3x, db3y, db3z = wby * r00 - wbx * r01, wby * r10 - wbx * r11, wby * r20 - wbx * r21
        df = -(dax * r02 + day * r12 + daz * r22) - (ax * db3x + ay * db3y + az * db3z)
        ddvx = -(df * r02 + f * db3x) / m - jd[0]
        ddvy = -(df * r12 + f * db3y) / m - jd[1]
        ddvz = -(df * r22 + f * db3z) / m - jd[2]
        dda = (-kx * dvx - kv * ddvx + m * sd[0], -kx * dvy - kv * ddvy + m * sd[1],
               -kx * dvz - kv * ddvz + m * sd[2])
        cols, dcols, ddcols = desired_attitude((ax, ay, az), (dax, day, daz), dda, b1d, db1d, ddb1d, xp)
        (wdx, wdy, wdz), (dwdx, dwdy, dwdz) = desired_rates(cols, dcols, ddcols)
    else:
        zero3 = (0.0, 0.0, 0.0)
        cols = desired_attitude((ax, ay, az), zero3, zero3, b1d, zero3, zero3, xp)[0]
        wdx = wdy = wdz = dwdx = dwdy = dwdz = 0.0
    tx, ty, tz = _attitude_torque(cols, (r00, r01, r02, r10, r11, r12, r20, r21, r22), omega_b,
                                  (wdx, wdy, wdz, dwdx, dwdy, dwdz), gains)
    return ControlOutput(f, tx, ty, tz)


def _se3_scalar(pos, vel, q, omega_b, ref: Reference, gains: SE3Gains, mass_kg: float, g: float) -> ControlOutput:
    """``se3_control`` for one vehicle (Python floats), written out flat: the same operations
    in the same order as the array-generic path (terms that multiply a zero of the heading's
    vertical dropped), no calls and no intermediate tuples in the step."""
    sqrt = math.sqrt
    m = mass_kg
    kx, kv = gains.k_x_per_kg * m, gains.k_v_per_kg * m
    w, x, y, z = q
    r00, r10, r20 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)
    r01, r11, r21 = 2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)
    r02, r12, r22 = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
    pd, vd, ad = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
    adx, ady, adz = ad
    evx, evy, evz = vel[0] - vd[0], vel[1] - vd[1], vel[2] - vd[2]
    ax = -kx * (pos[0] - pd[0]) - kv * evx + m * adx
    ay = -kx * (pos[1] - pd[1]) - kv * evy + m * ady
    az = -kx * (pos[2] - pd[2]) - kv * evz - m * g + m * adz
    f = -(ax * r02 + ay * r12 + az * r22)
    if f < 0.0:
        f = 0.0
    wbx, wby, wbz = omega_b
    # the heading b1d (NED, horizontal) and its derivatives
    if ref.heading_ned is None:
        hx, hy, rate = r00, r10, 0.0
    else:
        hx, hy = ref.heading_ned
        rate = ref.yaw_rate_rad_s
    inv = 1.0 / sqrt(max(hx * hx + hy * hy, _TINY))
    hx, hy = hx * inv, hy * inv
    # b3d = −A/‖A‖ and its derivatives (``_unit_d2`` of −A)
    ux, uy, uz = -ax, -ay, -az
    r = sqrt(max(ux * ux + uy * uy + uz * uz, _TINY))
    inv = 1.0 / r
    b3x, b3y, b3z = ux * inv, uy * inv, uz * inv
    if gains.feedforward:
        jd, sd = ref.jerk_ned_m_s3, ref.snap_ned_m_s4
        fm = f / m
        dvx, dvy, dvz = -fm * r02 - adx, -fm * r12 - ady, g - fm * r22 - adz
        dax = -kx * evx - kv * dvx + m * jd[0]
        day = -kx * evy - kv * dvy + m * jd[1]
        daz = -kx * evz - kv * dvz + m * jd[2]
        db3x, db3y, db3z = wby * r00 - wbx * r01, wby * r10 - wbx * r11, wby * r20 - wbx * r21
        df = -(dax * r02 + day * r12 + daz * r22) - (ax * db3x + ay * db3y + az * db3z)
        ddax = -kx * dvx - kv * (-(df * r02 + f * db3x) / m - jd[0]) + m * sd[0]
        dday = -kx * dvy - kv * (-(df * r12 + f * db3y) / m - jd[1]) + m * sd[1]
        ddaz = -kx * dvz - kv * (-(df * r22 + f * db3z) / m - jd[2]) + m * sd[2]
        dux, duy, duz = -dax, -day, -daz
        rd = b3x * dux + b3y * duy + b3z * duz
        d3x, d3y, d3z = (dux - b3x * rd) * inv, (duy - b3y * rd) * inv, (duz - b3z * rd) * inv
        ddux, dduy, dduz = -ddax, -dday, -ddaz
        rdd = r * (d3x * d3x + d3y * d3y + d3z * d3z) + b3x * ddux + b3y * dduy + b3z * dduz
        e3x = (ddux - 2.0 * d3x * rd - b3x * rdd) * inv
        e3y = (dduy - 2.0 * d3y * rd - b3y * rdd) * inv
        e3z = (dduz - 2.0 * d3z * rd - b3z * rdd) * inv
        gx, gy = -rate * hy, rate * hx
        kx2, ky2 = -rate * rate * hx, -rate * rate * hy
        # c = b3 × b1d (b1d, ḃ1d, b̈1d horizontal) and its derivatives
        cx, cy, cz = -b3z * hy, b3z * hx, b3x * hy - b3y * hx
        dcx = -d3z * hy - b3z * gy
        dcy = d3z * hx + b3z * gx
        dcz = d3x * hy - d3y * hx + b3x * gy - b3y * gx
        ddcx = -e3z * hy + 2.0 * (-d3z * gy) - b3z * ky2
        ddcy = e3z * hx + 2.0 * (d3z * gx) + b3z * kx2
        ddcz = e3x * hy - e3y * hx + 2.0 * (d3x * gy - d3y * gx) + b3x * ky2 - b3y * kx2
        # b2d = c/‖c‖ and its derivatives (``_unit_d2`` of c)
        rc = sqrt(max(cx * cx + cy * cy + cz * cz, _TINY))
        ic = 1.0 / rc
        b2x, b2y, b2z = cx * ic, cy * ic, cz * ic
        rd = b2x * dcx + b2y * dcy + b2z * dcz
        d2x, d2y, d2z = (dcx - b2x * rd) * ic, (dcy - b2y * rd) * ic, (dcz - b2z * rd) * ic
        rdd = rc * (d2x * d2x + d2y * d2y + d2z * d2z) + b2x * ddcx + b2y * ddcy + b2z * ddcz
        e2x = (ddcx - 2.0 * d2x * rd - b2x * rdd) * ic
        e2y = (ddcy - 2.0 * d2y * rd - b2y * rdd) * ic
        e2z = (ddcz - 2.0 * d2z * rd - b2z * rdd) * ic
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
        # Ω_d, Ω̇_d (``desired_rates``)
        wdx = b3x * d2x + b3y * d2y + b3z * d2z
        wdy = b1x * d3x + b1y * d3y + b1z * d3z
        wdz = -(b1x * d2x + b1y * d2y + b1z * d2z)
        dwdx = b3x * e2x + b3y * e2y + b3z * e2z - wdy * wdz
        dwdy = b1x * e3x + b1y * e3y + b1z * e3z - wdx * wdz
        dwdz = wdx * wdy - (b1x * e2x + b1y * e2y + b1z * e2z)
    else:
        cx, cy, cz = -b3z * hy, b3z * hx, b3x * hy - b3y * hx
        ic = 1.0 / sqrt(max(cx * cx + cy * cy + cz * cz, _TINY))
        b2x, b2y, b2z = cx * ic, cy * ic, cz * ic
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
        wdx = wdy = wdz = dwdx = dwdy = dwdz = 0.0
    tx, ty, tz = _attitude_torque(((b1x, b1y, b1z), (b2x, b2y, b2z), (b3x, b3y, b3z)),
                                  (r00, r01, r02, r10, r11, r12, r20, r21, r22), omega_b,
                                  (wdx, wdy, wdz, dwdx, dwdy, dwdz), gains)
    return ControlOutput(f, tx, ty, tz)

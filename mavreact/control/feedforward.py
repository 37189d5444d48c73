"""The reactive law with feed-forward: the body rate and angular acceleration the reference
needs, from differential flatness, fed into the paper's damping term as its case 2 does for
yaw, with tracking gains, inside the paper's torque budget α.

Why the plain law lags. Its torque τ = e3 × f̃_b − k_ω ω (eq. 21, sign corrected) can turn
the body at a steady rate ω only when e3 × f̃_b = k_ω ω, i.e. while body z is *off* the force
it should follow by an angle of about k_ω‖ω‖/α. On a circle that misalignment is a lateral
force error, and the position error grows with the trajectory's acceleration.

The rate the reference needs (flatness). Along the reference the thrust direction is
z_d = f_d / ‖f_d‖ with f_d = m (g e3 − p̈_d) (NED; body z points along the thrust vector
f_u). Its derivatives follow from the jerk and snap: ḟ_d = −m p_d⁽³⁾, f̈_d = −m p_d⁽⁴⁾, and for
a normalised vector ż = (ḟ − z (z·ḟ))/‖f‖, z̈ = (f̈ − 2 ż (z·ḟ) − z(‖f‖‖ż‖² + z·f̈))/‖f‖. The
smallest rotation that carries body z along z_d turns at w = z_d × ż_d (NED), with angular
acceleration ẇ = z_d × z̈_d. In the body frame::

    ω̄ = sat_{ω̄max}(Rᵀ w)
    τ̄ = sat_{τ̄max}(J Rᵀ ẇ + ω̄ × J ω̄)

where sat_c(v) = v min(1, c/‖v‖) and J is a nominal inertia. The law is::

    f_u = f_G − m p̈_d + sat_{m a_max}(−(1 + k_p k_d) p̃ − (m k_p + k_d) ṽ)
          (eq. (34) with the tracking gains, its feedback part capped);  f̃ = (19)/(20) of f_u
    u   = sat_α(k_a e3 × f̃_b + k_ω ω̄ + τ̄)          (the injected torque, ‖u‖ ≤ α)
    τ   = sat_α(u − k_ω ω)
        = k_a e3 × f̃_b − k_ω (ω − ω̄) + τ̄           while neither cap acts

With the vehicle on the reference (p̃ = ṽ = 0, body z = z_d, ω = ω̄) the first term is zero
and the other two are exactly the torque that keeps it rotating with the reference
(d/dt(Rᵀw) = Rᵀẇ − ω × Rᵀw = Rᵀẇ there), so the reference is a solution of the closed loop
and no standing misalignment is needed: started on it, the law stays on it to rounding.

Where the error left by the feed-forward came from, and the tracking gains. With the paper's
gains the feed-forward is exact (the 5 m/s circle's error falls to 1e-10 m), but what is
left after the level start dies out at the paper's position loop's slowest pole. The
fully actuated error dynamics of (34), m p̃̈ + (m k_p + k_d) p̃̇ + (1 + k_p k_d) p̃ = 0,
have poles −0.37 and −1.86 rad/s for k_p = 2, k_d = 1, m = 4.34 kg (3 N/m of stiffness
against SE(3)'s 69 N/m): e^{−0.37·20} ≈ 6e-4 of the start's 0.68 m after 20 s, and a
vehicle that the attitude noise of case 2 pushes around. The backstepping form cannot be
underdamped beyond (m k_p − k_d)² ≥ 0 ⇒ it is least damped at k_d = m k_p, where the poles
are −k_p ± i/√m (ζ ≈ 0.97); the tracking gains take that line, k_p = 2 1/s and
k_d = m k_p = 8.68 N s/m, a decay of 2 rad/s (SE(3): 2.8).

The attitude loop must then be several times faster than 2 rad/s. Near alignment the
paper's injection e3 × f̃_b has a stiffness of ‖f̃‖ ≈ α (f̃ is saturated at hover,
‖f_u‖ ≈ m g = 42.6 N ≫ 1/k_f) per radian, so J s² + k_ω s + α = 0 gives poles −1.75 and
−34 rad/s (J ≈ 0.083 kg m²): too slow (measured with k_a = 1: k_p = 2 still has 1.7 mm RMS on
the 5 m/s circle after 20 s, k_p = 3 diverges). The injection gain k_a multiplies the
stiffness: k_a = 3 gives −6.0 and −30 rad/s (SE(3)'s attitude loop: about −4 and −27 rad/s). The cap sat_α keeps what is injected at
α whatever k_a (beyond about 1/k_a rad of misalignment the injection is α itself).

Why the feedback force is capped (a_max = 5 m/s²). A loop this stiff, far from its
reference, asks for tilts the bounded attitude loop cannot hold: from case 1's rest start
12 m away (34) asks for 225 N, and with the thrust law (32) the vehicle thrusts hard wherever
it points while ‖ω‖ ≤ α/k_ω turns it at under 1.7 rad/s: it flies away. In case 2 the yaw
law spins the body at 2 rad/s, and holding a tilt θ fixed in NED while spinning needs
roll and pitch rates of 2 sin θ rad/s, beyond α/k_ω past 56°. Capping the correction at
m a_max bounds the tilt it asks for beyond the reference's to atan(a_max/g) = 27°; a
saturated PD on a double integrator stays globally convergent. On the reference the
correction is zero, so the cap never touches the tracking; it leaves the bounds alone.

The bounds (Theorem 2, with the paper's own V = ½ ωᵀJω, which needs no J in the
controller). The outer cap scales τ by some s ∈ (0, 1], which keeps the sign of ωᵀτ::

    V̇ = ωᵀτ = s (ωᵀu − k_ω‖ω‖²)  ≤  s ‖ω‖ (α − k_ω‖ω‖)      (ωᵀ(ω × Jω) = 0)

so V̇ < 0 whenever ‖ω‖ > α/k_ω, the paper's (30), whatever the reference asks and whatever
the tracking gains. The paper reads this as ‖ω‖ ≤ α/k_ω; but V's level sets are ellipsoids,
and what it proves is the smallest one around that ball::

    ‖ω‖ ≤ (α/k_ω) √(J_max/J_min)   (2.16 rad/s with α = 5, k_ω = 3 and Table I's J)
    ‖ω − ω̄‖ ≤ (α/k_ω) √(J_max/J_min) + ω̄max
    ‖τ‖ ≤ α                          (the cap: Theorem 2's statement, not only its 2α)

(once inside; from outside V falls until it is). Flown, the peaks stay within 0.01 % of
α/k_ω (1.6668 rad/s on a 2 m circle at 4 m/s, where the plain law reaches 1.6653). As in the
paper, the bound is stated without yaw tracking: with a heading, τ_z is the case 2 yaw law
with rate ω̄_z + (ω̄)_z plus τ̄_z, outside both caps (its ω̄_z = 2 rad/s alone is above
α/k_ω), and the caps act on roll and pitch.

With k_a = 1, the paper's k_p and k_d, no feedback cap (a_max = inf:
``PAPER_GAINS_FEEDFORWARD``) and a constant set-point (p̈_d = p_d⁽³⁾ = p_d⁽⁴⁾ = 0, so
ω̄ = τ̄ = 0 and ‖e3 × f̃_b‖ < α never reaches the inner cap) the law is the paper's, bit for
bit, for as long as its ‖τ‖ stays under α (all of case 1: its peak is 1.40 N m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.mathops import SCALAR

from .gains import Gains, ThrustLaw
from .law import WORLD_GRAVITY_M_S2, ControlOutput, Reference, saturate, thrust, yaw_torque
from .se3 import _TINY, PAPER_INERTIA_KG_M2, _unit_d2

TRACKING_K_P = 2.0
TRACKING_K_D = 4.34 * TRACKING_K_P  # m k_p for the paper's airframe: the least damped (34) can be
TRACKING_K_A = 3.0
TRACKING_ACCEL_MAX_M_S2 = 5.0


class FeedForwardError(ValueError):
    """A feed-forward setting outside its valid range; the message names it."""


@dataclass(frozen=True)
class FeedForward:
    """The feed-forward law's settings: the nominal inertia J (kg m², diagonal), the caps
    ω̄max (rad/s) and τ̄max (N m), the tracking gains k_p (1/s) and k_d (N s/m) of eq. (34),
    the injection gain k_a (1: the paper's e3 × f̃_b), the cap a_max (m/s², inf: none) on the
    feedback part of the force, and ``sign`` (+1; −1 reverses the feed-forward, for tests
    that show it matters)."""

    inertia_kg_m2: tuple = PAPER_INERTIA_KG_M2
    rate_max_rad_s: float = 0.5
    torque_max_nm: float = 0.5
    k_p: float = TRACKING_K_P
    k_d: float = TRACKING_K_D
    k_a: float = TRACKING_K_A
    accel_max_m_s2: float = TRACKING_ACCEL_MAX_M_S2
    sign: float = 1.0

    def __post_init__(self) -> None:
        j = tuple(self.inertia_kg_m2)
        if len(j) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in j):
            raise FeedForwardError(f"feed-forward inertia must be three finite numbers > 0 (kg m²), got {j!r}")
        object.__setattr__(self, "inertia_kg_m2", tuple(float(v) for v in j))
        for name in ("rate_max_rad_s", "torque_max_nm", "k_p", "k_d", "k_a", "accel_max_m_s2"):
            v = getattr(self, name)
            ok_inf = name == "accel_max_m_s2" and v == math.inf  # inf: no cap
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) or ok_inf) or v < 0:
                raise FeedForwardError(f"feed-forward {name} must be a finite number >= 0, got {v!r}")
            if name == "accel_max_m_s2" and v == 0:
                raise FeedForwardError(f"feed-forward {name} must be > 0 (inf: no cap), got {v!r}")
            if name in ("k_p", "k_d", "k_a") and v == 0:
                raise FeedForwardError(f"feed-forward {name} must be > 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.sign not in (1.0, -1.0):
            raise FeedForwardError(f"feed-forward sign must be +1 or -1, got {self.sign!r}")
        object.__setattr__(self, "sign", float(self.sign))

    def omega_bound_rad_s(self, gains: Gains) -> float:
        """‖ω‖ ≤ (α / k_ω) √(J_max / J_min): the level set of V = ½ωᵀJω around the ball
        ‖ω‖ = α/k_ω outside which V̇ < 0 (Theorem 2), for the nominal J."""
        j = self.inertia_kg_m2
        return gains.alpha / gains.k_omega * math.sqrt(max(j) / min(j))

    def torque_bound_nm(self, gains: Gains) -> float:
        """‖τ‖ ≤ α (the torque is capped at α, as Theorem 2 states it)."""
        return gains.alpha

    def rate_error_bound_rad_s(self, gains: Gains) -> float:
        """‖ω − ω̄‖ ≤ ‖ω‖ + ω̄max."""
        return self.omega_bound_rad_s(gains) + self.rate_max_rad_s


DEFAULT_FEEDFORWARD = FeedForward()
PAPER_GAINS_FEEDFORWARD = FeedForward(k_p=Gains().k_p, k_d=Gains().k_d, k_a=1.0, accel_max_m_s2=math.inf)
"""The feed-forward on the paper's own gains (k_p = 2, k_d = 1, k_a = 1, no feedback cap)."""


def _cap(v, limit, xp):
    """sat_limit(v) = v min(1, limit/‖v‖)."""
    vx, vy, vz = v
    n = xp.sqrt(vx * vx + vy * vy + vz * vz)
    s = xp.minimum(1.0 + 0.0 * n, limit / xp.maximum(n, 1e-300 + 0.0 * n))
    return (s * vx, s * vy, s * vz)


def _to_body(q, v) -> tuple:
    w, x, y, z = q
    vx, vy, vz = v
    return ((1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y + w * z) * vy + 2.0 * (x * z - w * y) * vz,
            2.0 * (x * y - w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z + w * x) * vz,
            2.0 * (x * z + w * y) * vx + 2.0 * (y * z - w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz)


def reference_rates(q, ref: Reference, mass_kg: float, ff: FeedForward, g: float = WORLD_GRAVITY_M_S2,
                    xp=SCALAR) -> tuple:
    """(ω̄, τ̄): the capped body rate (rad/s, FRD) and feed-forward torque (N m, FRD) the
    reference needs, from its acceleration, jerk and snap."""
    m = mass_kg
    ad, jd, sd = ref.acc_ned_m_s2, ref.jerk_ned_m_s3, ref.snap_ned_m_s4
    z, dz, ddz = _unit_d2((-m * ad[0], -m * ad[1], m * (g - ad[2])), (-m * jd[0], -m * jd[1], -m * jd[2]),
                          (-m * sd[0], -m * sd[1], -m * sd[2]), xp)
    k = ff.sign
    w = (k * (z[1] * dz[2] - z[2] * dz[1]), k * (z[2] * dz[0] - z[0] * dz[2]), k * (z[0] * dz[1] - z[1] * dz[0]))
    dw = (k * (z[1] * ddz[2] - z[2] * ddz[1]), k * (z[2] * ddz[0] - z[0] * ddz[2]),
          k * (z[0] * ddz[1] - z[1] * ddz[0]))
    wb = _cap(_to_body(q, w), ff.rate_max_rad_s, xp)
    dwb = _to_body(q, dw)
    jx, jy, jz = ff.inertia_kg_m2
    hx, hy, hz = jx * wb[0], jy * wb[1], jz * wb[2]
    tau = (jx * dwb[0] + wb[1] * hz - wb[2] * hy, jy * dwb[1] + wb[2] * hx - wb[0] * hz,
           jz * dwb[2] + wb[0] * hy - wb[1] * hx)
    return wb, _cap(tau, ff.torque_max_nm, xp)


def _reference_rates_scalar(q, ref: Reference, m: float, ff: FeedForward, g: float) -> tuple:
    """``reference_rates`` for one vehicle, flat (the same operations in the same order):
    ``(ω̄x, ω̄y, ω̄z, τ̄x, τ̄y, τ̄z)``."""
    sqrt = math.sqrt
    ad, jd, sd = ref.acc_ned_m_s2, ref.jerk_ned_m_s3, ref.snap_ned_m_s4
    # z_d = f_d/‖f_d‖ and its two derivatives (``se3._unit_d2``)
    ux, uy, uz = -m * ad[0], -m * ad[1], m * (g - ad[2])
    dux, duy, duz = -m * jd[0], -m * jd[1], -m * jd[2]
    ddux, dduy, dduz = -m * sd[0], -m * sd[1], -m * sd[2]
    r = sqrt(max(ux * ux + uy * uy + uz * uz, _TINY))
    inv = 1.0 / r
    zx, zy, zz = ux * inv, uy * inv, uz * inv
    rd = zx * dux + zy * duy + zz * duz
    dzx, dzy, dzz = (dux - zx * rd) * inv, (duy - zy * rd) * inv, (duz - zz * rd) * inv
    rdd = r * (dzx * dzx + dzy * dzy + dzz * dzz) + zx * ddux + zy * dduy + zz * dduz
    ezx = (ddux - 2.0 * dzx * rd - zx * rdd) * inv
    ezy = (dduy - 2.0 * dzy * rd - zy * rdd) * inv
    ezz = (dduz - 2.0 * dzz * rd - zz * rdd) * inv
    k = ff.sign
    vx, vy, vz = k * (zy * dzz - zz * dzy), k * (zz * dzx - zx * dzz), k * (zx * dzy - zy * dzx)
    ex, ey, ez = k * (zy * ezz - zz * ezy), k * (zz * ezx - zx * ezz), k * (zx * ezy - zy * ezx)
    w, x, y, z = q
    a11, a12, a13 = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y)
    a21, a22, a23 = 2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x)
    a31, a32, a33 = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
    wx = a11 * vx + a12 * vy + a13 * vz
    wy = a21 * vx + a22 * vy + a23 * vz
    wz = a31 * vx + a32 * vy + a33 * vz
    n = sqrt(wx * wx + wy * wy + wz * wz)
    cap = ff.rate_max_rad_s
    if n > cap:
        c = cap / n
        wx, wy, wz = c * wx, c * wy, c * wz
    dx = a11 * ex + a12 * ey + a13 * ez
    dy = a21 * ex + a22 * ey + a23 * ez
    dz = a31 * ex + a32 * ey + a33 * ez
    jx, jy, jz = ff.inertia_kg_m2
    hx, hy, hz = jx * wx, jy * wy, jz * wz
    tx, ty, tz = jx * dx + wy * hz - wz * hy, jy * dy + wz * hx - wx * hz, jz * dz + wx * hy - wy * hx
    n = sqrt(tx * tx + ty * ty + tz * tz)
    cap = ff.torque_max_nm
    if n > cap:
        c = cap / n
        tx, ty, tz = c * tx, c * ty, c * tz
    return wx, wy, wz, tx, ty, tz


def _is_zero(v) -> bool:
    """True for a 3-vector of scalar zeros (a batch's arrays are never taken for zero)."""
    for c in v:
        if type(c) not in (float, int) or c != 0.0:
            return False
    return True


def feedforward_force(pos, vel, ref: Reference, mass_kg: float, ff: FeedForward,
                      g: float = WORLD_GRAVITY_M_S2) -> tuple:
    """The force ``reactive_ff_control`` computes (N, NED, one vehicle): (34) with the tracking
    gains, its feedback part capped at m a_max, minus the integral term's force when the
    reference carries one."""
    m = mass_kg
    c1, c2 = 1.0 + ff.k_p * ff.k_d, m * ff.k_p + ff.k_d
    pd, vd, ad = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
    b = [-c1 * (pd[i] - pos[i]) - c2 * (vd[i] - vel[i]) for i in range(3)]
    n = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    fmax = m * ff.accel_max_m_s2
    if n > fmax:
        b = [v * fmax / n for v in b]
    f = (-m * ad[0] + b[0], -m * ad[1] + b[1], m * g - m * ad[2] + b[2])
    ig = ref.integral_force_ned_n
    return f if ig is None else (f[0] - ig[0], f[1] - ig[1], f[2] - ig[2])


def reactive_ff_control(pos, vel, q, omega_b, ref: Reference, gains: Gains, mass_kg: float,
                        g: float = WORLD_GRAVITY_M_S2, xp=SCALAR,
                        ff: FeedForward = DEFAULT_FEEDFORWARD) -> ControlOutput:
    """The reactive law with feed-forward: thrust (N) and body torque (N m).

    Force (34) with the tracking gains ``ff.k_p``, ``ff.k_d``, its feedback part capped at
    m ``ff.accel_max_m_s2``; saturation (19)/(20) and the
    thrust law (31)/(32) of ``gains``; torque τ = sat_α(sat_α(k_a e3 × f̃_b + k_ω ω̄ + τ̄) − k_ω ω), and
    with a heading the case 2 yaw law about body z with ω̄_z + (ω̄)_z as its rate and τ̄_z
    added (the cap then acts on roll and pitch). Array-generic (``xp=ARRAY`` on numpy rows).
    """
    m = mass_kg
    kp, kd = ff.k_p, ff.k_d
    c1 = 1.0 + kp * kd
    c2 = m * kp + kd
    pd, vd, ad = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
    fmax = m * ff.accel_max_m_s2
    if fmax == math.inf:  # eq. (34) as the paper's law computes it
        fx = -m * ad[0] - c1 * (pd[0] - pos[0]) - c2 * (vd[0] - vel[0])
        fy = -m * ad[1] - c1 * (pd[1] - pos[1]) - c2 * (vd[1] - vel[1])
        fz = m * g - m * ad[2] - c1 * (pd[2] - pos[2]) - c2 * (vd[2] - vel[2])
    else:  # its feedback part capped at m a_max
        bx = -c1 * (pd[0] - pos[0]) - c2 * (vd[0] - vel[0])
        by = -c1 * (pd[1] - pos[1]) - c2 * (vd[1] - vel[1])
        bz = -c1 * (pd[2] - pos[2]) - c2 * (vd[2] - vel[2])
        n2 = bx * bx + by * by + bz * bz
        if xp is SCALAR:
            if n2 > fmax * fmax:
                s = fmax / math.sqrt(n2)
                bx, by, bz = bx * s, by * s, bz * s
        else:
            s = xp.minimum(1.0 + 0.0 * n2, fmax / xp.sqrt(xp.maximum(n2, 1e-300 + 0.0 * n2)))
            bx, by, bz = bx * s, by * s, bz * s
        fx = -m * ad[0] + bx
        fy = -m * ad[1] + by
        fz = m * g - m * ad[2] + bz
    ig = ref.integral_force_ned_n
    if ig is not None:  # the bounded integral term, outside the feedback cap (it has its own bound)
        fx, fy, fz = fx - ig[0], fy - ig[1], fz - ig[2]
    sx, sy, sz = saturate((fx, fy, fz), gains, xp)
    w, x, y, z = q
    # f̃ in the body frame: its x and y (rows 1 and 2 of Rᵀ)
    fbx = (1.0 - 2.0 * (y * y + z * z)) * sx + 2.0 * (x * y + w * z) * sy + 2.0 * (x * z - w * y) * sz
    fby = 2.0 * (x * y - w * z) * sx + (1.0 - 2.0 * (x * x + z * z)) * sy + 2.0 * (y * z + w * x) * sz
    ka, k, alpha = ff.k_a, gains.k_omega, gains.alpha
    jd = ref.jerk_ned_m_s3
    if _is_zero(ad) and _is_zero(jd) and _is_zero(ref.snap_ned_m_s4):
        wx = wy = wz = tbx = tby = tbz = 0.0  # a set-point: nothing to feed forward
    elif xp is SCALAR:
        wx, wy, wz, tbx, tby, tbz = _reference_rates_scalar(q, ref, m, ff, g)
    else:
        (wx, wy, wz), (tbx, tby, tbz) = reference_rates(q, ref, m, ff, g, xp)
    ux = -ka * fby + k * wx + tbx
    uy = ka * fbx + k * wy + tby
    yaw = ref.heading_ned is not None
    uz = 0.0 if yaw else k * wz + tbz
    n2 = ux * ux + uy * uy + uz * uz
    if xp is SCALAR:
        if n2 > alpha * alpha:
            s = alpha / math.sqrt(n2)
            ux, uy, uz = ux * s, uy * s, uz * s
    else:  # a batch of vehicles (numpy rows)
        s = xp.minimum(1.0 + 0.0 * n2, alpha / xp.sqrt(xp.maximum(n2, 1e-300 + 0.0 * n2)))
        ux, uy, uz = ux * s, uy * s, uz * s
    tx = ux - k * omega_b[0]
    ty = uy - k * omega_b[1]
    if yaw:
        tz = yaw_torque(q, omega_b[2], ref.heading_ned, ref.yaw_rate_rad_s + wz, gains) + tbz
        n2 = tx * tx + ty * ty
    else:
        tz = uz - k * omega_b[2]
        n2 = tx * tx + ty * ty + tz * tz
    if xp is SCALAR:
        if n2 > alpha * alpha:
            s = alpha / math.sqrt(n2)
            tx, ty = tx * s, ty * s
            if not yaw:
                tz = tz * s
    else:
        s = xp.minimum(1.0 + 0.0 * n2, alpha / xp.sqrt(xp.maximum(n2, 1e-300 + 0.0 * n2)))
        tx, ty = tx * s, ty * s
        if not yaw:
            tz = tz * s
    if gains.thrust_law is ThrustLaw.NORM and xp is SCALAR:
        t = math.sqrt(fx * fx + fy * fy + fz * fz)
    else:
        t = thrust((fx, fy, fz), q, gains, xp)
    return ControlOutput(t, tx, ty, tz)



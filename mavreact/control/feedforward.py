"""The reactive law with feed-forward: the body rate and angular acceleration the reference
needs, from differential flatness, fed into the paper's damping term as its case 2 does for yaw.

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

    ω̄ = sat_{ω̄max}(Rᵀ w)          (+ ω̄_z of the case 2 yaw law about body z)
    τ̄ = sat_{τ̄max}(J Rᵀ ẇ + ω̄ × J ω̄)

where sat_c(v) = v min(1, c/‖v‖) and J is a nominal inertia. The law is then::

    τ = e3 × f̃_b − k_ω (ω − ω̄) + τ̄

With the vehicle on the reference (p̃ = ṽ = 0, body z = z_d, ω = ω̄) the first term is zero
and the other two are exactly the torque that keeps it rotating with the reference
(d/dt(Rᵀw) = Rᵀẇ − ω × Rᵀw = Rᵀẇ there), so the reference is a solution of the closed loop
and no standing misalignment is needed. With a constant set-point p̈_d = p_d⁽³⁾ = p_d⁽⁴⁾ = 0,
so ω̄ = τ̄ = 0 and the law is the paper's, bit for bit.

The bounds (Theorem 2 extended, with the paper's own Lyapunov function V = ½ ωᵀJω, which
needs no J in the controller)::

    V̇ = ωᵀτ = ωᵀ(e3 × f̃_b) − k_ω‖ω‖² + k_ω ωᵀω̄ + ωᵀτ̄
       ≤ −k_ω‖ω‖² + ‖ω‖ (α + k_ω ω̄max + τ̄max)

since ωᵀ(ω × Jω) = 0, ‖f̃‖ ≤ α, ‖ω̄‖ ≤ ω̄max and ‖τ̄‖ ≤ τ̄max. So V̇ < 0 whenever
‖ω‖ > ω_B = (α + k_ω ω̄max + τ̄max)/k_ω, and then

    ‖ω‖ ≤ ω_B,   ‖ω − ω̄‖ ≤ ω_B + ω̄max,   ‖τ‖ ≤ α + k_ω(ω_B + ω̄max) + τ̄max = 2 k_ω ω_B.

With ω̄max = τ̄max = 0 these are the paper's α/k_ω and 2α. The saturations are what keep
them: the feed-forward can add at most k_ω ω̄max + τ̄max to the torque budget α, whatever
the reference asks. As in the paper, the bound is stated without yaw tracking (the case 2
yaw law's ω̄_z is outside it). The defaults (ω̄max = 0.5 rad/s, τ̄max = 0.5 N m with the case 1
gains) give ω_B = 2.33 rad/s and ‖τ‖ ≤ 14 N m; a 5 m/s turn on a 10 m circle needs
‖w‖ = 0.12 rad/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.mathops import SCALAR

from .gains import Gains
from .law import STANDARD_GRAVITY_M_S2, ControlOutput, Reference, force_vector, saturate, thrust, to_body, yaw_torque
from .se3 import PAPER_INERTIA_KG_M2, _unit_d2


class FeedForwardError(ValueError):
    """A feed-forward setting outside its valid range; the message names it."""


@dataclass(frozen=True)
class FeedForward:
    """The feed-forward's settings: the nominal inertia J (kg m², diagonal), the caps ω̄max
    (rad/s) and τ̄max (N m), and ``sign`` (+1; −1 reverses the feed-forward, for tests that
    show it matters)."""

    inertia_kg_m2: tuple = PAPER_INERTIA_KG_M2
    rate_max_rad_s: float = 0.5
    torque_max_nm: float = 0.5
    sign: float = 1.0

    def __post_init__(self) -> None:
        j = tuple(self.inertia_kg_m2)
        if len(j) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in j):
            raise FeedForwardError(f"feed-forward inertia must be three finite numbers > 0 (kg m²), got {j!r}")
        object.__setattr__(self, "inertia_kg_m2", tuple(float(v) for v in j))
        for name in ("rate_max_rad_s", "torque_max_nm"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise FeedForwardError(f"feed-forward {name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.sign not in (1.0, -1.0):
            raise FeedForwardError(f"feed-forward sign must be +1 or -1, got {self.sign!r}")

    def omega_bound_rad_s(self, gains: Gains) -> float:
        """ω_B = (α + k_ω ω̄max + τ̄max) / k_ω."""
        return (gains.alpha + gains.k_omega * self.rate_max_rad_s + self.torque_max_nm) / gains.k_omega

    def torque_bound_nm(self, gains: Gains) -> float:
        """‖τ‖ ≤ 2 k_ω ω_B = 2 (α + k_ω ω̄max + τ̄max)."""
        return 2.0 * gains.k_omega * self.omega_bound_rad_s(gains)

    def rate_error_bound_rad_s(self, gains: Gains) -> float:
        """‖ω − ω̄‖ ≤ ω_B + ω̄max."""
        return self.omega_bound_rad_s(gains) + self.rate_max_rad_s


DEFAULT_FEEDFORWARD = FeedForward()


def _cap(v, limit, xp):
    """sat_limit(v) = v min(1, limit/‖v‖)."""
    vx, vy, vz = v
    n = xp.sqrt(vx * vx + vy * vy + vz * vz)
    s = xp.minimum(1.0 + 0.0 * n, limit / xp.maximum(n, 1e-300 + 0.0 * n))
    return (s * vx, s * vy, s * vz)


def reference_rates(q, ref: Reference, mass_kg: float, ff: FeedForward, g: float = STANDARD_GRAVITY_M_S2,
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
    wb = _cap(to_body(q, w), ff.rate_max_rad_s, xp)
    dwb = to_body(q, dw)
    jx, jy, jz = ff.inertia_kg_m2
    hx, hy, hz = jx * wb[0], jy * wb[1], jz * wb[2]
    tau = (jx * dwb[0] + wb[1] * hz - wb[2] * hy, jy * dwb[1] + wb[2] * hx - wb[0] * hz,
           jz * dwb[2] + wb[0] * hy - wb[1] * hx)
    return wb, _cap(tau, ff.torque_max_nm, xp)


def reactive_ff_control(pos, vel, q, omega_b, ref: Reference, gains: Gains, mass_kg: float,
                        g: float = STANDARD_GRAVITY_M_S2, xp=SCALAR,
                        ff: FeedForward = DEFAULT_FEEDFORWARD) -> ControlOutput:
    """The reactive law with feed-forward: thrust (N) and body torque (N m).

    Thrust, force and saturation are the paper's (eqs. 34, 19/20, 31/32); the torque is
    τ = e3 × f̃_b − k_ω (ω − ω̄) + τ̄, and with a heading the case 2 yaw law about body z with
    ω̄_z + (ω̄)_z as its rate and τ̄_z added.
    """
    f_u = force_vector(pos, vel, ref, gains, mass_kg, g)
    fb = to_body(q, saturate(f_u, gains, xp))
    (wx, wy, wz), (tbx, tby, tbz) = reference_rates(q, ref, mass_kg, ff, g, xp)
    k = gains.k_omega
    tx = -fb[1] - k * (omega_b[0] - wx) + tbx
    ty = fb[0] - k * (omega_b[1] - wy) + tby
    if ref.heading_ned is not None:
        tz = yaw_torque(q, omega_b[2], ref.heading_ned, ref.yaw_rate_rad_s + wz, gains) + tbz
    else:
        tz = -k * (omega_b[2] - wz) + tbz
    return ControlOutput(thrust(f_u, q, gains, xp), tx, ty, tz)

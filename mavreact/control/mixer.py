"""The mixer: (T, τ) -> four normalised motor commands, the inverse of eq. (13) with
desaturation.

Mixing is linear in squared rotor speeds ``s_i = σ_i²``. When the exact solution leaves the
motors' range ``[σ_min², σ_max²]`` the mixer keeps the attitude torque first and gives up
collective thrust second, as PX4's mixer does, with yaw (the weakest axis of a quadrotor, and
the one it can least afford) last:

1. roll and pitch: if they alone need a wider spread of rotor speeds than the motors have,
   both are scaled down together (their direction kept);
2. collective: moved (down from the top, up from the bottom) the least that lets the motors
   make that roll/pitch torque together with some share (between none and all) of the yaw
   demand — thrust gives way, roll and pitch torque are kept;
3. yaw: as much of the demand as fits at that collective. Yaw never pulls the collective
   away from the demand (a yaw demand beyond the airframe's ~0.7 N m would otherwise pull
   it below the weight and drop the vehicle).

Inside the limits every step is the identity: the mixer is the exact inverse of eq. (13)
(for scalars that case is checked first and returned directly).

Array-generic: pass numpy arrays and ``xp=ARRAY`` for a batch.
"""
from __future__ import annotations

from math import sqrt
from typing import NamedTuple

from sitl.mathops import SCALAR


class MixerGeometry(NamedTuple):
    """Rotor constants of a "+" quadrotor (eq. 13): what the controller must know to mix."""

    thrust_coefficient_n_per_rad_s2: float
    torque_coefficient_nm_per_rad_s2: float
    arm_length_m: float
    rotor_speed_min_rad_s: float
    rotor_speed_max_rad_s: float


# The paper quadrotor's rotor data (sitl/airframes/paper_quad.toml).
PAPER_QUAD_GEOMETRY = MixerGeometry(3.3e-5, 5.28e-7, 0.315, 0.0, 800.0)


def mix(thrust_n, tau_x_nm, tau_y_nm, tau_z_nm, geo: MixerGeometry, xp=SCALAR) -> tuple:
    """Normalised motor commands ``u_i = σ_i / σ_max`` in [0, 1] for motors 1..4."""
    ct, cq, arm, smin, smax = geo
    lo, hi = smin * smin, smax * smax
    span = hi - lo
    a = thrust_n / (4.0 * ct)
    bx = tau_x_nm / (2.0 * arm * ct)
    by = tau_y_nm / (2.0 * arm * ct)
    cz = tau_z_nm / (4.0 * cq)
    if xp is SCALAR:
        # Inside the limits every step below is the identity (the exact inverse of eq. 13):
        # check that first, it is the common case of a single vehicle's control step.
        s1, s2, s3, s4 = a + (by + cz), a + (bx - cz), a + (-by + cz), a + (-bx - cz)
        if lo <= s1 <= hi and lo <= s2 <= hi and lo <= s3 <= hi and lo <= s4 <= hi:
            inv = 1.0 / smax
            return (sqrt(s1) * inv, sqrt(s2) * inv, sqrt(s3) * inv, sqrt(s4) * inv)
        return _desaturate_scalar(a, bx, by, cz, lo, hi, span, smax)
    zero = 0.0 * a
    # 1. roll/pitch: motors 1,3 carry ±by and 2,4 carry ±bx
    rp_spread = 2.0 * xp.maximum(xp.maximum(bx, -bx), xp.maximum(by, -by))
    rp_scale = xp.where(rp_spread > span, span / xp.maximum(rp_spread, 1e-300 + zero), 1.0 + zero)
    bx = bx * rp_scale
    by = by * rp_scale
    abs_bx, abs_by = xp.maximum(bx, -bx), xp.maximum(by, -by)
    # Yaw adds +c to motors 1,3 and -c to 2,4. For a yaw share c between 0 and cz the
    # collective must lie in [L(c), U(c)] with L(c) = lo + max(|by| - c, |bx| + c) and
    # U(c) = hi - max(|by| + c, |bx| - c).
    # 2. collective: the nearest to the demand that some share of the yaw allows
    c_lo, c_hi = xp.minimum(cz, zero), xp.maximum(cz, zero)
    c0 = xp.minimum(xp.maximum(0.5 * (abs_by - abs_bx), c_lo), c_hi)
    a_lo = lo + xp.maximum(abs_by - c0, abs_bx + c0)
    c1 = xp.minimum(xp.maximum(0.5 * (abs_bx - abs_by), c_lo), c_hi)
    a_hi = hi - xp.maximum(abs_by + c1, abs_bx - c1)
    a = xp.minimum(xp.maximum(a, a_lo), a_hi)
    # 3. yaw: as much of the demand as fits at that collective
    c_min = xp.maximum(lo + abs_by - a, a - hi + abs_bx)
    c_max = xp.minimum(a - lo - abs_bx, hi - abs_by - a)
    cz = xp.minimum(xp.maximum(cz, c_min), c_max)
    t1, t2, t3, t4 = by + cz, bx - cz, -by + cz, -bx - cz
    inv = 1.0 / smax
    return (
        xp.sqrt(xp.minimum(xp.maximum(a + t1, lo), hi)) * inv,
        xp.sqrt(xp.minimum(xp.maximum(a + t2, lo), hi)) * inv,
        xp.sqrt(xp.minimum(xp.maximum(a + t3, lo), hi)) * inv,
        xp.sqrt(xp.minimum(xp.maximum(a + t4, lo), hi)) * inv,
    )


def _desaturate_scalar(a, bx, by, cz, lo, hi, span, smax) -> tuple:
    """Steps 1-3 of ``mix`` for one vehicle: the same operations in the same order, with
    ``max``/``min``/``where`` written as comparisons (``max(x, y)`` is ``y if y > x else x``,
    ``min(x, y)`` is ``y if y < x else x``): bit-identical, without a call per operation."""
    # 1. roll/pitch
    t = -bx
    ax_ = t if t > bx else bx
    t = -by
    ay_ = t if t > by else by
    rp_spread = 2.0 * (ay_ if ay_ > ax_ else ax_)
    if rp_spread > span:
        d = rp_spread if rp_spread > 1e-300 else 1e-300
        rp_scale = span / d
    else:
        rp_scale = 1.0
    bx = bx * rp_scale
    by = by * rp_scale
    t = -bx
    abs_bx = t if t > bx else bx
    t = -by
    abs_by = t if t > by else by
    # 2. collective
    c_lo = 0.0 if 0.0 < cz else cz
    c_hi = 0.0 if 0.0 > cz else cz
    t = 0.5 * (abs_by - abs_bx)
    t = c_lo if c_lo > t else t
    c0 = c_hi if c_hi < t else t
    u, v = abs_by - c0, abs_bx + c0
    a_lo = lo + (v if v > u else u)
    t = 0.5 * (abs_bx - abs_by)
    t = c_lo if c_lo > t else t
    c1 = c_hi if c_hi < t else t
    u, v = abs_by + c1, abs_bx - c1
    a_hi = hi - (v if v > u else u)
    a = a_lo if a_lo > a else a
    a = a_hi if a_hi < a else a
    # 3. yaw
    u, v = lo + abs_by - a, a - hi + abs_bx
    c_min = v if v > u else u
    u, v = a - lo - abs_bx, hi - abs_by - a
    c_max = v if v < u else u
    cz = c_min if c_min > cz else cz
    cz = c_max if c_max < cz else cz
    t1, t2, t3, t4 = by + cz, bx - cz, -by + cz, -bx - cz
    inv = 1.0 / smax
    s1, s2, s3, s4 = a + t1, a + t2, a + t3, a + t4
    s1 = lo if lo > s1 else s1
    s1 = hi if hi < s1 else s1
    s2 = lo if lo > s2 else s2
    s2 = hi if hi < s2 else s2
    s3 = lo if lo > s3 else s3
    s3 = hi if hi < s3 else s3
    s4 = lo if lo > s4 else s4
    s4 = hi if hi < s4 else s4
    return (sqrt(s1) * inv, sqrt(s2) * inv, sqrt(s3) * inv, sqrt(s4) * inv)



def rotor_power_w(u, geo: MixerGeometry):
    """Σ c_Q σ_i³ (W): the rotors' aerodynamic shaft power at the normalised motor commands ``u``
    (the last axis the four motors), σ_i = u_i σ_max. Numpy rows."""
    import numpy as np
    s = np.asarray(u, dtype=float) * geo.rotor_speed_max_rad_s
    return geo.torque_coefficient_nm_per_rad_s2 * np.sum(s * s * s, axis=-1)


def rotor_energy_j(t_s, command, geo: MixerGeometry, max_gap_s: float | None = None) -> float:
    """∫ Σ c_Q σ_i³ dt (J): the rotors' aerodynamic shaft work for commands ``(T, τx, τy, τz)``
    (rows of ``command``, N and N m) at times ``t_s``, each mixed for ``geo`` into the rotor
    speeds σ_i = u_i σ_max it asks for. Each sample counts until the next (the last one for the
    first interval); with ``max_gap_s`` a longer gap (the law not running: disarmed) counts
    nothing. The one formula of ``compare``'s and ``fly``'s energy (and the batch campaign's)."""
    import numpy as np

    from sitl.mathops import ARRAY
    t = np.asarray(t_s, dtype=float)
    c = np.asarray(command, dtype=float).reshape(len(t), 4) if len(t) else np.zeros((0, 4))
    if len(t) == 0:
        return 0.0
    power_w = rotor_power_w(np.array(mix(c[:, 0], c[:, 1], c[:, 2], c[:, 3], geo, ARRAY)).T, geo)
    dt = np.diff(t, append=t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0))
    if max_gap_s is not None:
        dt = np.where(dt > max_gap_s, 0.0, dt)
    return float(np.sum(power_w * dt))

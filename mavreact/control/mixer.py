"""The mixer: (T, τ) -> four normalised motor commands, the inverse of eq. (13) with
desaturation.

Mixing is linear in squared rotor speeds ``s_i = σ_i²``. When the exact solution leaves the
motors' range ``[σ_min², σ_max²]`` the mixer keeps the attitude torque first and gives up
collective thrust second, as autopilot mixers do:

1. if the torque alone needs a wider spread of rotor speeds than the motors have, the yaw
   torque is reduced first, then roll and pitch are scaled down together;
2. the collective is then shifted (down from the top, up from the bottom) until every motor
   is inside its range.

Array-generic: pass numpy arrays and ``xp=ARRAY`` for a batch.
"""
from __future__ import annotations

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
    zero = 0.0 * a
    # roll/pitch spread: motors 1,3 carry ±by and 2,4 carry ±bx
    rp_spread = 2.0 * xp.maximum(xp.maximum(bx, -bx), xp.maximum(by, -by))
    rp_scale = xp.where(rp_spread > span, span / xp.maximum(rp_spread, 1e-300 + zero), 1.0 + zero)
    bx = bx * rp_scale
    by = by * rp_scale
    # largest yaw fraction k in [0, 1] with spread(t_i = r_i + k y_i) <= span.
    # Pairs (i on +cz side {1,3}, j on -cz side {2,4}): r_i - r_j + 2k cz <= span and reverse.
    hi_pos = xp.maximum(by, -by)  # max over {1,3} of r_i
    hi_neg = xp.maximum(bx, -bx)  # max over {2,4} of r_j
    c2 = 2.0 * xp.maximum(cz, -cz)
    # worst pair: r_i = +hi on one side, r_j = -hi on the other side
    room = span - (hi_pos + hi_neg)
    k = xp.where(c2 > room, xp.maximum(room, zero) / xp.maximum(c2, 1e-300 + zero), 1.0 + zero)
    k = xp.minimum(xp.maximum(k, zero), 1.0 + zero)
    cz = cz * k
    t1, t2, t3, t4 = by + cz, bx - cz, -by + cz, -bx - cz
    t_max = xp.maximum(xp.maximum(t1, t2), xp.maximum(t3, t4))
    t_min = xp.minimum(xp.minimum(t1, t2), xp.minimum(t3, t4))
    # shift the collective into range: the torque is kept, thrust gives way
    a = xp.minimum(xp.maximum(a, lo - t_min), hi - t_max)
    inv = 1.0 / smax
    return (
        xp.sqrt(xp.minimum(xp.maximum(a + t1, lo), hi)) * inv,
        xp.sqrt(xp.minimum(xp.maximum(a + t2, lo), hi)) * inv,
        xp.sqrt(xp.minimum(xp.maximum(a + t3, lo), hi)) * inv,
        xp.sqrt(xp.minimum(xp.maximum(a + t4, lo), hi)) * inv,
    )

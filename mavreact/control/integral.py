"""The bounded integral term of the reactive laws: an option, off by default.

The paper's law has no integral action, so a steady disturbance (the drag of a steady wind)
leaves a steady position error: at equilibrium f_u must carry the disturbance, and eq. (34)'s
only position term gives it (1 + k_p k_d) p̃, 3 N/m with the paper's gains. The option adds

    İ = k_i p̃,  ‖I‖ ≤ I_max  (projected back onto the ball: a clamping anti-windup),
    f_u ← f_u − I,

so that I takes over the disturbance and p̃ → 0. I enters f_u *before* the saturation (19)/(20):
the torque sees only f̃ = sat(f_u), ‖f̃‖ ≤ α whatever I is, so Theorem 2's bounds (‖ω‖ ≤ α/k_ω,
‖τ‖ ≤ 2α) hold unchanged; I_max bounds the thrust the term can ask for (T = ‖f_u‖ ≤ ‖f_G −
m p̈_d − ...‖ + I_max). The integrator's own state is held by the caller (it is the only state of
the law) and updated once per control period from the same p̃ the law uses.

Stability of the linearised position loop with the term, m s³ + (m k_p + k_d) s² + (1 + k_p k_d) s
+ k_i (Routh): k_i < (m k_p + k_d)(1 + k_p k_d) / m, 6.7 N/(m s) for the paper's gains and mass.
The default k_i = 1 N/(m s) leaves a wide margin; I_max = 30 N holds the drag of a 12 m/s wind on
the paper's airframe (25 N) without asking more than 0.7 m g of extra thrust.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

DEFAULT_K_I = 1.0  # N per (m s)
DEFAULT_I_MAX_N = 30.0


@dataclass(frozen=True)
class IntegralGains:
    """``k_i`` (N per m s) and the bound ``i_max_n`` (N) of the integral term."""

    k_i: float = DEFAULT_K_I
    i_max_n: float = DEFAULT_I_MAX_N

    def __post_init__(self) -> None:
        for name in ("k_i", "i_max_n"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"integral {name} must be a finite number > 0, got {v!r}")


class PositionIntegral:
    """The integrator's state: the force ``force_ned_n`` (N, NED) the law subtracts from f_u."""

    def __init__(self, gains: IntegralGains = IntegralGains()) -> None:
        self.gains = gains
        self.force_ned_n = (0.0, 0.0, 0.0)

    def reset(self) -> None:
        self.force_ned_n = (0.0, 0.0, 0.0)

    def update(self, pos_ned_m, pos_des_ned_m, dt_s: float) -> tuple:
        """One control period: I += k_i p̃ dt, then back onto ‖I‖ ≤ I_max. Returns I."""
        k = self.gains.k_i * dt_s
        i = self.force_ned_n
        i = (i[0] + k * (pos_des_ned_m[0] - pos_ned_m[0]), i[1] + k * (pos_des_ned_m[1] - pos_ned_m[1]),
             i[2] + k * (pos_des_ned_m[2] - pos_ned_m[2]))
        n = math.sqrt(i[0] * i[0] + i[1] * i[1] + i[2] * i[2])
        lim = self.gains.i_max_n
        if n > lim:
            s = lim / n
            i = (i[0] * s, i[1] * s, i[2] * s)
        self.force_ned_n = i
        return i

    def applied(self, ref):
        """``ref`` carrying the term's force (``Reference.integral_force_ned_n``)."""
        return ref._replace(integral_force_ned_n=self.force_ned_n)

"""The reactive law's gains: one typed, validated, frozen dataclass (paper case 1 defaults)."""
from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass


class ThrustLaw(str, enum.Enum):
    """``norm``: T = ||f_u|| (eq. 32). ``proj``: T = e3ᵀ(q* ⊗ f_u ⊗ q), clipped at 0 (eq. 31)."""

    NORM = "norm"
    PROJ = "proj"


class Saturation(str, enum.Enum):
    """``exp``: eq. (19). ``hard``: eq. (20) (see ``law.saturate`` for its reading)."""

    EXP = "exp"
    HARD = "hard"


class GainsError(ValueError):
    """A gain outside its valid range; the message names the gain."""


@dataclass(frozen=True)
class Gains:
    """Gains of eqs. (16)/(34), (19)/(20), (21) and the case 2 yaw law.

    k_p (1/s) and k_d (N s/m) shape the backstepping law; k_omega (N m s/rad) damps the body
    rates; alpha (N m) bounds the injected torque; delta (N) regularises the direction of
    f_u; k_f (1/N) sets how fast (19) saturates; k_e (N m) is the heading gain of the yaw law.
    """

    k_p: float = 2.0
    k_d: float = 1.0
    k_omega: float = 3.0
    alpha: float = 5.0
    delta: float = 0.1
    k_f: float = 0.5
    k_e: float = 2.0
    thrust_law: ThrustLaw = ThrustLaw.NORM
    saturation: Saturation = Saturation.EXP

    def __post_init__(self) -> None:
        for name in ("k_p", "k_d", "k_omega", "alpha", "delta", "k_f", "k_e"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise GainsError(f"gain {name} must be a number, got {value!r}")
            if not math.isfinite(value) or value <= 0:
                raise GainsError(f"gain {name} must be a finite number > 0, got {value!r}")
            object.__setattr__(self, name, float(value))
        try:
            object.__setattr__(self, "thrust_law", ThrustLaw(self.thrust_law))
        except ValueError:
            raise GainsError(f"thrust_law must be one of norm, proj; got {self.thrust_law!r}") from None
        try:
            object.__setattr__(self, "saturation", Saturation(self.saturation))
        except ValueError:
            raise GainsError(f"saturation must be one of exp, hard; got {self.saturation!r}") from None

    @property
    def omega_bound_rad_s(self) -> float:
        """Theorem 2: ||ω|| ≤ α / k_ω."""
        return self.alpha / self.k_omega

    @property
    def torque_bound_nm(self) -> float:
        """Theorem 2: ||τ|| ≤ 2α."""
        return 2.0 * self.alpha

    def replace(self, **changes) -> Gains:
        return dataclasses.replace(self, **changes)


CASE1 = Gains()

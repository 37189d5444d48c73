"""The parachute: a drag canopy the controller opens through the sim link.

``HIL_ACTUATOR_CONTROLS`` controls[``CANOPY_CONTROL_INDEX``] (output 11, an auxiliary channel
PX4's simulator API carries beside the motors) above one half opens the canopy; once open it
stays open (a parachute is not packed in flight). Open, it pulls against the air velocity with
quadratic drag, ``a = -k |v| v`` with ``k = rho Cd A / (2 m)``, and the vehicle descends at
``terminal_speed_m_s``. The canopy's size is chosen for a descent of about 4.5 m/s with the
paper's 4.34 kg airframe, the rate recovery parachutes for this class of vehicle are sold for.
"""
from __future__ import annotations

import math

from .integrator import ground_contact, renormalize_quaternion, rk4_step
from .model import PlantParams, motors_derivative
from .wire import CANOPY_CONTROL_INDEX

AIR_DENSITY_KG_M3 = 1.225
CANOPY_DRAG_COEFFICIENT = 1.5
CANOPY_AREA_M2 = 2.3


def drag_constant(mass_kg: float, area_m2: float = CANOPY_AREA_M2, cd: float = CANOPY_DRAG_COEFFICIENT,
                  rho_kg_m3: float = AIR_DENSITY_KG_M3) -> float:
    """``k`` (1/m) of ``a = -k |v| v``."""
    return rho_kg_m3 * cd * area_m2 / (2.0 * mass_kg)


def terminal_speed_m_s(mass_kg: float, g_m_s2: float, **canopy) -> float:
    """The steady descent speed under the canopy: ``sqrt(g / k)``."""
    return math.sqrt(g_m_s2 / drag_constant(mass_kg, **canopy))


def canopy_open(controls) -> bool:
    return len(controls) > CANOPY_CONTROL_INDEX and controls[CANOPY_CONTROL_INDEX] > 0.5


def steps_under_canopy(x, u, p: PlantParams, dt_s: float, n_steps: int, ground: bool = True) -> tuple:
    """``n_steps`` RK4 steps of the motors model plus canopy drag on the translational motion."""
    k = drag_constant(p.mass)
    u1, u2, u3, u4 = u

    def f(_t, s):
        d = motors_derivative(s, u1, u2, u3, u4, p)
        vx, vy, vz = s[7], s[8], s[9]
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        return d[:7] + (d[7] - k * speed * vx, d[8] - k * speed * vy, d[9] - k * speed * vz) + d[10:]

    for _ in range(n_steps):
        x = renormalize_quaternion(rk4_step(f, 0.0, x, dt_s))
        if ground:
            x = ground_contact(x)
    return x

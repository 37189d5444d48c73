"""The simulated battery pack and PX4's low-battery failsafe.

Where it lives: in the controller, as PX4's ``battery_simulator`` runs inside the autopilot. The
sim link is PX4's simulator API (a contract with no battery message), and the controller knows
what the pack feeds: each rotor's commanded speed ``ω_i = u_i σ_max`` (the lockstep controls the
plant applies) and the rotor model (``MIX_CQ``), so the shaft power is ``Σ c_Q ω_i³`` exactly as
the plant's rotors absorb it (up to the motor lag).

Model (pure functions, SI): electrical power ``P = Σ c_Q ω_i³ / SIM_BAT_EFF + SIM_BAT_P_AUX``;
open-circuit voltage per cell linear in the state of charge between ``BAT1_V_EMPTY`` and
``BAT1_V_CHARGED`` (PX4's own voltage model); terminal voltage ``V = V_oc - I R`` with
``R = BAT1_R_INTERNAL`` and ``I`` from ``P = V I`` (the smaller root); charge counted in mAh on
sim time. The state of charge never drops below ``SIM_BAT_MIN_PCT`` (PX4 SITL's, default 0 here:
the pack empties). Warnings at PX4's thresholds (``BAT_LOW_THR``, ``BAT_CRIT_THR``,
``BAT_EMERGEN_THR``, fractions remaining); the action at critical and emergency is
``COM_LOW_BAT_ACT`` (0 warn only, 2 land, 3 return at critical and land at emergency), and an
armed vehicle may not arm again with the battery at critical or below (PX4's pre-arm check).
"""
from __future__ import annotations

import math

from .modes import FlightMode

WARNING_NONE, WARNING_LOW, WARNING_CRITICAL, WARNING_EMERGENCY = 0, 1, 2, 3
SEV_CRITICAL, SEV_WARNING, SEV_EMERGENCY = 2, 4, 0
# MAV_BATTERY_CHARGE_STATE of each warning level
CHARGE_STATE = {WARNING_NONE: 1, WARNING_LOW: 2, WARNING_CRITICAL: 3, WARNING_EMERGENCY: 4}
ACT_WARN, ACT_LAND, ACT_RETURN = 0, 2, 3


def param_rows():
    """(name, default, min, max, unit, description, integer): the pack (PX4's BAT1_*), the
    simulation (SIM_BAT_*) and the failsafe (BAT_*_THR, COM_LOW_BAT_ACT)."""
    return [
        ("BAT1_N_CELLS", 6, 1, 14, "", "number of cells in series", True),
        ("BAT1_CAPACITY", 10000.0, 1.0, 100000.0, "mAh", "pack capacity", False),
        ("BAT1_V_CHARGED", 4.05, 3.0, 4.5, "V", "cell voltage when full", False),
        ("BAT1_V_EMPTY", 3.5, 2.5, 4.0, "V", "cell voltage when empty", False),
        ("BAT1_R_INTERNAL", 0.02, 0.0, 1.0, "Ohm", "pack internal resistance", False),
        ("BAT1_SOURCE", 0, 0, 2, "", "battery state source: 0 power module (here: the simulated pack)", True),
        ("SIM_BAT_EFF", 0.75, 0.1, 1.0, "", "motor and ESC efficiency (shaft power / electrical power)", False),
        ("SIM_BAT_P_AUX", 8.0, 0.0, 500.0, "W", "avionics power drawn whenever the vehicle runs", False),
        ("SIM_BAT_MIN_PCT", 0.0, 0.0, 100.0, "%", "the simulated pack stops draining at this charge", False),
        ("BAT_LOW_THR", 0.15, 0.12, 0.5, "", "low battery: fraction remaining (warning)", False),
        ("BAT_CRIT_THR", 0.07, 0.05, 0.5, "", "critical battery: fraction remaining (COM_LOW_BAT_ACT)", False),
        ("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "", "emergency battery: fraction remaining (land)", False),
        ("COM_LOW_BAT_ACT", 3, 0, 3, "", "battery failsafe: 0 warn, 2 land, 3 return at critical and land at emergency",
         True),
    ]


def shaft_power_w(motors, sigma_max_rad_s: float, c_q: float) -> float:
    """Σ c_Q ω_i³ with ω_i = u_i σ_max (the contract's commanded rotor speed)."""
    return c_q * sum((min(1.0, max(0.0, u)) * sigma_max_rad_s) ** 3 for u in motors)


def terminal(v_oc: float, r_ohm: float, power_w: float) -> tuple[float, float]:
    """(terminal voltage V, current A) delivering ``power_w`` from ``v_oc`` through ``r_ohm``."""
    if power_w <= 0.0:
        return v_oc, 0.0
    if r_ohm <= 0.0:
        return v_oc, power_w / v_oc
    disc = v_oc * v_oc - 4.0 * r_ohm * power_w
    current = (v_oc - math.sqrt(disc)) / (2.0 * r_ohm) if disc > 0.0 else v_oc / (2.0 * r_ohm)
    return v_oc - current * r_ohm, current


def warning_level(remaining: float, low: float, critical: float, emergency: float) -> int:
    if remaining <= emergency:
        return WARNING_EMERGENCY
    if remaining <= critical:
        return WARNING_CRITICAL
    if remaining <= low:
        return WARNING_LOW
    return WARNING_NONE


class Battery:
    """The pack's state, integrated on sim time from the control steps (a vehicle service)."""

    def __init__(self, params, statustext=None, autopilot=None) -> None:
        self.params = params
        self.statustext = statustext or (lambda text, severity=6: None)
        self.autopilot = autopilot
        self.discharged_mah = 0.0
        self.voltage_v = self._v_oc(1.0)
        self.current_a = 0.0
        self.power_w = 0.0
        self.energy_j = 0.0
        self.warning = WARNING_NONE
        self._t_us = None
        self._acted = WARNING_NONE  # the highest level acted on

    def _v_oc(self, soc: float) -> float:
        p = self.params
        return p["BAT1_N_CELLS"] * (p["BAT1_V_EMPTY"] + (p["BAT1_V_CHARGED"] - p["BAT1_V_EMPTY"]) * soc)

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        return max(0.0, 1.0 - self.discharged_mah / self.params["BAT1_CAPACITY"])

    def step(self, t_us: int, motors, armed: bool) -> None:
        if self._t_us is None or t_us <= self._t_us:
            self._t_us = t_us
            return
        dt_s = (t_us - self._t_us) * 1e-6
        self._t_us = t_us
        p = self.params
        shaft = shaft_power_w(motors, p["MIX_SMAX"], p["MIX_CQ"]) if armed else 0.0
        self.power_w = shaft / p["SIM_BAT_EFF"] + p["SIM_BAT_P_AUX"]
        soc = self.remaining
        self.voltage_v, self.current_a = terminal(self._v_oc(soc), p["BAT1_R_INTERNAL"], self.power_w)
        floor = p["BAT1_CAPACITY"] * (1.0 - p["SIM_BAT_MIN_PCT"] / 100.0)
        self.discharged_mah = min(floor, self.discharged_mah + self.current_a * dt_s / 3.6)
        self.energy_j += self.voltage_v * self.current_a * dt_s

    # ------------------------------------------------------------------ the service hooks
    def on_state(self, state, vehicle) -> None:
        self.step(state.time_usec, vehicle.motors, vehicle.autopilot.armed)
        p = self.params
        level = warning_level(self.remaining, p["BAT_LOW_THR"], p["BAT_CRIT_THR"], p["BAT_EMERGEN_THR"])
        if level != self.warning:
            rising = level > self.warning
            self.warning = level
            if rising:
                self._announce(level)
        if self.autopilot is not None:
            self._failsafe()

    def _announce(self, level: int) -> None:
        pct = int(round(100 * self.remaining))
        act = int(self.params["COM_LOW_BAT_ACT"])
        if level == WARNING_LOW:
            self.statustext(f"Low battery level! Return advised ({pct}% remaining)", SEV_WARNING)
        elif level == WARNING_CRITICAL:
            what = {ACT_LAND: "landing", ACT_RETURN: "executing RTL"}.get(act, "return advised")
            self.statustext(f"Critical battery level! {what} ({pct}% remaining)", SEV_CRITICAL)
        elif level == WARNING_EMERGENCY:
            what = "landing" if act in (ACT_LAND, ACT_RETURN) else "landing advised"
            self.statustext(f"Emergency battery level! {what} ({pct}% remaining)", SEV_EMERGENCY)

    def _failsafe(self) -> None:
        ap = self.autopilot
        if self.warning <= self._acted or not (ap.armed and ap.in_air):
            return
        act = int(self.params["COM_LOW_BAT_ACT"])
        if self.warning == WARNING_CRITICAL:
            self._acted = WARNING_CRITICAL
            if act == ACT_RETURN and ap.mode is not FlightMode.RETURN and ap.mode is not FlightMode.LAND:
                ap.return_to_launch()
            elif act == ACT_LAND and ap.mode is not FlightMode.LAND:
                ap.land()
        elif self.warning >= WARNING_EMERGENCY:
            self._acted = WARNING_EMERGENCY
            if act in (ACT_LAND, ACT_RETURN) and ap.mode is not FlightMode.LAND:
                ap.land()

    def arming_refusal(self) -> str | None:
        """PX4's pre-arm check: no arming at critical or below."""
        if self.warning >= WARNING_CRITICAL:
            return f"Arming denied: battery {int(round(100 * self.remaining))}% is below BAT_CRIT_THR"
        return None

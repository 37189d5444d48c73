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

from mavreact.protocol.modes import FlightMode

WARNING_NONE, WARNING_LOW, WARNING_CRITICAL, WARNING_EMERGENCY = 0, 1, 2, 3
SEV_CRITICAL, SEV_WARNING, SEV_EMERGENCY = 2, 4, 0
# MAV_BATTERY_CHARGE_STATE of each warning level
CHARGE_STATE = {WARNING_NONE: 1, WARNING_LOW: 2, WARNING_CRITICAL: 3, WARNING_EMERGENCY: 4}
ACT_WARN, ACT_LAND, ACT_RETURN = 0, 2, 3
STEP_US = 20_000  # the pack is integrated at 50 Hz of sim time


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


# the airframe file's [battery] table: key -> parameter
AIRFRAME_KEYS = {"cells": "BAT1_N_CELLS", "capacity_mah": "BAT1_CAPACITY", "internal_resistance_ohm": "BAT1_R_INTERNAL",
                 "v_charged_per_cell_v": "BAT1_V_CHARGED", "v_empty_per_cell_v": "BAT1_V_EMPTY", "source": "BAT1_SOURCE"}


def airframe_defaults(path, specs: dict) -> dict:
    """The pack parameters an airframe TOML's ``[battery]`` table gives (an empty dict without
    one); an unknown key or a bad value is an error naming the file."""
    import tomllib

    from mavreact import input_file
    from mavreact.errors import UserError
    text = input_file.read_text(path, "airframe", f"--airframe {path}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"--airframe {path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise UserError(f"--airframe {path}: not an airframe: arrays or tables nested too deeply") from None
    table = data.get("battery", {})
    if not isinstance(table, dict):
        raise UserError(f"--airframe {path}: 'battery' must be a table")
    unknown = sorted(set(table) - set(AIRFRAME_KEYS))
    if unknown:
        raise UserError(f"--airframe {path}: [battery]: unknown key(s) {', '.join(unknown)} "
                        f"(known: {', '.join(AIRFRAME_KEYS)})")
    out = {}
    for key, value in table.items():
        name = AIRFRAME_KEYS[key]
        spec = specs[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"--airframe {path}: [battery] {key} must be a number, got {value!r}")
        reason = spec.check(float(value))
        if reason is not None:
            raise UserError(f"--airframe {path}: [battery] {key}: {reason}")
        out[name] = spec.coerce(value)
    return out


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
        self._consts = None
        self._version = None
        self.discharged_mah = 0.0
        self.voltage_v = self._v_oc(1.0)
        self.current_a = 0.0
        self.power_w = 0.0
        self.energy_j = 0.0
        self.warning = WARNING_NONE
        self._t_us = None
        self._acted = WARNING_NONE  # the highest level acted on

    def _constants(self) -> tuple:
        """What the step needs from the parameters, rebuilt when a parameter changes."""
        p = self.params
        if self._consts is None or self._version != p.version:
            self._version = p.version
            n = p["BAT1_N_CELLS"]
            self._consts = (n * p["BAT1_V_EMPTY"], n * (p["BAT1_V_CHARGED"] - p["BAT1_V_EMPTY"]), p["BAT1_CAPACITY"],
                            p["BAT1_R_INTERNAL"], p["MIX_CQ"] * p["MIX_SMAX"] ** 3 / p["SIM_BAT_EFF"],
                            p["SIM_BAT_P_AUX"], p["BAT1_CAPACITY"] * (1.0 - p["SIM_BAT_MIN_PCT"] / 100.0),
                            (p["BAT_LOW_THR"], p["BAT_CRIT_THR"], p["BAT_EMERGEN_THR"]))
        return self._consts

    def _v_oc(self, soc: float) -> float:
        v_empty, dv = self._constants()[:2]
        return v_empty + dv * soc

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        return max(0.0, 1.0 - self.discharged_mah / self._constants()[2])

    def step(self, t_us: int, motors, armed: bool) -> None:
        """Integrate up to ``t_us`` (every ``STEP_US`` of sim time: the motor commands sampled at
        50 Hz, far faster than the charge changes)."""
        if self._t_us is None or t_us < self._t_us:
            self._t_us = t_us
            return
        if t_us - self._t_us < STEP_US:
            return
        dt_s = (t_us - self._t_us) * 1e-6
        self._t_us = t_us
        v_empty, dv, capacity, r_ohm, k_shaft, p_aux, floor, _ = self._constants()
        shaft = 0.0
        if armed:
            for u in motors:
                u = 1.0 if u > 1.0 else (u if u > 0.0 else 0.0)
                shaft += u * u * u
        self.power_w = power = k_shaft * shaft + p_aux  # Σ c_Q (u σ_max)³ / η + avionics
        soc = 1.0 - self.discharged_mah / capacity
        self.voltage_v, self.current_a = terminal(v_empty + dv * (soc if soc > 0.0 else 0.0), r_ohm, power)
        used = self.discharged_mah + self.current_a * dt_s / 3.6
        self.discharged_mah = used if used < floor else floor
        self.energy_j += self.voltage_v * self.current_a * dt_s

    # ------------------------------------------------------------------ the service hooks
    def on_state(self, state, vehicle) -> None:
        t_us = state.time_usec
        if self._t_us is not None and self._t_us <= t_us < self._t_us + STEP_US:
            return  # between integration steps: nothing changes
        self.step(t_us, vehicle.motors, vehicle.autopilot.armed)
        low, critical, emergency = self._consts[7]
        level = warning_level(1.0 - self.discharged_mah / self._consts[2], low, critical, emergency)
        if level != self.warning:
            rising = level > self.warning
            self.warning = level
            if rising:
                self._announce(level)
        if self.autopilot is not None and self.warning > self._acted:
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

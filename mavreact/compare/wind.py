"""The steady position offset of each controller against steady wind speed (``analyze wind``).

Each run hovers the paper's airframe at a set-point 10 m up on the in-process plant
(``reproduce.run_case``: motors at 1 kHz, the law at 250 Hz, no noise), from rest at the
set-point with the rotors at hover speed, in a steady wind from the west (blowing toward +E,
``sitl.air``: rotor and body drag of the airframe's ``[aero]`` table, on at every speed, 0
included). The offset is the mean distance from the set-point over the last ``window_s``
seconds; ``settle_s`` is when the distance last fell below 0.1 m (None: never); ``tau_max_nm``
the largest ‖τ‖ the law asked for over the whole run, against its proven bound.
"""
from __future__ import annotations

import math

import numpy as np

from mavreact.control.controllers import ControllerConfig, ControllerName, controller_bounds
from mavreact.control.integral import IntegralGains
from mavreact.control.law import Reference
from mavreact.reproduce.cases import Case, CaseName
from mavreact.reproduce.run import SimulationDiverged, run_case
from sitl.air import Weather
from sitl.airframe import load_airframe

HOVER_NED_M = (0.0, 0.0, -10.0)
DEFAULT_SPEEDS_M_S = tuple(float(v) for v in range(0, 13, 2))
DEFAULT_DURATION_S = 60.0
WINDOW_S = 10.0
SETTLED_M = 0.1


def hover_case(duration_s: float) -> Case:
    a = load_airframe()
    s = a.hover_rotor_speed_rad_s
    x0 = HOVER_NED_M + (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, s, s, s, s)
    ref = Reference(pos_ned_m=HOVER_NED_M)
    return Case(CaseName.CASE1, duration_s, lambda _t: ref, 0.0, initial_state=x0)


def offset_run(controller: str, wind_m_s: float, duration_s: float = DEFAULT_DURATION_S,
               integral: IntegralGains | None = None, window_s: float = WINDOW_S) -> dict:
    """One hover in a steady wind of ``wind_m_s`` toward the east: the figures of the module doc."""
    name = ControllerName.parse(controller)
    config = None if name is ControllerName.REACTIVE else ControllerConfig(name)
    weather = Weather(wind_ned_m_s=(0.0, float(wind_m_s), 0.0), drag=True)
    try:
        r = run_case(hover_case(duration_s), actuators="motors", controller=config, weather=weather,
                     integral=integral, duration_s=duration_s)
    except SimulationDiverged:
        return {"controller": name.value, "wind_m_s": wind_m_s, "integral": integral is not None,
                "offset_m": None, "settle_s": None, "tau_max_nm": None, "diverged": True}
    err = np.linalg.norm(r.state[:, 0:3] - np.array(HOVER_NED_M), axis=1)
    last = r.t_s >= r.t_s[-1] - window_s
    above = np.nonzero(err > SETTLED_M)[0]
    settle = 0.0 if above.size == 0 else (None if above[-1] == len(err) - 1 else float(r.t_s[above[-1] + 1]))
    return {"controller": name.value, "wind_m_s": wind_m_s, "integral": integral is not None,
            "offset_m": float(err[last].mean()), "east_m": float(r.state[last, 1].mean()),
            "settle_s": settle, "tau_max_nm": float(r.tau_max_nm), "diverged": not math.isfinite(err[-1])}


def offsets(controllers, speeds=DEFAULT_SPEEDS_M_S, duration_s: float = DEFAULT_DURATION_S,
            integral: IntegralGains | None = None) -> list[dict]:
    rows = []
    for c in controllers:
        bound = controller_bounds(c)["torque_bound_nm"]
        for w in speeds:
            row = offset_run(c, w, duration_s)
            row["torque_bound_nm"] = bound
            rows.append(row)
            if integral is not None and ControllerName.parse(c) is not ControllerName.SE3:
                row = offset_run(c, w, duration_s, integral)
                row["torque_bound_nm"] = bound
                rows.append(row)
    return rows


def plot(rows: list[dict], path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    keys = sorted({(r["controller"], r["integral"]) for r in rows})
    for c, integ in keys:
        pts = [(r["wind_m_s"], r["offset_m"]) for r in rows if (r["controller"], r["integral"]) == (c, integ)
               and r["offset_m"] is not None]
        if pts:
            x, y = zip(*pts)
            ax.plot(x, y, "o-" if not integ else "s--", label=c + (" + integral" if integ else ""))
    ax.set_xlabel("steady wind speed (m/s)")
    ax.set_ylabel(f"steady position offset (m), mean of the last {WINDOW_S:g} s")
    ax.set_yscale("symlog", linthresh=0.01)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title("Hover 10 m up in a steady wind (rotor + body drag, paper airframe)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)

"""``mavreact report DIR``: the figures and the summary of a flight directory.

The summary (printed as a table and saved as ``summary.json``) gives the duration, the RMS
and maximum tracking error, the maximum body rate against the paper's bound α/k_ω, the
largest torque against α and the time saturated (any motor command at its limit while
the others still drive, from ``SERVO_OUTPUT_RAW``). Each number says where it came from:

- tracking error: the controller's ``law.csv`` reference against the truth CSV's position
  (both on sim time, 50 and 100 Hz; ``fly`` writes both), over the rows flown in a mission
  when the log marks them (``mission_seq``), else the truth CSV's desired
  position (``pdx..pdz``, from ``reproduce``), else the vehicle's ``RCT_ERR``, else
  ``POSITION_TARGET_LOCAL_NED`` against the position. The last two are telemetry on the wall
  clock: at ``--speed max`` only a few samples per flight;
- body rate: the truth CSV's ``wx..wz``, else ``ATTITUDE``;
- torque: the commanded torque of ``law.csv``, else of ``RCT_TX..RCT_TZ``, else the truth
  CSV's torque (the rotor torque applied, from ``mavreact sitl``; the commanded one, from
  ``reproduce``);
- time saturated: the motor commands of ``law.csv`` (its thrust and torque mixed, as the
  vehicle mixes them), else ``SERVO_OUTPUT_RAW`` (telemetry on the wall clock);
- rotor energy: the shaft work ∫ Σ c_Q σ_i³ dt of the rotor speeds the law's commands ask for
  (``law.csv``, mixed for the ``MIX_*`` parameters the vehicle logged), the formula ``compare``
  uses (``control.mixer.rotor_energy_j``).

Everything is on sim time and ends at the flight's end (``flight_window``): the touchdown of its
last landing, else the end of the logs. The rows after it (the vehicle resting on the ground
until ``fly`` stops the processes, a moment the wall clock decides) are left out, so the same
flight gives the same numbers however long it sat there.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from mavreact.atomic_file import write_atomic

from .flight import FlightRecord, Series, load_flight
from .flight_series import FlightSeries, controller_summary, flight_series

MOTOR_HIGH, MOTOR_LOW, MOTOR_DRIVING = 0.995, 0.005, 0.05
MAX_GAP_S = 1.0  # a gap in the motor stream longer than this does not count as saturated time
TOUCHDOWN_BAND_M = 0.02  # within this of the ground it rests on, the vehicle has touched down


def saturated_time_s(motors: Series | None) -> float | None:
    """Seconds during which a motor command sat at a limit (>= 0.995, or <= 0.005 while
    another motor still drives): each sample counts until the next one, gaps over 1 s not."""
    if motors is None or len(motors) < 2:
        return None
    u = motors.v
    hi, lo = u.max(axis=1), u.min(axis=1)
    sat = (hi >= MOTOR_HIGH) | ((lo <= MOTOR_LOW) & (hi > MOTOR_DRIVING))
    dt = np.diff(motors.t)
    dt = np.where(dt > MAX_GAP_S, 0.0, dt)
    return float(np.sum(dt[sat[:-1]]))


def law_motors(flight: FlightRecord) -> Series | None:
    """The four motor commands the law's rows asked for (``law.csv``'s thrust and torque mixed
    for the vehicle's rotors, as its control step mixes them), on sim time; None without it."""
    law = flight.law
    if law is None or not len(law["t"]):
        return None
    from mavreact.control.mixer import mix
    from sitl.mathops import ARRAY
    u = np.column_stack(mix(law["thrust"], law["tau_x"], law["tau_y"], law["tau_z"], mixer_geometry_of(flight),
                            xp=ARRAY))
    return Series(law["t"], np.where(np.isfinite(u), u, 0.0))


def flight_end_s(flight: FlightRecord) -> float | None:
    """The sim time the flight ends at: the touchdown of its last landing (``landing_summary``),
    else None (the logs' end)."""
    landing = landing_summary(flight)
    return None if landing is None else landing["touchdown_s"]


def cut_after(cols: dict | None, end_s: float | None) -> dict | None:
    """A sim-time log's columns (``t`` among them) without the rows after ``end_s`` (None: as
    they are)."""
    if cols is None or end_s is None or not len(cols["t"]):
        return cols
    keep = cols["t"] <= end_s
    return {k: v[keep] for k, v in cols.items()}


def flight_window(flight: FlightRecord, end_s: float | None) -> FlightRecord:
    """``flight`` with its sim-time logs (truth, law) cut after ``end_s`` (None: as it is)."""
    if end_s is None:
        return flight
    from dataclasses import replace
    return replace(flight, truth=cut_after(flight.truth, end_s), law=cut_after(flight.law, end_s))


def mixer_geometry_of(flight: FlightRecord):
    """The rotor constants the vehicle flew with: the default airframe's (``fly`` flies it),
    each ``MIX_*`` parameter the tlog holds (a ``--param`` set it) in place of its default."""
    from mavreact.control.mixer import PAPER_QUAD_GEOMETRY
    params = flight.tlog.params if flight.tlog is not None else {}
    names = ("MIX_CT", "MIX_CQ", "MIX_ARM", "MIX_SMIN", "MIX_SMAX")
    return PAPER_QUAD_GEOMETRY._make(float(params.get(n, d)) for n, d in zip(names, PAPER_QUAD_GEOMETRY))


def flight_energy_j(flight: FlightRecord) -> tuple[float | None, str | None]:
    """(J, source): the rotors' shaft work over the flight, ∫ Σ c_Q σ_i³ dt, from the law's
    commanded thrust and torque (``law.csv``, every row the law ran: armed, on sim time) mixed
    for the vehicle's rotors (``control.mixer.rotor_energy_j``, compare's formula); None
    without a law log. The battery's electrical energy is this over ``SIM_BAT_EFF`` plus
    ``SIM_BAT_P_AUX`` times the time (``vehicle.services.battery``)."""
    law = flight.law
    if law is None or not len(law["t"]):
        return None, None
    from mavreact.control.mixer import rotor_energy_j
    command = np.column_stack([law[k] for k in ("thrust", "tau_x", "tau_y", "tau_z")])
    return rotor_energy_j(law["t"], command, mixer_geometry_of(flight), MAX_GAP_S), "law.csv commands, mixed"


def summarize(flight: FlightRecord, sig: FlightSeries | None = None) -> dict:
    """The summary numbers (SI units, keys carry them); None where the flight lacks the data.
    The landing and a crash from the whole logs, the rest up to the flight's end
    (``flight_window``)."""
    whole = flight
    end_s = flight_end_s(flight)
    flight = flight_window(flight, end_s)
    sig = sig or flight_series(flight)
    out: dict = {"directory": str(flight.directory)}
    motors = law_motors(flight)
    spans = [s.t for s in (sig.position, sig.error, motors if motors is not None else sig.motors, sig.rate)
             if s is not None and len(s)]
    last = max(t[-1] for t in spans) if spans else None
    if last is not None and end_s is not None:
        last = min(last, end_s)  # telemetry (SERVO_OUTPUT_RAW) is not cut: it is not on sim time alone
    out["duration_s"] = float(last - min(t[0] for t in spans)) if spans else None
    if sig.error is not None and len(sig.error):
        e = sig.error.v
        out.update(rms_error_m=float(np.sqrt(np.mean(e ** 2))), max_error_m=float(e.max()),
                   final_error_m=float(e[-1]), error_source=sig.error_source)
    else:
        out.update(rms_error_m=None, max_error_m=None, final_error_m=None, error_source=None)
    bound = sig.alpha_nm / sig.k_omega
    out["rate_bound_rad_s"] = bound
    if sig.rate is not None and len(sig.rate):
        w = np.linalg.norm(sig.rate.v, axis=1)
        out.update(max_rate_rad_s=float(w.max()), time_rate_over_bound_s=_time_where(sig.rate.t, w > bound),
                   rate_source=sig.rate_source)
    else:
        out.update(max_rate_rad_s=None, time_rate_over_bound_s=None, rate_source=None)
    out["alpha_nm"] = sig.alpha_nm
    if sig.torque is not None and len(sig.torque):
        out.update(max_torque_nm=float(np.linalg.norm(sig.torque.v, axis=1).max()), torque_source=sig.torque_source)
    else:
        out.update(max_torque_nm=None, torque_source=None)
    out["time_saturated_s"] = saturated_time_s(motors if motors is not None else sig.motors)
    out["saturation_source"] = ("law.csv commands, mixed" if motors is not None
                                else "SERVO_OUTPUT_RAW" if sig.motors is not None else None)
    out["rotor_energy_j"], out["energy_source"] = flight_energy_j(flight)
    if sig.position is not None and len(sig.position) > 1:
        steps = np.linalg.norm(np.diff(sig.position.v, axis=0), axis=1)
        out["distance_flown_m"] = float(steps.sum())
        out["max_height_m"] = float(-sig.position.v[:, 2].min())
    else:
        out["distance_flown_m"] = out["max_height_m"] = None
    out["waypoints"] = int(len(flight.waypoints_ned_m))
    from .payload_log import summary as payload_summary
    out.update(payload_summary(flight.payload))
    out["landing"] = landing_summary(whole)
    out["crash"] = crash_summary(whole)
    out["end_s"] = end_s if end_s is not None else _last_t(flight)
    law = flight.law
    out["flown_s"] = (float(out["end_s"] - law["t"][0]) if law is not None and len(law["t"]) and out["end_s"] is not None
                      else None)
    out.update(weather_summary(flight))
    out.update(controller_summary(flight))
    return out


def _last_t(flight: FlightRecord) -> float | None:
    ends = [float(c["t"][-1]) for c in (flight.truth, flight.law) if c is not None and len(c["t"])]
    return max(ends) if ends else None


def crash_summary(flight: FlightRecord) -> dict | None:
    """Where and when the simulator saw the vehicle crash (truth.csv's ``crash`` column), or None."""
    truth = flight.truth
    if truth is None or "crash" not in truth:
        return None
    hit = np.nonzero(truth["crash"] == 1)[0]
    if not hit.size:
        return None
    k = int(hit[0])
    return {"t_s": float(truth["t"][k]), "north_m": float(truth["px"][k]), "east_m": float(truth["py"][k])}


def weather_summary(flight: FlightRecord) -> dict:
    """The air the flight met (truth.csv's wind columns): mean and largest wind speed (m/s)."""
    truth = flight.truth
    if truth is None or "wind_n" not in truth or not len(truth["t"]):
        return {"mean_wind_m_s": None, "max_wind_m_s": None}
    w = np.linalg.norm(np.column_stack([truth["wind_n"], truth["wind_e"], truth["wind_d"]]), axis=1)
    return {"mean_wind_m_s": float(w.mean()), "max_wind_m_s": float(w.max())}


def landing_summary(flight: FlightRecord) -> dict | None:
    """The landing on its own: touchdown time, vertical and total speed at touchdown and the
    horizontal distance from the landing target (the reference's north/east while landing),
    from ``law.csv``'s ``landing`` rows and the truth CSV; None without a landing."""
    law, truth = flight.law, flight.truth
    if law is None or "landing" not in law or truth is None or len(truth["t"]) < 2:
        return None
    flying = np.nonzero(law["landing"] == 0)[0]
    if not flying.size or flying[-1] == len(law["t"]) - 1:
        return None  # never in the air, or still in the air at the end: no landing
    rows = np.arange(len(law["t"])) > flying[-1]  # the last descent, after the flight
    t_land = float(law["t"][rows][0])
    target = (float(law["pdx"][rows][-1]), float(law["pdy"][rows][-1]))
    after = truth["t"] >= t_land
    if after.sum() < 2:
        return None
    pz = truth["pz"][after]
    ground = float(pz.max())  # NED: the lowest point reached is the ground it rests on
    k = int(np.nonzero(pz >= ground - TOUCHDOWN_BAND_M)[0][0])
    idx = np.nonzero(after)[0]
    i, j = idx[k], idx[max(k - 1, 0)]  # touchdown, and the last sample still coming down
    vz = float(truth["vz"][j])
    speed = float(math.sqrt(truth["vx"][j] ** 2 + truth["vy"][j] ** 2 + vz ** 2))
    return {"started_s": t_land, "touchdown_s": float(truth["t"][i]), "touchdown_vertical_speed_m_s": vz,
            "touchdown_speed_m_s": speed, "target_ned_m": list(target),
            "distance_from_target_m": float(math.hypot(truth["px"][i] - target[0], truth["py"][i] - target[1]))}


def _time_where(t: np.ndarray, mask: np.ndarray) -> float:
    if len(t) < 2:
        return 0.0
    dt = np.diff(t)
    return float(np.sum(np.where(dt > MAX_GAP_S, 0.0, dt)[mask[:-1]]))


ROWS = [  # (label, key, format, unit)
    ("duration", "duration_s", ".1f", "s"),
    ("RMS tracking error", "rms_error_m", ".3f", "m"),
    ("max tracking error", "max_error_m", ".3f", "m"),
    ("final tracking error", "final_error_m", ".3f", "m"),
    ("max angular rate", "max_rate_rad_s", ".3f", "rad/s"),
    ("bound α/k_ω", "rate_bound_rad_s", ".3f", "rad/s"),
    ("time over the rate bound", "time_rate_over_bound_s", ".2f", "s"),
    ("max torque ‖τ‖", "max_torque_nm", ".3f", "N m"),
    ("α", "alpha_nm", ".3f", "N m"),
    ("time saturated (motors)", "time_saturated_s", ".2f", "s"),
    ("rotor energy (shaft work)", "rotor_energy_j", ".0f", "J"),
    ("distance flown", "distance_flown_m", ".1f", "m"),
    ("touchdown speed", ("landing", "touchdown_speed_m_s"), ".2f", "m/s"),
    ("touchdown from target", ("landing", "distance_from_target_m"), ".2f", "m"),
    ("max height", "max_height_m", ".1f", "m"),
    ("mean wind", "mean_wind_m_s", ".1f", "m/s"),
    ("max wind (gusts, turbulence)", "max_wind_m_s", ".1f", "m/s"),
    ("crashed at", ("crash", "t_s"), ".2f", "s"),
    ("pictures taken", "captures", "d", ""),
]


def summary_table(summary: dict):
    """A rich Table of the summary."""
    from rich.table import Table
    title = f"flight {summary['directory']}"
    if summary.get("controller"):
        title += f", controller {summary['controller']}"
    table = Table(title=title, title_justify="left")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for label, key, fmt, unit in ROWS:
        if isinstance(key, tuple):
            value = (summary.get(key[0]) or {}).get(key[1])
        else:
            value = summary.get(key)
        table.add_row(label, "—" if value is None else format(value, fmt), unit)
    return table


def write_report(directory: str | Path, out_dir: str | Path | None = None, sysid: int | None = None,
                 sysid_required: bool = False, figures: bool = True) -> dict:
    """Draw every figure and write ``summary.json`` into ``out_dir`` (default: the flight
    directory); returns the summary with the list of figures written. ``sysid_required``: a
    tlog without ``sysid`` is a UserError (a user's --sysid), not a report of the truth alone.
    ``figures=False``: the summary alone, the same numbers (``fly --no-figures``, a campaign's
    runs: the figures take most of a short flight's report time)."""
    from .figures import draw_all

    flight = load_flight(directory, sysid, sysid_required)
    out = Path(out_dir) if out_dir is not None else flight.directory
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(flight)
    end_s = summary.get("end_s")
    flight = flight_window(flight, end_s)  # the figures and the estimator's numbers too
    sig = flight_series(flight)
    summary["figures"] = [p.name for p in draw_all(flight, sig, out)] if figures else []
    from . import estimation
    est = cut_after(estimation.load_estimator(flight.directory), end_s)  # the EKF's own log, when it flew on one
    summary["estimator"] = estimation.summary(est, flight.truth, flight.law)
    if figures and est is not None and flight.truth is not None and len(est["t"]):
        from .figures import _pyplot
        summary["figures"] += [p.name for p in estimation.draw(est, flight.truth, out, _pyplot())]
    summary["warnings"] = flight.warnings
    write_atomic(out / "summary.json", json.dumps(_finite(summary), indent=2) + "\n", new_mode=0o644)
    return summary


def _finite(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj

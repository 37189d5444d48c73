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
  ``reproduce``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .flight import Flight, Series, load_flight

DEFAULT_ALPHA_NM, DEFAULT_K_OMEGA = 5.0, 3.0
MOTOR_HIGH, MOTOR_LOW, MOTOR_DRIVING = 0.995, 0.005, 0.05
MAX_GAP_S = 1.0  # a gap in the motor stream longer than this does not count as saturated time
TOUCHDOWN_BAND_M = 0.02  # within this of the ground it rests on, the vehicle has touched down


@dataclass
class Signals:
    """The time series the figures and the summary use, chosen from the best source."""

    error: Series | None
    error_source: str | None
    position: Series | None  # x, y, z NED
    attitude_deg: Series | None  # roll, pitch, yaw
    rate: Series | None  # wx, wy, wz body rad/s
    rate_source: str | None
    torque: Series | None  # tx, ty, tz N m
    thrust: Series | None  # N
    torque_source: str | None
    motors: Series | None
    alpha_nm: float
    k_omega: float
    controller: str = "reactive"  # the controller that flew (law.csv ctrl, else RCT_CTRL)
    bounds: dict | None = None  # its proven omega_bound_rad_s / torque_bound_nm (None: none)

    @property
    def rate_bound_rad_s(self) -> float | None:
        if self.bounds is None:
            return self.alpha_nm / self.k_omega
        return self.bounds.get("omega_bound_rad_s")


def signals(flight: Flight) -> Signals:
    truth, tlog = flight.truth, flight.tlog
    named = tlog.named if tlog else {}
    params = tlog.params if tlog else {}
    alpha = params.get("RCT_ALPHA", DEFAULT_ALPHA_NM)
    k_omega = params.get("RCT_KW", DEFAULT_K_OMEGA)
    position = attitude = rate = None
    rate_source = None
    if truth is not None and len(truth["t"]):
        t = truth["t"]
        position = Series(t, np.column_stack([truth["px"], truth["py"], truth["pz"]]))
        attitude = Series(t, _degrees_unwrapped(_euler(np.column_stack([truth[k] for k in ("qw", "qx", "qy", "qz")]))))
        rate = Series(t, np.column_stack([truth["wx"], truth["wy"], truth["wz"]]))
        rate_source = "truth.csv"
    elif tlog is not None and tlog.attitude is not None:
        a = tlog.attitude
        attitude = Series(a.t, _degrees_unwrapped(a.v[:, 0:3]))
        rate = Series(a.t, a.v[:, 3:6])
        rate_source = "ATTITUDE"
    if position is None and tlog is not None and tlog.position is not None:
        position = tlog.position
    error, error_source = _error(flight, position)
    torque = thrust = None
    torque_source = None
    law = flight.law
    if law is not None and len(law["t"]):
        torque = Series(law["t"], np.column_stack([law["tau_x"], law["tau_y"], law["tau_z"]]))
        thrust = Series(law["t"], law["thrust"])
        torque_source = "commanded (law.csv)"
    elif all(k in named for k in ("RCT_TX", "RCT_TY", "RCT_TZ")):
        tx = named["RCT_TX"]
        torque = Series(tx.t, np.column_stack([tx.v, _on(named["RCT_TY"], tx.t), _on(named["RCT_TZ"], tx.t)]))
        thrust = named.get("RCT_T")
        torque_source = "commanded (RCT_TX..TZ)"
    elif truth is not None and len(truth["t"]):
        torque = Series(truth["t"], np.column_stack([truth["tau_x"], truth["tau_y"], truth["tau_z"]]))
        thrust = Series(truth["t"], truth["thrust"])
        torque_source = "truth.csv"
    return Signals(error, error_source, position, attitude, rate, rate_source, torque, thrust, torque_source,
                   tlog.motors if tlog else None, alpha, k_omega, *_flown_controller(flight))


def _flown_controller(flight: Flight) -> tuple[str, dict | None]:
    c = controller_summary(flight)
    first = c["controller"].split(",")[0]
    return c["controller"], c["controller_bounds"].get(first)


def _error(flight: Flight, position: Series | None) -> tuple[Series | None, str | None]:
    truth, tlog, law = flight.truth, flight.tlog, flight.law
    if law is not None and "mission_seq" in law and (law["mission_seq"] >= 0).any():
        # the mission flown, not the waiting and hovering around it, whose length depends on
        # the wall clock (a fleet's vehicles end at different sim times)
        law = {k: v[law["mission_seq"] >= 0] for k, v in law.items()}
        where = " (mission items flown"
    else:
        where = " ("
    if law is not None and "landing" in law and (law["landing"] == 0).any() and (law["landing"] != 0).any():
        # in flight, against a reference the vehicle can reach: the landing's reference sinks
        # below the ground while the vehicle sits on it (reported apart, ``landing_summary``)
        law = {k: v[law["landing"] == 0] for k, v in law.items()}
        where += ", in flight" if where != " (" else "in flight"
    where = "" if where == " (" else where + ")"
    if law is not None and len(law["t"]):
        t, pd = law["t"], np.column_stack([law["pdx"], law["pdy"], law["pdz"]])
        if truth is not None and len(truth["t"]) > 1:  # the reference against where the vehicle truly was
            inside = (t >= truth["t"][0]) & (t <= truth["t"][-1])
            if inside.any():
                p = np.column_stack([np.interp(t[inside], truth["t"], truth[k]) for k in ("px", "py", "pz")])
                return Series(t[inside], np.linalg.norm(pd[inside] - p, axis=1)), "law.csv p_d vs truth.csv" + where
        p = np.column_stack([law["px"], law["py"], law["pz"]])  # the position the law saw
        return Series(t, np.linalg.norm(pd - p, axis=1)), "law.csv" + where
    if truth is not None and len(truth["t"]):
        pd = np.column_stack([truth["pdx"], truth["pdy"], truth["pdz"]])
        ok = np.all(np.isfinite(pd), axis=1)
        if ok.any():
            p = np.column_stack([truth["px"], truth["py"], truth["pz"]])
            return Series(truth["t"][ok], np.linalg.norm(pd[ok] - p[ok], axis=1)), "truth.csv p_d"
    if tlog is not None and "RCT_ERR" in tlog.named:
        return tlog.named["RCT_ERR"], "RCT_ERR"
    if tlog is not None and tlog.target is not None and position is not None and len(position) > 1:
        tgt = tlog.target
        inside = (tgt.t >= position.t[0]) & (tgt.t <= position.t[-1])
        if inside.any():
            p = np.column_stack([np.interp(tgt.t[inside], position.t, position.v[:, i]) for i in range(3)])
            return Series(tgt.t[inside], np.linalg.norm(tgt.v[inside] - p, axis=1)), "POSITION_TARGET_LOCAL_NED"
    return None, None


def _degrees_unwrapped(rpy_rad: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw in degrees with yaw unwrapped (no jumps at ±180°)."""
    out = np.degrees(rpy_rad)
    if len(out):
        out[:, 2] = np.degrees(np.unwrap(rpy_rad[:, 2]))
    return out


def _on(s: Series, t: np.ndarray) -> np.ndarray:
    return np.interp(t, s.t, s.v)


def _euler(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad, ZYX) of rows of scalar-first unit quaternions."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack([roll, pitch, yaw])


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


def summarize(flight: Flight, sig: Signals | None = None) -> dict:
    """The summary numbers (SI units, keys carry them); None where the flight lacks the data."""
    sig = sig or signals(flight)
    out: dict = {"directory": str(flight.directory)}
    spans = [s.t for s in (sig.position, sig.error, sig.motors, sig.rate) if s is not None and len(s)]
    out["duration_s"] = float(max(t[-1] for t in spans) - min(t[0] for t in spans)) if spans else None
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
    out["time_saturated_s"] = saturated_time_s(sig.motors)
    if sig.position is not None and len(sig.position) > 1:
        steps = np.linalg.norm(np.diff(sig.position.v, axis=0), axis=1)
        out["distance_flown_m"] = float(steps.sum())
        out["max_height_m"] = float(-sig.position.v[:, 2].min())
    else:
        out["distance_flown_m"] = out["max_height_m"] = None
    out["waypoints"] = int(len(flight.waypoints_ned_m))
    from .payload_log import summary as payload_summary
    out.update(payload_summary(flight.payload))
    out["landing"] = landing_summary(flight)
    out.update(controller_summary(flight))
    return out


def landing_summary(flight: Flight) -> dict | None:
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


def controller_summary(flight: Flight) -> dict:
    """Which controller flew (``law.csv``'s ``ctrl``, else the ``RCT_CTRL`` parameter) and its
    proven bounds with the flight's gains."""
    from mavreact.control.controllers import NAMES, ControllerName, controller_bounds
    from mavreact.control.feedforward import FeedForward
    from mavreact.control.gains import Gains
    params = flight.tlog.params if flight.tlog else {}
    law = flight.law
    codes = []
    if law is not None and "ctrl" in law and len(law["ctrl"]):
        codes = sorted({int(c) for c in law["ctrl"]})
    elif "RCT_CTRL" in params:
        codes = [int(params["RCT_CTRL"])]
    names = [ControllerName.from_code(c).value for c in codes if 0 <= c < len(NAMES)] or ["reactive"]
    try:
        gains = Gains(alpha=params.get("RCT_ALPHA", DEFAULT_ALPHA_NM), k_omega=params.get("RCT_KW", DEFAULT_K_OMEGA))
        ff = FeedForward(rate_max_rad_s=params.get("RCT_FF_WMAX", 0.5), torque_max_nm=params.get("RCT_FF_TMAX", 0.5))
    except ValueError:
        gains, ff = Gains(), FeedForward()
    bounds = {n: controller_bounds(n, gains, ff) for n in names}
    return {"controller": names[0] if len(names) == 1 else ",".join(names), "controller_bounds": bounds}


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
    ("distance flown", "distance_flown_m", ".1f", "m"),
    ("touchdown speed", ("landing", "touchdown_speed_m_s"), ".2f", "m/s"),
    ("touchdown from target", ("landing", "distance_from_target_m"), ".2f", "m"),
    ("max height", "max_height_m", ".1f", "m"),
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


def write_report(directory: str | Path, out_dir: str | Path | None = None, sysid: int | None = None) -> dict:
    """Draw every figure and write ``summary.json`` into ``out_dir`` (default: the flight
    directory); returns the summary with the list of figures written."""
    from .figures import draw_all

    flight = load_flight(directory, sysid)
    out = Path(out_dir) if out_dir is not None else flight.directory
    out.mkdir(parents=True, exist_ok=True)
    sig = signals(flight)
    summary = summarize(flight, sig)
    summary["figures"] = [p.name for p in draw_all(flight, sig, out)]
    from . import estimation
    est = estimation.load_estimator(flight.directory)  # the EKF's own log, when it flew on one
    summary["estimator"] = estimation.summary(est, flight.truth, flight.law)
    if est is not None and flight.truth is not None and len(est["t"]):
        from .figures import _pyplot
        summary["figures"] += [p.name for p in estimation.draw(est, flight.truth, out, _pyplot())]
    summary["warnings"] = flight.warnings
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(_finite(summary), indent=2) + "\n")
    tmp.replace(out / "summary.json")
    return summary


def _finite(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj

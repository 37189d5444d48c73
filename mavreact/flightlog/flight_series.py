"""The time series a flight's report is drawn and summed up from, each taken from the best
source the flight directory has (the choice is described in ``mavreact.flightlog.report``),
and the controller that flew with its proven bounds."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .flight import FlightRecord, Series

DEFAULT_ALPHA_NM, DEFAULT_K_OMEGA = 5.0, 3.0


@dataclass
class FlightSeries:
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


def flight_series(flight: FlightRecord) -> FlightSeries:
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
    return FlightSeries(error, error_source, position, attitude, rate, rate_source, torque, thrust, torque_source,
                   tlog.motors if tlog else None, alpha, k_omega, *_flown_controller(flight))


def _flown_controller(flight: FlightRecord) -> tuple[str, dict | None]:
    c = controller_summary(flight)
    first = c["controller"].split(",")[0]
    return c["controller"], c["controller_bounds"].get(first)


def _error(flight: FlightRecord, position: Series | None) -> tuple[Series | None, str | None]:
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


def controller_summary(flight: FlightRecord) -> dict:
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
        inertia = tuple(params.get(n, d) for n, d in zip(("RCT_JXX", "RCT_JYY", "RCT_JZZ"), FeedForward().inertia_kg_m2))
        ff = FeedForward(inertia, rate_max_rad_s=params.get("RCT_FF_WMAX", 0.5),
                         torque_max_nm=params.get("RCT_FF_TMAX", 0.5))
    except ValueError:
        gains, ff = Gains(), FeedForward()
    bounds = {n: controller_bounds(n, gains, ff) for n in names}
    return {"controller": names[0] if len(names) == 1 else ",".join(names), "controller_bounds": bounds}

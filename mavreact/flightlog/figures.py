"""The report's PNG figures (matplotlib, Agg), one function each, all on sim time.

- ``path_top.png``: the flown path seen from above (east right, north up) against the
  planned one, waypoints numbered, each picture the camera took and each payload event marked,
  the geofence (inclusion green, exclusion red) and the rally points;
- ``path_3d.png``: the same in 3-D (east, north, height up, so nothing is mirrored);
- ``tracking_error.png``: the position error norm, linear and log;
- ``attitude.png``: roll, pitch, yaw;
- ``angular_rate.png``: body rates and their norm with the bound α/k_ω (Theorem 2);
- ``torques.png``: torques and their norm with α and 2α, and the thrust;
- ``motors.png``: the four motor commands in [0, 1].
A figure whose data the flight lacks is drawn with a note saying what is missing.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mavreact.atomic_file import save_figure

from .areas import draw_areas_top
from .flight import FlightRecord
from .flight_series import FlightSeries
from .payload_log import draw_top as draw_payload_top

COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
DPI = 100


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _missing(ax, what: str) -> None:
    ax.text(0.5, 0.5, f"no data: {what}", ha="center", va="center", transform=ax.transAxes, color="gray")


def _save(fig, path: Path) -> Path:
    # fixed margins: tight_layout costs more than drawing the figure (log-scale ticks)
    if not any(getattr(a, "name", "") == "3d" for a in fig.axes):
        fig.subplots_adjust(left=0.11, right=0.98, top=0.93, bottom=0.09, hspace=0.12)
    save_figure(fig, path, dpi=DPI)
    _pyplot().close(fig)
    return path


def _bound_lines(ax, peak: float, bounds) -> None:
    """Draw each (value, linestyle, label) bound at ±value; a bound far above the data
    (over 3x its peak) is named in the legend instead, so the data keeps the scale."""
    for value, ls, label in bounds:
        if value <= 3 * peak:
            ax.axhline(value, color="tab:red", ls=ls, lw=1, label=label)
            ax.axhline(-value, color="tab:red", ls=ls, lw=1)
        else:
            ax.plot([], [], color="tab:red", ls=ls, lw=1, label=f"{label} (off scale)")


def path_top(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 7))
    if len(flight.planned_ned_m):
        p = flight.planned_ned_m
        ax.plot(p[:, 1], p[:, 0], "--", color="gray", lw=1.2, label="planned")
        w = flight.waypoints_ned_m
        ax.plot(w[:, 1], w[:, 0], "o", color="gray", ms=5)
        for i, (n, e, _) in enumerate(w):
            ax.annotate(str(i), (e, n), textcoords="offset points", xytext=(5, 5), fontsize=8, color="dimgray")
    if sig.position is not None:
        x = sig.position.v
        ax.plot(x[:, 1], x[:, 0], color="tab:blue", lw=1.5, label="flown")
        ax.plot(x[0, 1], x[0, 0], "^", color="tab:green", ms=8, label="start")
        ax.plot(x[-1, 1], x[-1, 0], "s", color="tab:red", ms=7, label="end")
    else:
        _missing(ax, "position")
    draw_payload_top(ax, flight.payload)
    draw_areas_top(ax, flight.areas)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("top view: flown path against the plan")
    return _save(fig, path)


def path_3d(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    if len(flight.planned_ned_m):
        p = flight.planned_ned_m
        ax.plot(p[:, 1], p[:, 0], -p[:, 2], "--", color="gray", lw=1.2, label="planned")
        w = flight.waypoints_ned_m
        ax.scatter(w[:, 1], w[:, 0], -w[:, 2], color="gray", s=15)
    if sig.position is not None:
        x = sig.position.v
        ax.plot(x[:, 1], x[:, 0], -x[:, 2], color="tab:blue", lw=1.5, label="flown")
    _equal_3d(ax, [a for a in (flight.planned_ned_m, sig.position.v if sig.position is not None else None)
                   if a is not None and len(a)])
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("height (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("3-D path against the plan")
    return _save(fig, path)


def _equal_3d(ax, arrays: list) -> None:
    """Same scale on all three axes (a 3-D path drawn to scale), at least 2 m per axis."""
    if not arrays:
        return
    pts = np.vstack(arrays)
    enu = np.column_stack([pts[:, 1], pts[:, 0], -pts[:, 2]])
    lo, hi = enu.min(axis=0), enu.max(axis=0)
    span = np.maximum(hi - lo, 2.0)
    mid = (lo + hi) / 2
    for setter, m, s in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, span):
        setter(m - s / 2 * 1.05, m + s / 2 * 1.05)
    ax.set_box_aspect(tuple(span))


def tracking_error(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    if sig.error is not None and len(sig.error):
        t, e = sig.error.t, sig.error.v
        rms = float(np.sqrt(np.mean(e ** 2)))
        ax[0].plot(t, e, color="tab:purple", lw=1.2, label="‖p_d − p‖")
        ax[0].axhline(rms, color="gray", ls="--", lw=1, label=f"RMS {rms:.3f} m")
        ax[1].semilogy(t, np.maximum(e, 1e-6), color="tab:purple", lw=1.2)
        ax[0].legend(loc="upper right", fontsize=8)
        ax[0].set_title(f"tracking error (from {sig.error_source})")
    else:
        _missing(ax[0], "no desired position in truth.csv, no RCT_ERR or POSITION_TARGET_LOCAL_NED in the tlog")
    ax[0].set_ylabel("position error (m)")
    ax[1].set_ylabel("position error (m, log)")
    ax[1].set_xlabel("sim time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
    return _save(fig, path)


def attitude(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 5))
    if sig.attitude_deg is not None:
        for i, name in enumerate(("roll", "pitch", "yaw")):
            ax.plot(sig.attitude_deg.t, sig.attitude_deg.v[:, i], color=COLOURS[i], lw=1.2, label=name)
        ax.legend(loc="upper right", fontsize=8)
    else:
        _missing(ax, "attitude")
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title("attitude (ZYX Euler angles of q_nb)")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def angular_rate(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 5))
    bound = sig.rate_bound_rad_s
    if sig.rate is not None:
        t, w = sig.rate.t, sig.rate.v
        for i, name in enumerate(("ω_x", "ω_y", "ω_z")):
            ax.plot(t, w[:, i], color=COLOURS[i], lw=1, label=name)
        ax.plot(t, np.linalg.norm(w, axis=1), color="k", lw=1.4, label="‖ω‖")
        ax.set_title(f"body rates (from {sig.rate_source})")
    else:
        _missing(ax, "body rates")
    peak = float(np.linalg.norm(sig.rate.v, axis=1).max()) if sig.rate is not None and len(sig.rate) else (bound or 1.0)
    if bound is not None:
        what = "α/k_ω" if sig.controller == "reactive" else "ω_B"
        _bound_lines(ax, peak, ((bound, "--", f"{sig.controller}: {what} = {bound:.3g} rad/s"),))
    else:
        ax.text(0.01, 0.97, f"{sig.controller}: no proven rate bound", transform=ax.transAxes, va="top", fontsize=8)
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("body rate FRD (rad/s)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


def torques(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    alpha = sig.alpha_nm
    if sig.torque is not None:
        t, tau = sig.torque.t, sig.torque.v
        for i, name in enumerate(("τ_x", "τ_y", "τ_z")):
            ax[0].plot(t, tau[:, i], color=COLOURS[i], lw=1, label=name)
        ax[0].plot(t, np.linalg.norm(tau, axis=1), color="k", lw=1.4, label="‖τ‖")
        ax[0].set_title(f"torque, {sig.torque_source}")
    else:
        _missing(ax[0], "torques")
    peak = float(np.abs(sig.torque.v).max()) if sig.torque is not None and len(sig.torque) else alpha
    _bound_lines(ax[0], peak, ((alpha, "--", f"α = {alpha:g} N m"), (2 * alpha, ":", f"2α = {2 * alpha:g} N m")))
    ax[0].set_ylabel("torque FRD (N m)")
    ax[0].legend(loc="upper right", fontsize=8)
    if sig.thrust is not None and len(sig.thrust):
        ax[1].plot(sig.thrust.t, sig.thrust.v, color="tab:brown", lw=1.2, label="thrust T")
        ax[1].legend(loc="upper right", fontsize=8)
    else:
        _missing(ax[1], "thrust")
    ax[1].set_ylabel("thrust (N)")
    ax[1].set_xlabel("sim time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
    return _save(fig, path)


def motors(flight: FlightRecord, sig: FlightSeries, path: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(10, 5))
    if sig.motors is not None:
        for i in range(4):
            ax.plot(sig.motors.t, sig.motors.v[:, i], color=COLOURS[i], lw=1, label=f"motor {i + 1}")
        ax.legend(loc="upper right", fontsize=8)
    else:
        _missing(ax, "SERVO_OUTPUT_RAW in the tlog")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("motor command (0..1)")
    ax.set_title("motor commands (SERVO_OUTPUT_RAW)")
    ax.grid(True, alpha=0.3)
    return _save(fig, path)


FIGURES = {
    "path_top.png": path_top, "path_3d.png": path_3d, "tracking_error.png": tracking_error,
    "attitude.png": attitude, "angular_rate.png": angular_rate, "torques.png": torques, "motors.png": motors,
}


def draw_all(flight: FlightRecord, sig: FlightSeries, out_dir: Path) -> list[Path]:
    """Every figure into ``out_dir``; returns the paths written."""
    return [draw(flight, sig, out_dir / name) for name, draw in FIGURES.items()]

"""The estimator's part of a flight report: its errors against ``truth.csv`` and two figures.

``estimator.csv`` (the controller's ``--estimator-csv``, ``mavreact.estimation.log``) is compared
with the simulator's ``truth.csv`` interpolated to its times, over the mission (the rows of
``law.csv`` with a mission item in flight) or the whole log when there is no mission:

- ``att_err_deg_rms``: the angle of ``q_est* ⊗ q_true``;
- ``vel_err_m_s_rms``, ``pos_err_m_rms``: the norms of the 3-D errors; ``pos_h_err_m_rms`` the
  horizontal part (what GPS's wander bounds);
- ``nees_mean``: the mean of ``e^T diag(P)^-1 e`` over position, velocity and attitude (9 degrees
  of freedom; the log keeps the covariance's diagonal, so correlations are left out).

Figures: ``estimator.png`` (the estimate against the truth, with its 2-sigma band) and
``innovations.png`` (GPS, baro and heading innovations and the test ratios against the gate).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mavreact.atomic_file import save_figure

from .flight import load_columns

ESTIMATOR_NAMES = ("estimator.csv", "estimator.csv.part")
COLUMNS = ["t", "n", "e", "d", "vn", "ve", "vd", "qw", "qx", "qy", "qz",
           "s_n", "s_e", "s_d", "s_vn", "s_ve", "s_vd", "s_ax", "s_ay", "s_az",
           "i_vn", "i_ve", "i_vd", "i_n", "i_e", "i_d", "i_baro", "i_hdg", "r_vel", "r_posh", "r_posv", "r_mag", "gps"]
NEES_DOF = 9


def load_estimator(directory: Path) -> dict | None:
    path = next((directory / n for n in ESTIMATOR_NAMES if (directory / n).is_file()), None)
    return load_columns(path, COLUMNS) if path is not None else None


def _quat_error_rad(q_est: np.ndarray, q_true: np.ndarray) -> np.ndarray:
    """(n, 3) body-frame rotation vectors of ``q_est* ⊗ q_true``."""
    w1, x1, y1, z1 = q_est.T
    w2, x2, y2, z2 = q_true.T
    w = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    v = np.stack([w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2,
                  w1 * y2 + x1 * z2 - y1 * w2 - z1 * x2,
                  w1 * z2 - x1 * y2 + y1 * x2 - z1 * w2], axis=1)
    v[w < 0] *= -1.0
    n = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(n, np.abs(w))
    scale = np.where(n > 1e-12, angle / np.maximum(n, 1e-300), 2.0)
    return v * scale[:, None]


def truth_at(truth: dict, t: np.ndarray) -> dict:
    """Truth interpolated to times ``t`` (quaternions normalised after interpolation)."""
    out = {k: np.interp(t, truth["t"], truth[k]) for k in ("px", "py", "pz", "vx", "vy", "vz")}
    q = np.stack([np.interp(t, truth["t"], truth[k]) for k in ("qw", "qx", "qy", "qz")], axis=1)
    out["q"] = q / np.linalg.norm(q, axis=1, keepdims=True)
    return out


def mission_window(law: dict | None) -> tuple[float, float] | None:
    if law is None or "mission_seq" not in law:
        return None
    rows = law["mission_seq"] >= 0
    if not rows.any():
        return None
    return float(law["t"][rows][0]), float(law["t"][rows][-1])


def errors(est: dict, truth: dict, window: tuple[float, float] | None = None) -> dict:
    """Error series of the estimate against the truth (inside ``window`` when given)."""
    t = est["t"]
    keep = (t >= truth["t"][0]) & (t <= truth["t"][-1])
    if window is not None:
        keep &= (t >= window[0]) & (t <= window[1])
    tr = truth_at(truth, t[keep])
    e = {k: v[keep] for k, v in est.items()}
    dp = np.stack([tr["px"] - e["n"], tr["py"] - e["e"], tr["pz"] - e["d"]], axis=1)
    dv = np.stack([tr["vx"] - e["vn"], tr["vy"] - e["ve"], tr["vz"] - e["vd"]], axis=1)
    dth = _quat_error_rad(np.stack([e["qw"], e["qx"], e["qy"], e["qz"]], axis=1), tr["q"])
    sig = np.stack([e[k] for k in ("s_n", "s_e", "s_d", "s_vn", "s_ve", "s_vd", "s_ax", "s_ay", "s_az")], axis=1)
    err = np.concatenate([dp, dv, dth], axis=1)
    nees = np.sum((err / np.maximum(sig, 1e-9)) ** 2, axis=1)
    return {"t": e["t"], "dp": dp, "dv": dv, "dth": dth, "nees": nees, "truth": tr, "est": e}


def summary(est: dict | None, truth: dict | None, law: dict | None, kind: str | None = None) -> dict:
    """The ``"estimator"`` block of ``summary.json``."""
    if est is None or truth is None or not len(est["t"]):
        return {"type": kind or "truth", "att_err_deg_rms": None, "vel_err_m_s_rms": None, "pos_err_m_rms": None,
                "pos_h_err_m_rms": None, "nees_mean": None}
    s = errors(est, truth, mission_window(law))
    if not len(s["t"]):
        s = errors(est, truth)
    def rms(a):
        return float(np.sqrt(np.mean(np.sum(a ** 2, axis=1)))) if len(a) else None
    return {"type": "ekf", "att_err_deg_rms": None if not len(s["t"]) else float(np.degrees(rms(s["dth"]))),
            "vel_err_m_s_rms": rms(s["dv"]), "pos_err_m_rms": rms(s["dp"]), "pos_h_err_m_rms": rms(s["dp"][:, :2]),
            "nees_mean": float(np.mean(s["nees"])) if len(s["t"]) else None, "nees_dof": NEES_DOF,
            "window": "mission items flown" if mission_window(law) else "whole log"}


def _euler_deg(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(np.unwrap(np.stack([roll, pitch, yaw], axis=1), axis=0))


def draw(est: dict, truth: dict, out_dir: Path, plt) -> list[Path]:
    """``estimator.png`` and ``innovations.png`` into ``out_dir``."""
    s = errors(est, truth)
    t, e, tr = s["t"], s["est"], s["truth"]
    paths = []
    fig, axes = plt.subplots(3, 3, figsize=(13, 9), sharex=True)
    rows = (("position (m)", ("n", "e", "d"), ("px", "py", "pz"), ("s_n", "s_e", "s_d")),
            ("velocity (m/s)", ("vn", "ve", "vd"), ("vx", "vy", "vz"), ("s_vn", "s_ve", "s_vd")))
    for r, (label, ek, tk, sk) in enumerate(rows):
        for c in range(3):
            ax = axes[r, c]
            ax.plot(t, tr[tk[c]], color="black", lw=1, label="truth")
            ax.plot(t, e[ek[c]], color="tab:blue", lw=1, label="estimate")
            ax.fill_between(t, e[ek[c]] - 2 * e[sk[c]], e[ek[c]] + 2 * e[sk[c]], color="tab:blue", alpha=0.2,
                            label="±2σ")
            ax.set_title(f"{label[:8].strip()} {'NED'[c]}")
            if c == 0:
                ax.set_ylabel(label)
    att_t = _euler_deg(tr["q"])
    att_e = _euler_deg(np.stack([e["qw"], e["qx"], e["qy"], e["qz"]], axis=1))
    sig_att = np.degrees(np.stack([e["s_ax"], e["s_ay"], e["s_az"]], axis=1))
    for c, name in enumerate(("roll", "pitch", "yaw")):
        ax = axes[2, c]
        ax.plot(t, att_e[:, c] - att_t[:, c], color="tab:blue", lw=1, label="estimate - truth")
        ax.fill_between(t, -2 * sig_att[:, c], 2 * sig_att[:, c], color="tab:blue", alpha=0.2, label="±2σ (body)")
        ax.set_title(f"{name} error (deg)")
        ax.set_xlabel("sim time (s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[2, 0].legend(loc="best", fontsize=8)
    fig.suptitle("EKF estimate against the simulator's truth")
    fig.subplots_adjust(left=0.07, right=0.98, top=0.92, bottom=0.07, hspace=0.3, wspace=0.25)
    paths.append(out_dir / "estimator.png")
    save_figure(fig, paths[-1], dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    gps = e["gps"] > 0
    for k, c in zip(("i_vn", "i_ve", "i_vd"), ("tab:blue", "tab:orange", "tab:green")):
        axes[0].plot(t, e[k], color=c, lw=0.8, label=k[2:])
    axes[0].set_ylabel("GPS velocity (m/s)")
    for k, c in zip(("i_n", "i_e", "i_d"), ("tab:blue", "tab:orange", "tab:green")):
        axes[1].plot(t, e[k], color=c, lw=0.8, label=k[2:])
    axes[1].set_ylabel("GPS position (m)")
    axes[2].plot(t, e["i_baro"], color="tab:purple", lw=0.8, label="baro height (m)")
    axes[2].plot(t, np.degrees(e["i_hdg"]), color="tab:brown", lw=0.8, label="heading (deg)")
    axes[2].set_ylabel("baro, heading")
    for k, c in zip(("r_vel", "r_posh", "r_posv", "r_mag"), COLOURS4):
        axes[3].plot(t, e[k], color=c, lw=0.8, label=k[2:])
    axes[3].axhline(1.0, color="tab:red", ls="--", lw=1, label="gate")
    axes[3].set_yscale("symlog", linthresh=0.1)
    axes[3].set_ylabel("test ratio")
    axes[3].set_xlabel("sim time (s)")
    if (~gps).any() and gps.any():
        for ax in axes:
            ax.fill_between(t, 0, 1, where=~gps, transform=ax.get_xaxis_transform(), color="tab:red", alpha=0.1,
                            label=None)
        axes[0].plot([], [], color="tab:red", alpha=0.3, lw=6, label="GPS not fused")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    fig.suptitle("EKF innovations and test ratios")
    fig.subplots_adjust(left=0.09, right=0.98, top=0.94, bottom=0.06, hspace=0.15)
    paths.append(out_dir / "innovations.png")
    save_figure(fig, paths[-1], dpi=100)
    plt.close(fig)
    return paths


COLOURS4 = ("tab:blue", "tab:orange", "tab:green", "tab:red")

"""Figures of a reproduction in the spirit of the paper's Figs. 2-8 (matplotlib, Agg).

- ``<case>_translation.png``: position and set-point per NED axis, position error per axis
  and its norm (log scale), velocity (Figs. 2 and 6);
- ``<case>_rotation.png``: attitude quaternion and body rates with the bound α/k_ω of
  Theorem 2 drawn (Figs. 3 and 7);
- ``<case>_torque.png``: commanded body torques and their norm with α and 2α drawn (whole
  run and the first 2 s), and the commanded thrust with the weight m g (Figs. 4 and 8);
- ``<case>_path3d.png`` (case 2): the flown path and the circle in 3-D (Fig. 5), drawn
  east-north-up (axes y east, x north, height ``-z``) so that it is not mirrored.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mavreact.atomic_file import save_figure
from mavreact.control.law import WORLD_GRAVITY_M_S2

from .cases import CaseName
from .run import RunResult

AXES = ("x (north)", "y (east)", "z (down)")
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
ZOOM_S = 2.0


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _title(result: RunResult) -> str:
    g = result.gains
    noise = f", noise PSD {result.noise_psd:g} (sample {result.noise_sample_time_s * 1e3:g} ms)" if result.noise_psd else ""
    ctrl = "" if result.controller is None else f"controller {result.controller.describe()}, "
    return (f"{result.case.name.value}: {ctrl}{result.actuators.value} actuators, thrust law {g.thrust_law.value}, "
            f"saturation {g.saturation.value}{noise}")


def translation_figure(result: RunResult, path: Path) -> None:
    plt = _pyplot()
    t, x, pd = result.t_s, result.state, result.pos_des_ned_m
    err = pd - x[:, 0:3]
    fig, ax = plt.subplots(4, 1, figsize=(11, 11), sharex=True)
    for i in range(3):
        ax[0].plot(t, x[:, i], color=COLOURS[i], label=f"p {AXES[i]}")
        ax[0].plot(t, pd[:, i], color=COLOURS[i], ls="--", lw=1, label=f"p_d {AXES[i]}")
        ax[1].plot(t, err[:, i], color=COLOURS[i], label=f"p̃ {AXES[i]}")
        ax[3].plot(t, x[:, 7 + i], color=COLOURS[i], label=f"v {AXES[i]}")
    ax[0].set_ylabel("position NED (m)")
    ax[1].set_ylabel("position error p_d − p (m)")
    ax[2].semilogy(t, np.maximum(result.error_m, 1e-12), color="k", label="‖p̃‖")
    ax[2].set_ylabel("‖p̃‖ (m, log)")
    ax[3].set_ylabel("velocity NED (m/s)")
    ax[3].set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle(_title(result) + "\ntranslational motion", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def rotation_figure(result: RunResult, path: Path) -> None:
    plt = _pyplot()
    t, x, g = result.t_s, result.state, result.gains
    bound = g.omega_bound_rad_s if result.controller is None else result.controller.bounds()["omega_bound_rad_s"]
    fig, ax = plt.subplots(2, 1, figsize=(11, 8), sharex=True)
    for i, name in enumerate(("q_w", "q_x", "q_y", "q_z")):
        ax[0].plot(t, x[:, 3 + i], color=COLOURS[i], label=name)
    ax[0].set_ylabel("attitude quaternion q_nb (-)")
    for i, name in enumerate(("ω_x", "ω_y", "ω_z")):
        ax[1].plot(t, x[:, 10 + i], color=COLOURS[i], label=name)
    ax[1].plot(t, np.linalg.norm(x[:, 10:13], axis=1), color="k", lw=1, label="‖ω‖")
    for sign in (1, -1) if bound is not None else ():
        ax[1].axhline(sign * bound, color="gray", ls="--", lw=1,
                      label=f"±ω bound = ±{bound:.3g} rad/s" if sign > 0 else None)
    ax[1].set_ylabel("body rate FRD (rad/s)")
    ax[1].set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle(_title(result) + "\nrotational motion", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def torque_figure(result: RunResult, path: Path, g_m_s2: float = WORLD_GRAVITY_M_S2) -> None:
    plt = _pyplot()
    t, c, gains, mass_kg = result.t_s, result.command, result.gains, result.mass_kg
    fig, ax = plt.subplots(3, 1, figsize=(11, 11))
    zoom_s = min(ZOOM_S, float(t[-1]))
    for a, t_end in ((ax[0], None), (ax[1], zoom_s)):
        for i, name in enumerate(("τ_x", "τ_y", "τ_z")):
            a.plot(t, c[:, 1 + i], color=COLOURS[i], label=name)
        a.plot(t, np.linalg.norm(c[:, 1:4], axis=1), color="k", lw=1, label="‖τ‖")
        a.axhline(gains.alpha, color="gray", ls="--", lw=1, label=f"±α = ±{gains.alpha:g} N m")
        a.axhline(-gains.alpha, color="gray", ls="--", lw=1)
        a.axhline(gains.torque_bound_nm, color="gray", ls=":", lw=1, label=f"2α = {gains.torque_bound_nm:g} N m")
        a.set_ylabel("commanded torque FRD (N m)")
        if t_end is not None:
            a.set_xlim(0.0, t_end)
            a.set_title(f"first {t_end:g} s", fontsize=9)
    ax[2].plot(t, c[:, 0], color="k", label="T commanded")
    ax[2].axhline(mass_kg * g_m_s2, color="gray", ls="--", lw=1, label=f"m g = {mass_kg * g_m_s2:.1f} N")
    ax[2].set_ylabel("commanded thrust (N)")
    for a in ax:
        a.set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle(_title(result) + "\ncontrol torque and thrust", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def path3d_figure(result: RunResult, path: Path) -> None:
    plt = _pyplot()
    x, pd = result.state, result.pos_des_ned_m
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    # drawn east-north-up so that the picture is not mirrored: (y, x, -z) of NED
    ax.plot(pd[:, 1], pd[:, 0], -pd[:, 2], color="gray", ls="--", lw=1.5, label="desired p_d")
    ax.plot(x[:, 1], x[:, 0], -x[:, 2], color="tab:blue", lw=1, label="flown p")
    ax.scatter([x[0, 1]], [x[0, 0]], [-x[0, 2]], color="tab:green", label="start")
    ax.set_xlabel("y east (m)")
    ax.set_ylabel("x north (m)")
    ax.set_zlabel("height −z (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(_title(result) + "\ntrajectory", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)


def write_figures(result: RunResult, out_dir: Path) -> list[Path]:
    """Write the case's PNG figures into ``out_dir``; return their paths."""
    name = result.case.name.value
    paths = [out_dir / f"{name}_translation.png", out_dir / f"{name}_rotation.png", out_dir / f"{name}_torque.png"]
    translation_figure(result, paths[0])
    rotation_figure(result, paths[1])
    torque_figure(result, paths[2])
    if result.case.name is CaseName.CASE2:
        paths.append(out_dir / f"{name}_path3d.png")
        path3d_figure(result, paths[3])
    return paths

"""The overlay figures of ``mavreact compare``: one colour per controller.

- ``compare_error.png``: ‖p_d − p‖ against time (log scale), the scored window shaded off;
- ``compare_path.png``: the path seen from above, with the reference;
- ``compare_torque.png``: ‖τ‖ against time, with each controller's proven bound (α, 2α for
  the paper's law);
- ``compare_rate.png``: ‖ω‖ against time, with each controller's proven rate bound (α/k_ω for
  the paper's law).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mavreact.atomic_file import save_figure

COLOURS = {"reactive": "tab:blue", "reactive-ff": "tab:green", "se3": "tab:red"}


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def write_figures(traces: dict, bounds: dict, title: str, out_dir: Path, error_after_s: float = 0.0) -> list[Path]:
    """Write the four overlays into ``out_dir``; ``bounds[name]`` holds the controller's
    ``omega_bound_rad_s`` and ``torque_bound_nm`` (None: none proven). Returns the paths."""
    plt = _pyplot()
    paths = []

    def save(fig, name):
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        path = out_dir / name
        save_figure(fig, path, dpi=100)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(10, 5))
    for name, tr in traces.items():
        ax.semilogy(tr.t_s, np.maximum(tr.error_m, 1e-7), color=COLOURS.get(name), lw=1.2, label=name)
    if error_after_s:
        ax.axvspan(0.0, error_after_s, color="0.9", label=f"first {error_after_s:g} s (not scored)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("tracking error ‖p_d − p‖ (m, log)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "compare_error.png")

    fig, ax = plt.subplots(figsize=(7, 7))
    first = next(iter(traces.values()))
    ax.plot(first.pos_des[:, 1], first.pos_des[:, 0], color="k", ls="--", lw=1, label="reference")
    for name, tr in traces.items():
        ax.plot(tr.state[:, 1], tr.state[:, 0], color=COLOURS.get(name), lw=1.2, label=name)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "compare_path.png")

    for kind, ylabel, fname in (("torque", "‖τ‖ commanded (N m)", "compare_torque.png"),
                                ("rate", "‖ω‖ (rad/s)", "compare_rate.png")):
        fig, ax = plt.subplots(figsize=(10, 5))
        for name, tr in traces.items():
            v = tr.command[:, 1:4] if kind == "torque" else tr.state[:, 10:13]
            ax.plot(tr.t_s, np.linalg.norm(v, axis=1), color=COLOURS.get(name), lw=1.1, label=name)
            b = bounds[name]["torque_bound_nm" if kind == "torque" else "omega_bound_rad_s"]
            if b is not None:
                what = "2 k_ω ω_B" if name == "reactive-ff" else ("2α" if kind == "torque" else "α/k_ω")
                ax.axhline(b, color=COLOURS.get(name), ls="--", lw=1, label=f"{name} bound {what} = {b:.3g}")
        if kind == "torque" and "reactive" in bounds and bounds["reactive"]["torque_bound_nm"] is not None:
            alpha = bounds["reactive"]["torque_bound_nm"] / 2.0
            ax.axhline(alpha, color="0.5", ls=":", lw=1, label=f"α = {alpha:g} N m")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        save(fig, fname)
    return paths

"""Figures of the region-of-attraction analysis (PNG, matplotlib's Agg backend)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .roa import RoaResult, tilt_bins


def plot_roa(result: RoaResult, path: str | Path) -> Path:
    """Convergence fraction against initial tilt (binned) over settle time against tilt.

    Written to a temporary file and renamed, so ``path`` is never left half-written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    s, c = result.setup, result.config
    bins = tilt_bins(result)
    tilt_deg = np.degrees(result.tilt_rad)
    conv = result.converged

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    lefts = [b["tilt_from_deg"] for b in bins]
    widths = [b["tilt_to_deg"] - b["tilt_from_deg"] for b in bins]
    fracs = [b["converged_fraction"] if b["converged_fraction"] is not None else 0.0 for b in bins]
    ax1.bar(lefts, fracs, width=widths, align="edge", color="tab:blue", edgecolor="white")
    for b, f in zip(bins, fracs):
        ax1.text(b["tilt_from_deg"] + 0.5 * (b["tilt_to_deg"] - b["tilt_from_deg"]), min(f, 0.93) + 0.02,
                 f"n={b['samples']}", ha="center", fontsize=7)
    ax1.set_ylim(0.0, 1.05)
    ax1.set_ylabel("converged fraction (-)")
    limit = _limit_label(result)
    ax1.set_title(f"Region of attraction: thrust law {s.gains.thrust_law.value}, saturation "
                  f"{s.gains.saturation.value}, {s.actuators.value} actuators, {limit}\n"
                  f"{c.samples} samples, |ω0| ≤ {c.max_rate_rad_s:g} rad/s, {c.duration_s:g} s, "
                  f"converged: err < {c.pos_tol_m:g} m and at rest", fontsize=9)
    ax1.grid(True, axis="y", alpha=0.3)

    ax2.scatter(tilt_deg[conv], result.settle_s[conv], s=6, color="tab:green", label="converged")
    if (~conv).any():
        ax2.scatter(tilt_deg[~conv], np.full((~conv).sum(), c.duration_s), s=10, marker="x",
                    color="tab:red", label="not converged (drawn at the end time)")
    ax2.set_xlim(0.0, 180.0)
    ax2.set_ylim(0.0, c.duration_s * 1.05)
    ax2.set_xlabel("initial tilt of body z from down (deg): 0 level, 180 inverted")
    ax2.set_ylabel("settle time (s)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="lower right", fontsize=8)

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fig.savefig(tmp, dpi=110, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
    return path


def _limit_label(result: RoaResult) -> str:
    s = result.setup
    a = s.airframe
    if s.actuators.value == "motors":
        return f"TWR {a.thrust_to_weight:.2f}"
    if s.max_thrust_n is None:
        return "no thrust limit"
    return f"T ≤ {s.max_thrust_n / (a.mass_kg * a.gravity_m_s2):.2f} m g"

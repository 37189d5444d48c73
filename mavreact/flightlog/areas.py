"""The geofence and rally points of a flight, for the report: read from the flight directory
(``fence_rally.plan``, which ``fly`` writes from what the vehicle holds, else the
``mission.plan``'s ``geoFence`` and ``rallyPoints``) and drawn on the top view: inclusion
areas green, exclusion areas red and hatched, polygons closed, circles to scale, rally points
as numbered flags.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

AREAS_NAME = "fence_rally.plan"


@dataclass(frozen=True)
class FlightAreas:
    fence: object  # mavreact.mission.fence.Fence in NED around home
    rally_ned_m: np.ndarray  # (n, 3)

    @property
    def empty(self) -> bool:
        return self.fence.empty and not len(self.rally_ned_m)


def load_areas(directory: Path, home_hint) -> tuple[FlightAreas | None, str | None]:
    """(areas or None, a warning or None) of a flight directory."""
    from mavreact.errors import UserError
    from mavreact.mission import geo
    from mavreact.mission.fence import fence_from_items
    from mavreact.mission.files.plan_areas import read_plan_areas
    from sitl.geodesy import DEFAULT_HOME, Home

    path = next((directory / n for n in (AREAS_NAME, "mission.plan") if (directory / n).is_file()), None)
    if path is None:
        return None, None
    try:
        fence_items, rally_items = read_plan_areas(path.read_text(encoding="utf-8-sig"), str(path))
    except (UserError, OSError) as exc:
        return None, "geofence and rally points left out: " + " ".join(line.strip() for line in str(exc).splitlines())
    home = Home(*home_hint) if home_hint is not None else Home(*DEFAULT_HOME)
    rally = [geo.item_ned(it, home) for it in rally_items]
    areas = FlightAreas(fence_from_items(fence_items, home), np.array(rally, dtype=float).reshape(-1, 3))
    return (None if areas.empty else areas), None


def draw_areas_top(ax, areas: FlightAreas | None) -> None:
    """Fence areas and rally points on a top view (x east, y north)."""
    if areas is None:
        return
    labelled = set()
    for a in areas.fence.areas:
        colour = "tab:green" if a.inclusion else "tab:red"
        label = ("fence: inclusion" if a.inclusion else "fence: exclusion")
        label = None if label in labelled else label
        labelled.add(label)
        if a.is_circle:
            t = np.linspace(0.0, 2 * math.pi, 121)
            n = a.center_ne_m[0] + a.radius_m * np.cos(t)
            e = a.center_ne_m[1] + a.radius_m * np.sin(t)
        else:
            v = np.array(a.vertices_ne_m + (a.vertices_ne_m[0],))
            n, e = v[:, 0], v[:, 1]
        ax.plot(e, n, "-", color=colour, lw=1.6, label=label)
        if not a.inclusion:
            ax.fill(e, n, facecolor="none", edgecolor=colour, hatch="//", lw=0, alpha=0.6)
    r = areas.rally_ned_m
    if len(r):
        ax.plot(r[:, 1], r[:, 0], "P", color="tab:olive", ms=10, label=f"rally points ({len(r)})")
        for i, (n, e, _) in enumerate(r):
            ax.annotate(f"R{i}", (e, n), textcoords="offset points", xytext=(6, 4), fontsize=8, color="tab:olive")

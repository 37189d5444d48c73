"""The report draws NAV_SPLINE_WAYPOINT legs as the curve the vehicle flies: the planned path
of a spline mission follows the executor's own reference (flown by an ideal vehicle) within
0.3 m, and leaves the straight legs between the points by metres."""
from __future__ import annotations

import math

import numpy as np

from mavreact.flightlog.flight import mission_path_ned
from mavreact.mission.executor import MissionExecutor
from mavreact.mission.files import read_mission_file
from sitl.geodesy import DEFAULT_HOME, Home, ned_to_geodetic

HOME = Home(*DEFAULT_HOME)
POINTS = [(0.0, 0.0, 10.0, 22), (30.0, 0.0, 10.0, 82), (30.0, 30.0, 10.0, 82), (60.0, 30.0, 10.0, 82),
          (60.0, 60.0, 10.0, 16)]


def write_mission(path):
    rows = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{HOME.lat_deg:.8f}\t{HOME.lon_deg:.8f}\t{HOME.alt_m:.3f}\t1"]
    for k, (n, e, alt, cmd) in enumerate(POINTS, start=1):
        lat, lon, _ = ned_to_geodetic(n, e, 0.0, HOME)
        rows.append(f"{k}\t0\t3\t{cmd}\t0\t0\t0\t0\t{lat:.8f}\t{lon:.8f}\t{alt:.3f}\t1")
    path.write_text("\n".join(rows) + "\n")
    return path


def flown(path):
    mission = read_mission_file(path)
    ex = MissionExecutor(mission.items, HOME)
    pos, vel, t, out = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, []
    while t < 300.0:
        ref = ex.reference(t, pos, vel)
        if ref is None:
            break
        pos, vel = tuple(ref.pos_ned_m), tuple(ref.vel_ned_m_s)
        out.append(pos)
        t += 0.02
    return np.array(out)


def distance_to_polyline(p, line):
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + ab * t[:, None] - p, axis=1)))


def test_that_spline_legs_are_drawn_as_flown():
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        path = write_mission(Path(d) / "spline.waypoints")
        waypoints, planned = mission_path_ned(path, None)
        reference = flown(path)
    assert len(waypoints) == len(POINTS)
    worst = max(distance_to_polyline(p, planned) for p in reference[::10])
    assert worst < 0.3, worst
    # between the first and the second spline point the curve bows off the straight leg north (east = 0)
    between = planned[(planned[:, 0] > 5.0) & (planned[:, 0] < 28.0) & (planned[:, 1] < 15.0)]
    assert len(between) and max(abs(between[:, 1])) > 1.0
    assert all(math.dist(w, planned[np.argmin(np.linalg.norm(planned - w, axis=1))]) < 0.05 for w in waypoints)

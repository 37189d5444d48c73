"""Fast NED -> geodetic for the hot loop: a cubic fit of ``sitl.geodesy.ned_to_geodetic``.

``ned_to_geodetic`` is exact but iterative (~9 µs); the simulator needs it at every
exchange for ``HIL_STATE_QUATERNION``. Within ``FIT_RADIUS_M`` of home a bivariate cubic in
(north, east), fitted once at start-up to exact values on a grid, agrees with it to a few
micrometres (a unit test checks it), far below the 1.1 cm of a degE7; farther away the exact
function is used. Altitude is exact by geodesy's own definition (``alt = home_alt - down``).
"""
from __future__ import annotations

import numpy as np

from .geodesy import Home, ned_to_geodetic

FIT_RADIUS_M = 5000.0
_GRID_STEP_M = 2000.0
_SCALE_M = 1000.0
_TERMS = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2), (3, 0), (2, 1), (1, 2), (0, 3))


class LocalGeodetic:
    """``to_geodetic(north_m, east_m, down_m) -> (lat_deg, lon_deg, alt_m)`` around ``home``."""

    def __init__(self, home: Home) -> None:
        self.home = home
        self.fitted = False
        rows, lat, lon = [], [], []
        for i in range(-3, 4):
            for j in range(-3, 4):
                n, e = i * _GRID_STEP_M, j * _GRID_STEP_M
                la, lo, _ = ned_to_geodetic(n, e, 0.0, home)
                rows.append([(n / _SCALE_M) ** a * (e / _SCALE_M) ** b for a, b in _TERMS])
                lat.append(la - home.lat_deg)
                lon.append(_wrap180(lo - home.lon_deg))
        a = np.array(rows)
        self._cl = tuple(float(c) for c in np.linalg.lstsq(a, np.array(lat), rcond=None)[0])
        self._co = tuple(float(c) for c in np.linalg.lstsq(a, np.array(lon), rcond=None)[0])
        self.fitted = True
        # Near the poles the cubic does not hold: check it, and fall back to the exact function.
        for n, e in ((3100.0, -4200.0), (-4900.0, 700.0), (1500.0, 1500.0), (-2500.0, -2500.0)):
            la, lo, _ = ned_to_geodetic(n, e, 0.0, home)
            fla, flo, _ = self.to_geodetic(n, e, 0.0)
            if abs(la - fla) * 111e3 > 1e-3 or abs(_wrap180(lo - flo)) * 111e3 > 1e-3:
                self.fitted = False
                break

    def to_geodetic(self, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
        if not (north_m * north_m + east_m * east_m <= FIT_RADIUS_M * FIT_RADIUS_M) or not self.fitted:
            return ned_to_geodetic(north_m, east_m, down_m, self.home)
        n, e = north_m / _SCALE_M, east_m / _SCALE_M
        nn, ne, ee = n * n, n * e, e * e
        c0, c1, c2, c3, c4, c5, c6, c7, c8, c9 = self._cl
        dlat = c0 + c1 * n + c2 * e + c3 * nn + c4 * ne + c5 * ee + c6 * nn * n + c7 * nn * e + c8 * ne * e + c9 * ee * e
        c0, c1, c2, c3, c4, c5, c6, c7, c8, c9 = self._co
        dlon = c0 + c1 * n + c2 * e + c3 * nn + c4 * ne + c5 * ee + c6 * nn * n + c7 * nn * e + c8 * ne * e + c9 * ee * e
        lat0, lon0, alt0 = self.home
        lon = lon0 + dlon
        return (lat0 + dlat, lon if -180.0 <= lon < 180.0 else _wrap180(lon), alt0 - down_m)


def _wrap180(lon_deg: float) -> float:
    """A longitude (or a difference of two) in [-180, 180)."""
    if -180.0 <= lon_deg < 180.0:
        return lon_deg
    return (lon_deg + 180.0) % 360.0 - 180.0

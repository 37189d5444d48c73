"""sitl.local_geodetic: the fast NED -> geodetic agrees with the exact sitl.geodesy."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl.geodesy import DEFAULT_HOME, Home, ned_to_geodetic
from sitl.local_geodetic import FIT_RADIUS_M, LocalGeodetic

HOMES = [Home(*DEFAULT_HOME), Home(-33.86, 151.21, 20.0), Home(64.0, -21.9, 50.0), Home(0.0, 179.999, 0.0)]
FITS = [LocalGeodetic(h) for h in HOMES]


def metres_between(a, b, lat_deg):
    dlon = (a[1] - b[1] + 180.0) % 360.0 - 180.0
    return math.hypot((a[0] - b[0]) * 111_320.0, dlon * 111_320.0 * math.cos(math.radians(lat_deg)))


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(range(len(HOMES))), st.floats(0.0, FIT_RADIUS_M), st.floats(0.0, 2 * math.pi),
       st.floats(-1000.0, 0.0))
def test_that_the_fit_is_within_a_tenth_of_a_millimetre_of_the_exact_conversion(k, r, bearing, down):
    home, fit = HOMES[k], FITS[k]
    n, e = r * math.cos(bearing), r * math.sin(bearing)
    exact = ned_to_geodetic(n, e, down, home)
    fast = fit.to_geodetic(n, e, down)
    assert metres_between(fast, exact, home.lat_deg) < 1e-4
    assert fast[2] == exact[2]


def test_that_far_away_and_near_the_pole_the_exact_conversion_is_used():
    fit = FITS[0]
    assert fit.to_geodetic(20_000.0, -7_000.0, -5.0) == ned_to_geodetic(20_000.0, -7_000.0, -5.0, HOMES[0])
    polar = LocalGeodetic(Home(89.999, 10.0, 0.0))
    assert not polar.fitted
    assert polar.to_geodetic(100.0, 50.0, 0.0) == pytest.approx(ned_to_geodetic(100.0, 50.0, 0.0, polar.home))

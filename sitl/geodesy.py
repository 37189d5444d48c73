"""Geodetic <-> local NED around a home point (WGS-84), as pure functions.

Horizontal: the exact tangent-plane north/east of the point taken at home's height (the
geometry of the ellipsoid, no spherical approximation); vertical: ``down = home_alt - alt``,
so a mission item at a constant altitude stays at a constant ``down`` (as autopilots fly it).
Round trips are exact to well under a millimetre within tens of kilometres.

Part of sitl's client API (``sitl.CLIENT_API``): the simulator's geodesy, which every
client converts positions with.
"""
from __future__ import annotations

import math
from typing import NamedTuple

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)

# PX4's default SITL home: Zurich.
DEFAULT_HOME = (47.397742, 8.545594, 488.0)


class Home(NamedTuple):
    lat_deg: float
    lon_deg: float
    alt_m: float


def geodetic_to_ecef(lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    s, c = math.sin(lat), math.cos(lat)
    n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * s * s)
    return ((n + alt_m) * c * math.cos(lon), (n + alt_m) * c * math.sin(lon), (n * (1.0 - WGS84_E2) + alt_m) * s)


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Exact iterative inverse (converges to 1e-12 rad in a few iterations near the surface)."""
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - WGS84_E2))
    alt = 0.0
    for _ in range(8):
        s = math.sin(lat)
        n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * s * s)
        alt = p / math.cos(lat) - n
        new = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + alt)))
        if abs(new - lat) < 1e-14:
            lat = new
            break
        lat = new
    s = math.sin(lat)
    n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * s * s)
    alt = p / math.cos(lat) - n
    return (math.degrees(lat), math.degrees(lon), alt)


def _basis(home: Home):
    lat, lon = math.radians(home.lat_deg), math.radians(home.lon_deg)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    north = (-sl * co, -sl * so, cl)
    east = (-so, co, 0.0)
    up = (cl * co, cl * so, sl)
    return north, east, up


def geodetic_to_ned(lat_deg: float, lon_deg: float, alt_m: float, home: Home) -> tuple[float, float, float]:
    """NED metres of a geodetic point relative to ``home``."""
    hx, hy, hz = geodetic_to_ecef(home.lat_deg, home.lon_deg, home.alt_m)
    px, py, pz = geodetic_to_ecef(lat_deg, lon_deg, home.alt_m)
    dx, dy, dz = px - hx, py - hy, pz - hz
    north, east, _ = _basis(home)
    n = north[0] * dx + north[1] * dy + north[2] * dz
    e = east[0] * dx + east[1] * dy + east[2] * dz
    return (n, e, home.alt_m - alt_m)


def ned_to_geodetic(north_m: float, east_m: float, down_m: float, home: Home) -> tuple[float, float, float]:
    """Latitude, longitude (deg) and altitude (m AMSL) of a NED point relative to ``home``."""
    hx, hy, hz = geodetic_to_ecef(home.lat_deg, home.lon_deg, home.alt_m)
    nb, eb, ub = _basis(home)
    up = 0.0
    lat = lon = 0.0
    for _ in range(6):
        x = hx + nb[0] * north_m + eb[0] * east_m + ub[0] * up
        y = hy + nb[1] * north_m + eb[1] * east_m + ub[1] * up
        z = hz + nb[2] * north_m + eb[2] * east_m + ub[2] * up
        lat, lon, h = ecef_to_geodetic(x, y, z)
        err = h - home.alt_m
        if abs(err) < 1e-9:
            break
        up -= err
    return (lat, lon, home.alt_m - down_m)


def metres_per_degree(lat_deg: float) -> tuple[float, float]:
    """Approximate metres per degree of latitude and of longitude at a latitude (WGS-84)."""
    lat = math.radians(lat_deg)
    a, e2 = 6378137.0, 6.69437999014e-3
    w = math.sqrt(1.0 - e2 * math.sin(lat) ** 2)
    m_lat = math.pi / 180.0 * a * (1.0 - e2) / w ** 3
    m_lon = math.pi / 180.0 * a * math.cos(lat) / w
    return m_lat, m_lon

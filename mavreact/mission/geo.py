"""Where a mission item points, in the vehicle's local NED frame around home.

Global items (``x``/``y`` latitude/longitude in degE7) go through ``sitl.geodesy``'s exact
WGS-84 tangent plane at home. Altitude: relative-alt frames give ``z`` in metres above home
(``down = -z``); the plain global frames give ``z`` in metres AMSL (``down = home_alt - z``);
``MAV_FRAME_LOCAL_NED`` gives ``x, y, z`` directly as north, east, down metres.

The vehicle flies in NED around its local ``origin`` (the EKF origin of PX4, where
``MAV_FRAME_LOCAL_NED`` items are measured from); home is where relative altitudes start and
where RTL returns. Every function takes ``origin`` and uses home when it is None (the usual
case: the origin is home).

Items whose latitude and longitude are both zero (a takeoff, land or loiter "here", as
QGroundControl and MAVProxy write them) have no horizontal position: ``horizontal_ned`` returns
None and the executor uses where the vehicle is.
"""
from __future__ import annotations

import math

from sitl.geodesy import Home, geodetic_to_ned, ned_to_geodetic
from sitl.units import deg_to_e7, e7_to_deg

from .items import FRAME_LOCAL_NED, GLOBAL_FRAMES, RELATIVE_ALT_FRAMES, TERRAIN_FRAMES, MissionItem


def has_horizontal(item: MissionItem) -> bool:
    """False when the item leaves its horizontal position open (lat = lon = 0 in a global frame)."""
    if item.frame in GLOBAL_FRAMES:
        return not (item.x == 0 and item.y == 0)
    return item.frame == FRAME_LOCAL_NED


def horizontal_ned(item: MissionItem, home: Home | None, origin: Home | None = None) -> tuple[float, float] | None:
    """North, east (m) of the item from the origin, or None if the item gives none.

    Raises ``ValueError`` for a global item when neither home nor origin is known.
    """
    if item.frame == FRAME_LOCAL_NED:
        return (float(item.x), float(item.y))
    if item.frame not in GLOBAL_FRAMES or not has_horizontal(item):
        return None
    ref = origin or home
    if ref is None:
        raise ValueError(f"item {item.seq}: a global position needs a home position, and there is none yet")
    n, e, _ = geodetic_to_ned(e7_to_deg(item.x), e7_to_deg(item.y), ref.alt_m, ref)
    return (n, e)


def down_m(item: MissionItem, home: Home | None, origin: Home | None = None, terrain=None) -> float | None:
    """The item's height as NED down (m) from the origin, or None for a non-position frame.

    Terrain frames give ``z`` above the ground under the item: ``terrain.height_amsl_m(lat,
    lon)``, or home's altitude (flat ground) when ``terrain`` is None or has no data there."""
    if item.frame == FRAME_LOCAL_NED:
        return float(item.z)
    if item.frame not in GLOBAL_FRAMES:
        return None
    ref = origin or home
    if ref is None or (home is None and item.frame in RELATIVE_ALT_FRAMES | TERRAIN_FRAMES):
        raise ValueError(f"item {item.seq}: its altitude needs a home position, and there is none yet")
    if item.frame in RELATIVE_ALT_FRAMES:
        assert home is not None  # refused above
        return ref.alt_m - (home.alt_m + float(item.z))
    if item.frame in TERRAIN_FRAMES:
        assert home is not None  # refused above
        return ref.alt_m - (ground_amsl_m(item, home, terrain) + float(item.z))
    return ref.alt_m - float(item.z)


def ground_amsl_m(item: MissionItem, home: Home, terrain=None) -> float:
    """The ground's altitude (m AMSL) under an item (under home when it has no position)."""
    if terrain is not None:
        lat, lon = (e7_to_deg(item.x), e7_to_deg(item.y)) if has_horizontal(item) else (home.lat_deg, home.lon_deg)
        h = terrain.height_amsl_m(lat, lon)
        if h is not None:
            return float(h)
    return home.alt_m


def home_ned(home: Home, origin: Home | None = None) -> tuple[float, float, float]:
    """Home in the origin's NED frame ((0, 0, 0) when the origin is home)."""
    if origin is None or origin == home:
        return (0.0, 0.0, 0.0)
    return geodetic_to_ned(home.lat_deg, home.lon_deg, home.alt_m, origin)


def item_ned(item: MissionItem, home: Home | None, origin: Home | None = None) -> tuple[float, float, float]:
    """North, east, down (m) from the origin of an item that has a full position."""
    h = horizontal_ned(item, home, origin)
    d = down_m(item, home, origin)
    if h is None or d is None:
        raise ValueError(f"item {item.seq} has no full position")
    return (h[0], h[1], d)


def distance_from_home_m(item: MissionItem, home: Home) -> float:
    """Horizontal distance (m) from home, 0 when the item has no horizontal position."""
    h = horizontal_ned(item, home)
    return 0.0 if h is None else math.hypot(h[0], h[1])


def ned_to_global_item_xy(north_m: float, east_m: float, home: Home) -> tuple[int, int]:
    """The degE7 latitude/longitude integers of a NED point (for writing global items)."""
    lat, lon, _ = ned_to_geodetic(north_m, east_m, 0.0, home)
    return (deg_to_e7(lat), deg_to_e7(lon))

"""The terrain model that ``GLOBAL_TERRAIN_ALT(_INT)`` mission items stand on.

Without a terrain file the ground is flat at home's altitude (``height_amsl_m`` is None
everywhere and ``mavreact.mission.geo`` uses home's). ``SrtmTerrain`` reads SRTM ``.hgt``
tiles, the common terrain format (what ArduPilot's and QGroundControl's terrain data come from):
a tile named ``N47E008.hgt`` covers latitude 47..48, longitude 8..9 with a square grid of
big-endian int16 heights in metres AMSL (1201 x 1201 for 3 arc-seconds, 3601 x 3601 for 1),
rows from north to south, -32768 where there is no data. Heights between posts are bilinear.
"""
from __future__ import annotations

import math
import os
import re
import struct
from pathlib import Path

from mavreact.errors import UserError

VOID = -32768
SIZES = {1201 * 1201 * 2: 1201, 3601 * 3601 * 2: 3601}
NAME = re.compile(r"^([NS])(\d{2})([EW])(\d{3})\.hgt$", re.IGNORECASE)


class SrtmTerrain:
    """Heights from SRTM tiles; ``paths``: ``.hgt`` files or directories holding them."""

    def __init__(self, paths) -> None:
        self.tiles: dict[tuple[int, int], tuple[int, bytes]] = {}
        for path in paths:
            p = Path(path)
            files = sorted(p.glob("*.hgt")) + sorted(p.glob("*.HGT")) if p.is_dir() else [p]
            if p.is_dir() and not files:
                raise UserError(f"--terrain {p}: no .hgt tiles in this directory")
            for f in files:
                self._load(f)

    def _load(self, f: Path) -> None:
        m = NAME.match(f.name)
        if m is None:
            raise UserError(f"--terrain {f}: an SRTM tile is named like N47E008.hgt (its south-west corner)")
        lat = int(m.group(2)) * (1 if m.group(1).upper() == "N" else -1)
        lon = int(m.group(4)) * (1 if m.group(3).upper() == "E" else -1)
        from mavreact import input_file
        data = input_file.read_bytes(f, "terrain", f"--terrain {f}")
        size = SIZES.get(len(data))
        if size is None:
            raise UserError(f"--terrain {f}: {len(data)} bytes is not an SRTM tile (1201 or 3601 squared int16)")
        self.tiles[(lat, lon)] = (size, data)

    def _post(self, size: int, data: bytes, row: int, col: int) -> float | None:
        (h,) = struct.unpack_from(">h", data, 2 * (row * size + col))
        return None if h == VOID else float(h)

    def height_amsl_m(self, lat_deg: float, lon_deg: float) -> float | None:
        """The ground's height (m AMSL) at a point, or None where no tile has data."""
        lats = [math.floor(lat_deg)] + ([int(lat_deg) - 1] if lat_deg == int(lat_deg) else [])
        lons = [math.floor(lon_deg)] + ([int(lon_deg) - 1] if lon_deg == int(lon_deg) else [])
        key = next(((a, b) for a in lats for b in lons if (a, b) in self.tiles), None)  # edges: either tile
        if key is None:
            return None
        tile = self.tiles[key]
        size, data = tile
        n = size - 1
        y = (key[0] + 1 - lat_deg) * n  # rows run north to south
        x = (lon_deg - key[1]) * n
        r0, c0 = min(int(y), n - 1), min(int(x), n - 1)
        fy, fx = y - r0, x - c0
        posts = [self._post(size, data, r0 + dr, c0 + dc) for dr in (0, 1) for dc in (0, 1)]
        if any(h is None for h in posts):
            return None
        h00, h01, h10, h11 = posts
        return (h00 * (1 - fx) + h01 * fx) * (1 - fy) + (h10 * (1 - fx) + h11 * fx) * fy


TERRAIN_HELP = ("SRTM .hgt tile (or a directory of them) that GLOBAL_TERRAIN_ALT mission items stand on "
                "and TERRAIN_REPORT reads (repeatable; default: flat ground at home's altitude)")


def add_terrain_argument(parser, help_text: str = TERRAIN_HELP) -> None:
    """``--terrain FILE|DIR`` (repeatable): one option for ``controller``, ``up`` and ``fly``."""
    parser.add_argument("--terrain", metavar="FILE", action="append", help=help_text)


def terrain_argv(args) -> list[str]:
    """``--terrain`` as absolute paths to pass on to every controller, after reading the tiles
    once here, so that a missing or bad tile is refused before any process starts."""
    values = getattr(args, "terrain", None) or []
    terrain_from_option(values)
    return [arg for v in values for arg in ("--terrain", os.path.abspath(v))]


def terrain_from_option(values) -> SrtmTerrain | None:
    """The ``--terrain`` option's model (None: flat at home's altitude)."""
    if not values:
        return None
    for v in values:
        if not os.path.exists(v):
            raise UserError(f"--terrain {v}: no such file or directory")
    return SrtmTerrain(values)

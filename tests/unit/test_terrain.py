"""SRTM .hgt tiles read as the format says: big-endian int16 posts, rows north to south, the
tile named by its south-west corner, bilinear between posts, voids and bad files refused."""
from __future__ import annotations

import numpy as np
import pytest

from mavreact.errors import UserError
from mavreact.mission.terrain import SrtmTerrain, terrain_from_option

N = 1201


def write_tile(path, heights):
    """A 3 arc-second tile of the N x N post array ``heights`` (row 0: north)."""
    path.write_bytes(np.asarray(heights).astype(">i2").tobytes())
    return path


R, C = np.mgrid[0:N, 0:N]


def test_that_posts_are_placed_north_to_south_and_interpolated(tmp_path):
    tile = write_tile(tmp_path / "N47E008.hgt", 400 + (N - 1 - R) // 10 + C // 100)
    t = SrtmTerrain([tile])
    assert t.height_amsl_m(47.0, 8.0) == pytest.approx(400.0)  # south-west corner: last row, first column
    assert t.height_amsl_m(48.0, 8.0) == pytest.approx(520.0)  # north-west: row 0
    assert t.height_amsl_m(47.0, 9.0) == pytest.approx(412.0)  # south-east: column 1200
    mid = t.height_amsl_m(47.5, 8.5)
    assert 400.0 + 59 < mid < 400.0 + 61 + 6
    assert t.height_amsl_m(46.5, 8.5) is None  # no tile there


def test_that_voids_and_bad_files_are_refused_or_unknown(tmp_path):
    tile = write_tile(tmp_path / "S01W002.hgt", np.where((R == 600) & (C == 600), -32768, 10))
    t = SrtmTerrain([tmp_path])  # a directory of tiles
    assert t.height_amsl_m(-0.5, -1.5) is None and t.height_amsl_m(-0.9, -1.9) == pytest.approx(10.0)
    assert tile.exists()
    bad = tmp_path / "N10E010.hgt"
    bad.write_bytes(b"\0" * 100)
    with pytest.raises(UserError, match="not an SRTM tile"):
        SrtmTerrain([bad])
    with pytest.raises(UserError, match="named like"):
        SrtmTerrain([write_tile(tmp_path / "terrain.hgt", np.zeros((N, N)))])
    with pytest.raises(UserError, match="no such file"):
        terrain_from_option([str(tmp_path / "missing.hgt")])
    assert terrain_from_option(None) is None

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



def test_that_up_and_fly_pass_the_terrain_to_every_controller_and_refuse_a_bad_tile_first(tmp_path, monkeypatch,
                                                                                           capsys):
    from conftest import REPO, allocate_instance

    from mavreact.cli import build_parser
    from mavreact.commands.up import plan
    from mavreact.fly.options import plan_from_args
    tile = write_tile(tmp_path / "N47E008.hgt", np.zeros((N, N)))
    parser = build_parser()  # before the chdir: the command modules are found on the package's path
    monkeypatch.chdir(tmp_path)
    up = parser.parse_args(["up", "--vehicles", "3", "--no-bus", "--terrain", "N47E008.hgt"])
    controllers = [argv for name, argv, *_ in plan(up) if name.startswith("controller")]
    assert sum(argv.count("--and") + 1 for argv in controllers) == 3
    for argv in controllers:  # every vehicle of every controller process, with the absolute path
        assert " ".join(argv).count(f"--terrain {tile}") == argv.count("--and") + 1
    fly = parser.parse_args(["fly", str(REPO / "mission_files" / "paper_case1.waypoints"), "--no-bus",
                                     "--no-dashboard", "--vehicles", "2", "--instance", str(allocate_instance(2)),
                                     "--out", str(tmp_path / "f"), "--terrain", "."])
    extra = plan_from_args(fly).controller_extra  # what every controller of the fleet gets
    assert extra[extra.index("--terrain") + 1] == str(tmp_path)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "N10E010.hgt").write_bytes(b"\0" * 100)
    for where, message in ((bad, "not an SRTM tile"), (tmp_path / "none.hgt", "no such file")):
        with pytest.raises(UserError, match=message):
            plan(parser.parse_args(["up", "--no-bus", "--terrain", str(where)]))
    for command in ("up", "fly", "controller"):
        with pytest.raises(SystemExit):
            parser.parse_args([command, "--help"])
        assert "--terrain FILE" in capsys.readouterr().out

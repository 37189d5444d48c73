"""``mavreact controller``'s options become one VehicleConfig (``commands.controller.vehicle_config``)."""
from __future__ import annotations

import argparse

import pytest

from mavreact.commands.controller import vehicle_config
from mavreact.contract import GCS_PEER_PORT, LOCALHOST, api_port, gcs_port
from mavreact.errors import UserError
from mavreact.vehicle.config import LinkConfig, VehicleConfig
from sitl.geodesy import Home


def _parse(*argv: str):
    from mavreact.commands.controller import register
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    return parser.parse_args(["controller", *argv])


def test_that_no_options_give_the_contracts_vehicle():
    config = vehicle_config(_parse("--instance", "2"))
    assert config == VehicleConfig(instance=2, links=(
        LinkConfig("gcs", ("0.0.0.0", gcs_port(2)), (LOCALHOST, GCS_PEER_PORT)),
        LinkConfig("api", ("0.0.0.0", api_port(2)), (LOCALHOST, config.links[1].peer[1]))))


def test_that_each_option_lands_in_its_field(tmp_path):
    config = vehicle_config(_parse(
        "--instance", "1", "--sim", "10.0.0.2:4600", "--gcs", "127.0.0.1:18000,127.0.0.1:14550",
        "--gcs", "127.0.0.1:18001", "--api", "none", "--home=-35.36,149.16,582", "--fly-setpoint", "1,2,-3",
        "--noise-psd", "5e-6", "--noise-seed", "4", "--noise-sample-time", "0.01", "--exit-after", "30",
        "--estimator", "ekf", "--controller", "se3", "--law-csv", str(tmp_path / "law.csv"),
        "--storage", str(tmp_path / "st"), "--terrain", str(tmp_path / "n47.hgt")))
    assert config.sim == ("10.0.0.2", 4600)
    assert config.links == (LinkConfig("gcs", ("127.0.0.1", 18000), ("127.0.0.1", 14550)),
                            LinkConfig("gcs1", ("127.0.0.1", 18001), None))
    assert config.home == Home(-35.36, 149.16, 582.0) and config.fly_setpoint == (1.0, 2.0, -3.0)
    assert (config.noise_psd, config.noise_seed, config.noise_sample_time_s) == (5e-6, 4, 0.01)
    assert (config.exit_after_s, config.estimator, config.controller.value) == (30.0, "ekf", "se3")
    assert config.law_csv == str(tmp_path / "law.csv") and config.storage_dir == str(tmp_path / "st")
    assert config.terrain == (str(tmp_path / "n47.hgt"),)


@pytest.mark.parametrize("argv, option", [(["--sim", "nohost"], "--sim"), (["--gcs", "1.2.3.4:x"], "--gcs"),
                                          (["--home", "1,2"], "--home"), (["--controller", "pid"], "--controller"),
                                          (["--exit-after", "nan"], "--exit-after"),
                                          (["--noise-psd", "1e-6", "--noise-seed", "-1"], "--noise-seed")])
def test_that_a_bad_option_is_one_line_naming_it(argv, option):
    with pytest.raises(UserError) as err:
        vehicle_config(_parse(*argv))
    assert option in str(err.value) and "\n" not in str(err.value)

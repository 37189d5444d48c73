"""mavreact.vehicle.config / build: a frozen, validated VehicleConfig and the one way a vehicle is
made from it (real sockets and files, no stand-ins)."""
from __future__ import annotations

import dataclasses
import math
import socket

import pytest

from mavreact.contract import SIM_HOST, api_port, gcs_port, sim_port
from mavreact.control.controllers import ControllerName
from mavreact.errors import UserError
from mavreact.vehicle.build import build
from mavreact.vehicle.config import ConfigError, LinkConfig, VehicleConfig, default_links
from sitl.geodesy import Home

NOWHERE = ("127.0.0.1", 9)  # a sim address never connected to in these tests


def test_that_a_config_is_frozen():
    config = VehicleConfig(sim=NOWHERE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.instance = 3  # type: ignore[misc]


def test_that_every_problem_gets_one_line_naming_its_option(tmp_path):
    a_dir = tmp_path / "a-dir"
    a_dir.mkdir()
    with pytest.raises(ConfigError) as err:
        VehicleConfig(instance=-1, home=Home(91.0, 8.0, 488.0), fly_setpoint=(0.0, math.nan, 0.0), noise_psd=-1.0,
                      noise_seed=-2, exit_after_s=math.inf, estimator="kalman", law_csv=str(a_dir),
                      timing_file=str(tmp_path / "missing" / "t.json"), signing_key=b"short")
    lines = str(err.value).splitlines()
    options = ["--instance", "--home", "--fly-setpoint", "--noise-psd", "--noise-seed", "--exit-after", "--estimator",
               "--signing-key", "--law-csv", "--timing"]
    assert len(lines) == len(options)
    for line, option in zip(lines, options):
        assert line.startswith(option), (line, option)
    assert isinstance(err.value, UserError)  # the command line prints it and exits 2


def test_that_two_links_of_one_name_are_refused():
    link = LinkConfig("gcs", ("127.0.0.1", 0))
    with pytest.raises(ConfigError, match="--gcs/--api"):
        VehicleConfig(links=(link, link))


def test_that_the_contract_gives_the_default_links_and_sim_address():
    gcs, api = default_links(3)
    assert (gcs.name, gcs.bind[1], api.name, api.bind[1]) == ("gcs", gcs_port(3), "api", api_port(3))
    assert VehicleConfig(instance=3).sim_address == (SIM_HOST, sim_port(3))


def test_that_flight_logs_go_beside_the_storage_unless_a_log_dir_is_given(tmp_path):
    assert VehicleConfig().flight_log_dir is None
    assert VehicleConfig(storage_dir=str(tmp_path)).flight_log_dir == str(tmp_path / "log")
    assert VehicleConfig(storage_dir=str(tmp_path), log_dir=str(tmp_path / "x")).flight_log_dir == str(tmp_path / "x")


def test_that_build_makes_every_collaborator_up_front(tmp_path):
    config = VehicleConfig(sim=NOWHERE, links=(LinkConfig("gcs", ("127.0.0.1", 0)),), storage_dir=str(tmp_path),
                           estimator="ekf", controller=ControllerName.parse("se3"), law_csv=str(tmp_path / "law.csv"),
                           signing_key=bytes(range(32)), exit_after_s=5.0, timing_file=str(tmp_path / "t.json"))
    v = build(config)
    try:
        assert v.config is config and v.estimator.kind == "ekf"
        assert v.params["EKF2_EN"] == 1 and v.params["RCT_CTRL"] == ControllerName.parse("se3").code
        assert v.persistence is not None and v.flight_logger is not None and v.law_log is not None
        assert v.signing is not None and v.battery is not None and v.timing == ([], [])
        assert (tmp_path / "law.csv.part").exists() and (tmp_path / "log").is_dir()
        assert [lk.name for lk in v.links] == ["gcs"] and v.links[0].fileno() is not None  # bound
    finally:
        v.close()
    assert (tmp_path / "law.csv").exists()


def test_that_a_build_that_fails_closes_what_it_opened(tmp_path):
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        config = VehicleConfig(sim=NOWHERE, links=(LinkConfig("gcs", taken.getsockname()),),
                               law_csv=str(tmp_path / "law.csv"), estimator_csv=str(tmp_path / "est.csv"),
                               estimator="ekf")
        with pytest.raises(UserError):
            build(config)  # the port is taken: after the logs were opened
    finally:
        taken.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["est.csv", "law.csv"]  # closed, no .part left


def test_that_an_estimator_log_needs_the_ekf(tmp_path):
    with pytest.raises(UserError, match="--estimator-csv: the vehicle flies on ground truth"):
        build(VehicleConfig(sim=NOWHERE, estimator_csv=str(tmp_path / "est.csv")))
    assert not list(tmp_path.iterdir())

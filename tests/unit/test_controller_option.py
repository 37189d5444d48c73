"""``--controller``: one parser for every command; passed on to the controller processes; the
vehicle parameter RCT_CTRL builds the controller the vehicle flies."""
from __future__ import annotations

import argparse

import pytest

from mavreact.cli import build_parser
from mavreact.control.controllers import ControllerName
from mavreact.controller_option import controller_argv, controller_name
from mavreact.errors import UserError
from mavreact.vehicle.services.params import ParamTable


def test_that_names_and_codes_are_accepted_and_anything_else_refused():
    assert controller_name(argparse.Namespace(controller="se3")) is ControllerName.SE3
    assert controller_name(argparse.Namespace(controller="1")) is ControllerName.REACTIVE_FF
    assert controller_name(argparse.Namespace(controller=None)) is None
    assert controller_argv(argparse.Namespace(controller="2")) == ["--controller", "se3"]
    with pytest.raises(UserError, match="reactive, reactive-ff, se3"):
        controller_name(argparse.Namespace(controller="pid"))


def test_that_up_passes_it_to_every_controller_process():
    from mavreact.commands.up import plan
    args = build_parser().parse_args(["up", "--vehicles", "2", "--controller", "reactive-ff", "--no-bus"])
    controllers = [argv for name, argv, *_ in plan(args) if name.startswith("controller")]
    assert controllers and all("--controller reactive-ff" in " ".join(argv) for argv in controllers)


def test_that_rct_ctrl_selects_the_controller_and_a_bad_code_is_refused():
    table = ParamTable()
    assert table.controller.name is ControllerName.REACTIVE
    assert table.set("RCT_CTRL", 2)[0].value == "ok"
    assert table.controller.name is ControllerName.SE3
    assert table.set("RCT_CTRL", 3)[0].value == "refused"
    assert table.set("SE3_KX", 20.0)[0].value == "ok"
    assert table.controller.se3.k_x_per_kg == 20.0
    assert table.set("RCT_FF_WMAX", 1.0)[0].value == "ok"
    assert table.controller.feedforward.rate_max_rad_s == 1.0

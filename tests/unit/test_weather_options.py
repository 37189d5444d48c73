"""``--wind``/``--turbulence``/``--gust``/``--drag``: one parser (sitl.cli) for sitl, up, fly,
compare and reproduce; passed on to every simulator process as given."""
from __future__ import annotations

import argparse

import pytest

from mavreact.cli import build_parser
from sitl.air import Gust, Weather
from sitl.cli import weather_argv, weather_from_args

WEATHER = ["--wind", "0,5,0", "--turbulence", "moderate", "--gust", "2,0,0,10,3", "--drag", "on"]


def test_that_the_options_make_the_weather_and_its_argv_gives_them_back():
    args = build_parser().parse_args(["sitl", *WEATHER])
    w = weather_from_args(args)
    assert w == Weather((0.0, 5.0, 0.0), "moderate", (Gust((2.0, 0.0, 0.0), 10.0, 3.0),), True)
    assert weather_argv(args) == WEATHER
    calm = build_parser().parse_args(["sitl"])
    assert weather_from_args(calm) == Weather() and weather_argv(calm) == []
    assert not weather_from_args(calm).drag_on


def test_that_up_passes_the_weather_to_every_simulator_process():
    from mavreact.commands.up import plan
    args = build_parser().parse_args(["up", "--vehicles", "2", "--no-bus", *WEATHER])
    sims = [argv for name, argv, *_ in plan(args) if name.startswith("sitl")]
    assert sims and all(" ".join(WEATHER) in " ".join(argv) for argv in sims)


def test_that_fly_plans_the_weather_for_its_simulators(tmp_path):
    from mavreact.fly import fleet
    from mavreact.fly.options import plan_from_args
    args = build_parser().parse_args(["fly", "--no-bus", "--instance", "71", "--out", str(tmp_path / "f"), *WEATHER])
    plan = plan_from_args(args)
    assert list(plan.weather_argv) == WEATHER
    spec = fleet.plan_vehicles([], fleet.Home(47.0, 8.0, 400.0), 1, 71, tmp_path)[0]
    argv = fleet.sitl_argv(spec, "max", python="py", weather=plan.weather_argv)
    assert argv[-len(WEATHER):] == WEATHER


@pytest.mark.parametrize("argv, option", [(["--wind", "1,2"], "--wind"), (["--turbulence", "x"], "--turbulence"),
                                          (["--gust", "0,0,0,-1,1"], "--gust"), (["--drag", "yes"], "--drag")])
def test_that_a_bad_value_names_its_option(argv, option):
    args = argparse.Namespace(wind=None, turbulence="none", gust=[], drag="auto")
    vars(args).update(vars(build_parser().parse_args(["sitl", *argv])))
    with pytest.raises(ValueError, match=option):
        weather_from_args(args)

"""``mavreact compare``: references, the controllers option, the --json schema, the figures."""
from __future__ import annotations

import json

import pytest

from mavreact.cli import main
from mavreact.commands.compare import parse_controllers
from mavreact.compare.scenarios import scenario
from mavreact.errors import UserError

KEYS = {"rms_m", "max_m", "final_m", "omega_max_rad_s", "tau_max_nm", "saturated_s", "rotor_energy_j", "duration_s"}


@pytest.mark.parametrize("spec", ["circle:10", "circle:0,5", "circle:a,b", "circle:10,-1", "nowhere.waypoints"])
def test_that_bad_references_are_refused_in_one_line(spec):
    with pytest.raises(UserError):
        scenario(spec)


def test_that_the_controllers_option_is_checked():
    assert parse_controllers("se3, reactive") == ["se3", "reactive"]
    assert parse_controllers("2") == ["se3"]
    for bad in ("", "reactive,pid", "se3,se3"):
        with pytest.raises(UserError):
            parse_controllers(bad)


def test_that_a_circle_starts_on_the_circle_and_scores_after_20_s():
    sc = scenario("circle:10,5")
    x0 = sc.case.initial_state
    ref = sc.case.reference(0.0)
    assert tuple(x0[0:3]) == ref.pos_ned_m and tuple(x0[7:10]) == ref.vel_ned_m_s
    assert sc.error_after_s == 20.0 and sc.case.duration_s == 60.0


def test_that_json_prints_exactly_the_schema_and_writes_compare_json(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", "case1", "--duration", "2", "--json", "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == {"reference", "controllers"}
    assert list(printed["controllers"]) == ["reactive", "reactive-ff", "se3"]
    for m in printed["controllers"].values():
        assert set(m) == KEYS
    assert json.loads((out / "compare.json").read_text()) == printed
    assert {p.name for p in out.glob("compare_*.png")} == {"compare_error.png", "compare_path.png",
                                                            "compare_torque.png", "compare_rate.png"}
    # on a set-point nothing is fed forward, but the tracking gains close in faster than the
    # paper's; the feed-forward law's torque stays within α, the paper's law's within 2α
    c = printed["controllers"]
    assert c["reactive-ff"]["rms_m"] < c["reactive"]["rms_m"]
    assert c["reactive-ff"]["tau_max_nm"] <= 5.0 * (1 + 1e-12)
    assert c["reactive"]["tau_max_nm"] <= 10.0  # 2α


def test_that_a_bad_option_exits_2_with_one_line(capsys, tmp_path):
    assert main(["compare", "circle:10,5", "--actuators", "rotors", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--actuators" in err[0]

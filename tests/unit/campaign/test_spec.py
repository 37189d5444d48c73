"""``mavreact campaign``'s spec: checked whole before any run (one line per problem naming the key
or the path), the runs it names in spec order; the table and the report (pure)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO

from mavreact.campaign.report import report_text, worst_runs
from mavreact.campaign.run import COLUMNS, error_row, row_from
from mavreact.campaign.spec import SpecError, load_spec
from mavreact.campaign.table import csv_text
from mavreact.errors import UserError
from mavreact.fly.options import mission_files_dir

DEMO = REPO / "mission_files" / "demo.waypoints"


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(text)
    return p


def campaign(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mavreact", "campaign", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=60, env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})


def test_that_the_runs_are_the_product_of_the_axes_in_spec_order(tmp_path):
    spec = load_spec(write(tmp_path, f'[axes]\nmissions = ["{DEMO}", "paper_case1.waypoints"]\n'
                                     'controllers = ["reactive", "se3"]\nseeds = 3\n'))
    assert len(spec.runs) == 12
    assert [r.index for r in spec.runs] == list(range(12))
    first, last = spec.runs[0], spec.runs[-1]
    assert (Path(first.mission).name, first.controller, first.seed) == ("demo.waypoints", "reactive", 0)
    assert (Path(last.mission).name, last.controller, last.seed) == ("paper_case1.waypoints", "se3", 2)
    assert (first.estimator, first.sensors) == ("ekf", "realistic")  # fly's defaults
    assert len({r.run_id for r in spec.runs}) == 12
    assert load_spec(spec.path).runs == spec.runs  # the same spec, the same ids


def test_that_a_glob_is_relative_to_the_spec_and_runs_can_be_listed(tmp_path):
    (tmp_path / "m").mkdir()
    for name in ("a", "b"):
        (tmp_path / "m" / f"{name}.waypoints").write_text(DEMO.read_text())
    spec = load_spec(write(tmp_path, '[axes]\nmissions = ["m/*.waypoints"]\n\n'
                                     '[[runs]]\nmission = "demo.waypoints"\ncontroller = "se3"\nseed = 7\n'))
    assert [(Path(r.mission).name, r.controller, r.seed) for r in spec.runs] == [
        ("a.waypoints", "reactive", 0), ("b.waypoints", "reactive", 0), ("demo.waypoints", "se3", 7)]
    # a sample name is the sample mission fly itself finds (the installed package data under CI)
    assert spec.runs[2].command().startswith(f"mavreact fly {mission_files_dir() / 'demo.waypoints'} --speed max")
    assert "--controller se3" in spec.runs[2].command() and "--seed 7" in spec.runs[2].command()


def test_that_wind_and_turbulence_are_axes_passed_to_fly(tmp_path):
    spec = load_spec(write(tmp_path, '[axes]\nmissions = ["demo.waypoints"]\nwinds = ["", "0,5,0"]\n'
                                     'turbulence = ["none", "moderate"]\nseeds = 2\n'))
    assert [(r.wind, r.turbulence, r.seed) for r in spec.runs[:4]] == [("", "none", 0), ("", "none", 1),
                                                                       ("", "moderate", 0), ("", "moderate", 1)]
    still = spec.runs[0]
    windy = next(r for r in spec.runs if r.wind and r.turbulence == "moderate")
    assert "--wind" not in still.fly_argv() and "--turbulence" not in still.fly_argv()
    assert windy.fly_argv()[-4:] == ["--wind", "0,5,0", "--turbulence", "moderate"]
    plain = load_spec(write(tmp_path, '[axes]\nmissions = ["demo.waypoints"]\nseeds = 2\n'))
    assert plain.runs[1].run_id == spec.runs[1].run_id  # a still-air run keeps its id
    with pytest.raises(SpecError) as err:
        load_spec(write(tmp_path, '[axes]\nmissions = ["demo.waypoints"]\nwinds = ["0,99,0", "east"]\n'
                                  'turbulence = ["gale"]\n'))
    text = "\n".join(err.value.problems)
    assert "axes.winds: at most 50 m/s" in text and "axes.winds:" in text.split("\n")[1]
    assert "axes.turbulence: unknown value 'gale'" in text


def test_that_every_problem_is_named_in_one_line(tmp_path):
    path = write(tmp_path, f'colour = 1\n[axes]\nmissions = ["missing.waypoints", "{DEMO}", "nothing/*.plan"]\n'
                           'controllers = ["reactive", "pid"]\nestimators = ["kalman"]\nspeed = 2\n'
                           '[[runs]]\nmission = "demo.waypoints"\ngust = 3\nwind = 3\n[flight]\ntimeout_s = 1\n')
    with pytest.raises(SpecError) as err:
        load_spec(path)
    lines = err.value.problems
    assert all(line.startswith(f"{path}: ") for line in lines)
    text = "\n".join(lines)
    for said in ("unknown key colour", "unknown key axes.speed", "unknown key runs[0].gust", "runs[0].wind: a string",
                 "axes.missions: missing.waypoints: no such mission file",
                 "axes.missions: nothing/*.plan: the glob matches no file",
                 "axes.controllers: unknown value 'pid'", "axes.estimators: unknown value 'kalman'",
                 "flight.timeout_s"):
        assert said in text, said
    assert len(lines) == 9


def test_that_a_broken_mission_file_is_refused_with_its_path(tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tnorth\t8.5\t488\t1\n")
    with pytest.raises(SpecError) as err:
        load_spec(write(tmp_path, '[axes]\nmissions = ["bad.waypoints"]\n'))
    assert str(bad) in str(err.value)


def test_that_a_spec_that_is_not_toml_is_one_line(tmp_path):
    with pytest.raises(UserError, match="not valid TOML"):
        load_spec(write(tmp_path, "[axes\n"))
    with pytest.raises(UserError, match="cannot read the spec"):
        load_spec(tmp_path / "none.toml")


@pytest.mark.parametrize("body, said", [
    ('[axes]\nmissions = ["demo.waypoints"]\nfailures = ["gps"]\n', "unknown key axes.failures"),
    ('[axes]\nmissions = ["demo.waypoints"]\nfaults = ["gps"]\n', "axes.faults[0]: --fault 'gps': expected AT_S:UNIT"),
    ('[axes]\nmissions = ["demo.waypoints"]\nparams = [{RCT_KP = 400}]\n',
     "axes.params[0].RCT_KP: RCT_KP=400 outside [0.01, 50]"),
    ('[axes]\nmissions = ["gone/missing.waypoints"]\n', "gone/missing.waypoints: no such mission file"),
    ('[axes]\nmissions = ["demo.waypoints"]\ncontrollers = ["lqr"]\n', "axes.controllers: unknown value 'lqr'"),
])
def test_that_the_command_refuses_a_bad_spec_before_any_run(tmp_path, body, said):
    write(tmp_path, body)
    out = tmp_path / "out"
    r = campaign("spec.toml", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert said in r.stderr and "spec.toml" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists()  # nothing started, nothing written


def test_that_gusts_faults_and_params_are_axes_flown_as_fly_options(tmp_path):
    spec = load_spec(write(tmp_path, f'[axes]\nmissions = ["{DEMO}"]\n'
                                     'gusts = ["", ["0,8,0,5,2", "1,0,0,9,1"]]\n'
                                     'faults = ["", "4:gps:off", ["3:motor:1:thrust:70", "8:motor:1:ok"]]\n'
                                     'params = [{}, {rct_kp = 2, RCT_THR_LAW = 1}]\nseeds = 2\n'))
    assert len(spec.runs) == 2 * 3 * 2 * 2  # seeds fastest, then params, faults, gusts
    plain, last = spec.runs[0], spec.runs[-1]
    assert (plain.gusts, plain.faults, plain.parameters) == ((), (), ())
    assert (last.gusts, last.faults, last.seed) == (("0,8,0,5,2", "1,0,0,9,1"), ("3:motor:1:thrust:70", "8:motor:1:ok"), 1)
    assert last.parameters == (("RCT_KP", 2.0), ("RCT_THR_LAW", 1))  # by name, coerced as the vehicle stores them
    argv = last.fly_argv()
    assert argv[argv.index("--seed"):] == [
        "--seed", "1", "--gust", "0,8,0,5,2", "--gust", "1,0,0,9,1", "--fault", "3:motor:1:thrust:70",
        "--fault", "8:motor:1:ok", "--param", "RCT_KP=2.0", "--param", "RCT_THR_LAW=1"]
    assert spec.runs[2].params_text == "RCT_KP=2.0 RCT_THR_LAW=1" and spec.runs[4].faults_text == "4:gps:off"
    # a run without them keeps the id it had before these axes existed (a campaign directory resumes)
    old = load_spec(write(tmp_path, f'[axes]\nmissions = ["{DEMO}"]\nseeds = 2\n'))
    assert [r.run_id for r in old.runs] == [r.run_id for r in spec.runs[:2]]
    assert len({r.run_id for r in spec.runs}) == len(spec.runs)
    row = error_row(last, "no", 2)
    assert (row["gusts"], row["faults"], row["params"]) == (
        "0,8,0,5,2 1,0,0,9,1", "3:motor:1:thrust:70 8:motor:1:ok", "RCT_KP=2.0 RCT_THR_LAW=1")


def test_that_every_bad_gust_fault_and_param_is_one_line(tmp_path):
    with pytest.raises(SpecError) as err:
        load_spec(write(tmp_path, f'[axes]\nmissions = ["{DEMO}"]\n'
                                  'gusts = ["0,8,0", 5]\n'
                                  'faults = ["x:gps:off", "4:gpz:off", ["3:motor:9:off"], "-1:gps:off"]\n'
                                  'params = [{RCT_NOPE = 2.0}, {RCT_KP = 400}, {RCT_THR_LAW = 0.5}, '
                                  '{RCT_KP = "a"}, "x"]\n'
                                  f'[[runs]]\nmission = "{DEMO}"\nfaults = "1:gps:boom"\n'
                                  'params = {MIX_ARM = 99}\ngusts = "0,0,0,-1,1"\n'))
    lines = err.value.problems
    expected = ["axes.gusts[0]: expected 5 comma-separated", "axes.gusts[1]: a string, a list of strings",
                "axes.faults[0]: --fault 'x:gps:off': expected AT_S:UNIT:TYPE",
                "axes.faults[1]: --fault '4:gpz:off': unknown unit 'gpz'",
                "axes.faults[2]: --fault '3:motor:9:off'", "axes.faults[3]: --fault '-1:gps:off'",
                "axes.params[0].RCT_NOPE: unknown parameter RCT_NOPE",
                "axes.params[1].RCT_KP: RCT_KP=400 outside [0.01, 50]",
                "axes.params[2].RCT_THR_LAW: RCT_THR_LAW must be an integer",
                "axes.params[3].RCT_KP: a number, got 'a'", "axes.params[4]: a table of NAME = VALUE",
                "runs[0].gusts:", "runs[0].faults: --fault '1:gps:boom'", "runs[0].params.MIX_ARM: MIX_ARM=99 outside"]
    assert len(lines) == len(expected), "\n".join(lines)
    for want in expected:
        assert sum(want in ln for ln in lines) == 1, (want, lines)
    assert all("\n" not in ln for ln in lines)


def summary(rms: float) -> dict:
    return {"duration_s": 90.0, "rms_error_m": rms, "max_error_m": 2 * rms, "max_rate_rad_s": 0.4,
            "max_torque_nm": 0.1, "time_saturated_s": 0.0, "rotor_energy_j": 30000.0 + 10000 * rms, "landing": {"touchdown_speed_m_s": 0.7,
                                                                        "distance_from_target_m": 0.01}}


def test_that_a_row_holds_the_flight_summary_and_the_report_names_the_worst(tmp_path):
    spec = load_spec(write(tmp_path, '[axes]\nmissions = ["demo.waypoints"]\ncontrollers = ["reactive", "se3"]\n'
                                     'seeds = 2\n'))
    log_ok = "mission started\nmission complete: vehicle 1: item 8 of 8 reached and held\n" \
             "vehicle 1: 8/8 items reached, 85.4 s sim in 2.3 s wall (37.8x real time)\n"
    log_bad = "mission started\nvehicle 1: 3/8 items reached, 20.0 s sim\n" \
              "mavreact fly: flight failed: vehicle 1: crashed\n"
    rows = [row_from(spec.runs[0], summary(0.4), log_ok, 0, 5.0), row_from(spec.runs[1], summary(0.9), log_ok, 0, 5.0),
            row_from(spec.runs[2], summary(0.1), log_bad, 1, 5.0), error_row(spec.runs[3], "RunError: no sim", 2)]
    assert set(rows[0]) == set(COLUMNS) == set(rows[3])
    assert (rows[0]["items_reached"], rows[0]["items_total"], rows[0]["sim_time_s"]) == (8, 8, 85.4)
    assert rows[2]["status"] == "failed" and rows[2]["reason"] == "crashed"  # the sysid of the run's instance left out
    crash = row_from(spec.runs[2], summary(0.1), log_bad.replace("flight failed", "crashed"), 3, 5.0)
    assert (crash["status"], crash["completed"]) == ("crashed", False)  # fly's exit 3: a result, not an error
    worst = worst_runs(rows, 3)
    assert [r["index"] for r in worst] == [3, 2, 1]  # not flown, failed, then the largest RMS
    text = report_text("t", rows)
    assert "4 runs: 2 complete (50%), 1 failed in flight (0 crashed), 1 could not be flown." in text
    assert "| reactive | 2 | 2 | 100% |" in text and "| se3 | 2 | 0 | 0% |" in text  # seeds vary fastest
    assert f"`{spec.runs[3].command()}`" in text
    assert csv_text(rows).splitlines()[0].split(",") == list(COLUMNS)
    # fly's energy goes into the row, and the report gives its median, 90th percentile and worst (kJ)
    assert rows[0]["rotor_energy_j"] == 34000.0
    assert "| reactive | 2 | 2 | 100% | 0.650 | 0.850 | 0.900 | 1.800 | 0.400 | 0.100 | 0.00 | 36.50 | 38.50 | 39.00 |" in text

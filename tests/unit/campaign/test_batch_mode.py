"""``campaign --mode batch``: the spec refuses what batch mode cannot represent (one line naming the
axis); the vectorised mission sequencer gives the vehicle's mission executor's reference, run for
run; a batch campaign's rows are the in-process compare loop's figures for the same mission."""
from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO

from mavreact.campaign.batch import SHARED
from mavreact.campaign.run import COLUMNS
from mavreact.campaign.sequencer import Sequencer, plan_mission
from mavreact.campaign.spec import SpecError, load_spec

DEMO = REPO / "mission_files" / "demo.waypoints"
CASE1 = REPO / "mission_files" / "paper_case1.waypoints"


def write(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def problems(path: Path, mode: str | None = None) -> list[str]:
    with pytest.raises(SpecError) as exc:
        load_spec(path, mode)
    return [p.split(": ", 1)[1] for p in exc.value.problems]


def test_batch_mode_refuses_each_axis_it_cannot_represent_in_one_line(tmp_path):
    spec = write(tmp_path, f'[campaign]\nmode = "batch"\n[axes]\nmissions = ["{DEMO}"]\nestimators = ["ekf"]\n'
                           'sensors = ["realistic"]\nseeds = 3\nwinds = ["0,5,0"]\nturbulence = ["light"]\n'
                           'gusts = ["0,8,0,5,2"]\nfaults = ["4:gps:off"]\nparams = [{RCT_KP = 3.0, RCT_MASS = 4.0}]\n')
    lines = problems(spec)
    assert len(lines) == 8, lines
    for axis in ("estimators", "sensors", "seeds", "winds", "turbulence", "gusts", "faults", "params"):
        assert sum(line.startswith(f"axes.{axis}: ") for line in lines) == 1, (axis, lines)
    assert any("RCT_MASS" in line and "RCT_KP" not in line.split("(")[0] for line in lines)


def test_the_same_spec_flies_in_lockstep_and_the_cli_mode_overrides_the_specs(tmp_path):
    text = f'[axes]\nmissions = ["{DEMO}"]\nseeds = 3\n'
    spec = load_spec(write(tmp_path, text))
    assert spec.mode == "lockstep" and len(spec.runs) == 3 and spec.runs[0].estimator == "ekf"
    assert any(line.startswith("axes.seeds: batch mode has no noise") for line in problems(
        write(tmp_path, text), "batch"))
    batch = load_spec(write(tmp_path, f'[axes]\nmissions = ["{DEMO}"]\n'), "batch")
    # batch flies the true state: its defaults are truth and ideal, and its runs' ids are not lockstep's
    assert (batch.runs[0].estimator, batch.runs[0].sensors, batch.mode) == ("truth", "ideal", "batch")
    assert batch.runs[0].run_id != load_spec(write(tmp_path, f'[axes]\nmissions = ["{DEMO}"]\nestimators = '
                                                             '["truth"]\nsensors = ["ideal"]\n')).runs[0].run_id
    assert problems(write(tmp_path, f'[campaign]\nmode = "fast"\n[axes]\nmissions = ["{DEMO}"]\n')) == [
        "campaign.mode: unknown value 'fast'; choose one of lockstep, batch"]


def test_a_mission_item_batch_mode_cannot_fly_is_named(tmp_path):
    text = DEMO.read_text().replace("\t16\t1\t1\t0\t0\t47.3979219\t8.545594", "\t82\t0\t0\t0\t0\t47.3979219\t8.545594")
    mission = write(tmp_path, text, "spline.waypoints")
    lines = problems(write(tmp_path, f'[axes]\nmissions = ["{mission}"]\n'), "batch")
    assert len(lines) == 1 and lines[0].startswith(f"axes.missions: {mission}: item 1 (MAV_CMD 82): flown as a "
                                                   "SplineLeg"), lines
    runs = write(tmp_path, f'[campaign]\nmode = "batch"\n[[runs]]\nmission = "{DEMO}"\nestimator = "ekf"\n')
    assert problems(runs) == ["runs[0].estimator: batch mode cannot represent 'ekf' (it flies the true state, no "
                              "estimator); give estimators = ['truth']"]


def lagging_vehicle(ref_p, pos, dt_s, lag_s=0.6):
    """A vehicle that follows the reference a first-order lag behind and cannot sink into the ground."""
    new = pos + (ref_p - pos) * (dt_s / lag_s)
    vel = (new - pos) / dt_s
    ground = new[..., 2] >= 0.0
    new[..., 2] = np.where(ground, 0.0, new[..., 2])
    vel[..., 2] = np.where(ground, 0.0, vel[..., 2])
    return new, vel


def test_the_vectorised_sequencer_gives_the_mission_executors_reference_run_for_run():
    """Two missions flown at once by the sequencer, each also by the vehicle's own executor, on the
    same lagging vehicle: the same reference at every control step, the same stage ends (a Goto
    waits for the acceptance radius, the landing for touchdown), the same end, every item reached."""
    from mavreact.mission.executor import MissionExecutor
    from mavreact.mission.files import read_mission_file
    from mavreact.mission.limits import Limits
    from sitl.geodesy import DEFAULT_HOME, Home

    missions = [DEMO, CASE1]
    plans = [plan_mission(m) for m in missions]
    seq = Sequencer(plans)
    execs = [MissionExecutor(read_mission_file(m).items, Home(*DEFAULT_HOME), Limits(),
                             command_handler=lambda item: None) for m in missions]
    dt = 1.0 / 250.0
    pos, vel = np.zeros((2, 3)), np.zeros((2, 3))
    pos_e, vel_e = pos.copy(), vel.copy()
    ended = [None, None]
    worst = 0.0
    for k in range(int(200 / dt)):
        t = k * dt
        p, v, a, _j, _s = seq.reference(t, pos, vel)
        for i, ex in enumerate(execs):
            if ended[i] is not None:
                continue
            ref = ex.reference(t, tuple(pos_e[i]), tuple(vel_e[i]))
            if ref is None:
                ended[i] = t
                continue
            worst = max(worst, float(np.max(np.abs(np.array([ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2])
                                                     - np.array([p[i], v[i], a[i]])))))
        if all(e is not None for e in ended):
            break
        pos, vel = lagging_vehicle(p, pos, dt)
        pos_e, vel_e = pos.copy(), vel.copy()
    assert all(e is not None for e in ended), "the executor did not finish the missions"
    assert worst < 1e-9, f"the sequencer's reference is {worst} off the executor's"
    assert list(seq.finished_s) == pytest.approx(ended, abs=1e-9)
    assert list(seq.items_reached) == [8, 2] == [p.items_total for p in plans]


def test_the_plan_is_the_missions_waypoints_in_order():
    plan = plan_mission(DEMO)
    gotos = [s.end for s in plan.stages if s.kind == 0]
    # takeoff to 10 m, the three waypoints (20 m north, then east, the third 15 m up), the loiter
    # circle's entry, home; then the circle, the holds of 1 s and the landing
    assert [tuple(round(c, 2) + 0.0 for c in g) for g in gotos][:4] == [
        (0.0, 0.0, -10.0), (20.0, 0.0, -10.0), (20.0, 20.0, -15.0), (0.0, 20.0, -10.0)]
    assert [s.kind for s in plan.stages] == [0, 0, 1, 0, 1, 0, 1, 0, 3, 0, 2]
    assert plan.items_total == 8


def compare_figures(mission: Path, controller: str) -> dict:
    """The in-process compare loop (``compare.run.fly_mission``: the executor, the scalar
    simulator at 1000 Hz, the law at 250 Hz) on the same mission: an independent flight."""
    from mavreact.compare.run import fly_mission, metrics
    from mavreact.compare.scenarios import Scenario
    trace = fly_mission(Scenario(str(mission), "mission", 0.0, mission_path=mission), controller, "motors")
    return metrics(trace)


def test_a_batch_campaign_flies_as_the_compare_loop_and_fills_only_the_shared_columns(tmp_path):
    spec = write(tmp_path, f'name = "b"\n[axes]\nmissions = ["{CASE1}"]\ncontrollers = ["reactive", "se3"]\n')
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec), "--mode", "batch", "--out",
                           str(out), "--workers", "1"], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                          env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr + done.stdout
    with open(out / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["controller"] for r in rows] == ["reactive", "se3"]
    for row in rows:
        assert row["status"] == "complete" and row["items_reached"] == row["items_total"] == "2"
        for k in COLUMNS:  # the metrics batch mode does not share are left empty
            if k not in SHARED and k not in ("run_id", "index", "mission", "controller", "estimator", "sensors",
                                              "wind", "turbulence", "gusts", "faults", "params", "seed", "attempts",
                                              "host", "command"):
                assert row[k] == "", (k, row[k])
        ref = compare_figures(CASE1, row["controller"])
        # the same plant, law and mission; the batch scores every 250 Hz control step, compare its
        # 100 Hz log, and the batch integrates at 250 Hz where compare does at 1000 Hz (1e-8 m).
        # The batch holds the heading the vehicle armed with (RCT_YAW_HOLD 1, as the vehicle does),
        # compare's executor gives none: SE(3), which flies within millimetres of the reference,
        # differs by millimetres there (RMS 0.7 against 1.6 mm, max 3.3 against 5.6); the reactive law by 0.1%
        assert float(row["rms_error_m"]) == pytest.approx(ref["rms_m"], rel=0.02, abs=3e-3)
        assert float(row["max_error_m"]) == pytest.approx(ref["max_m"], rel=0.02, abs=3e-3)
        assert float(row["rotor_energy_j"]) == pytest.approx(ref["rotor_energy_j"], rel=0.01)
        assert float(row["sim_time_s"]) == pytest.approx(ref["duration_s"], abs=0.05)
        assert float(row["max_torque_nm"]) == pytest.approx(ref["tau_max_nm"], rel=0.02)
    report = (out / "report.md").read_text()
    assert "Batch mode" in report and "`rotor_energy_j`" in report and "`est_pos_err_m_rms`" not in report
    assert math.isfinite(float(rows[0]["distance_flown_m"]))
    assert rows[0]["landing_error_m"] == ""  # case 1 ends hovering at its waypoint: no landing

"""Smoke tests of the model and batch benchmarks at tiny sizes: keys and positive figures
(the benchmarks themselves are not timed in tests)."""
from __future__ import annotations

import argparse
import json

from mavreact.bench import batch, model
from mavreact.cli import main


def test_that_bench_model_reports_steps_per_second_for_both_actuator_models_and_each_controller():
    r = model.run(argparse.Namespace(steps=50, repeats=2, json=True))
    assert set(r["steps_per_s_by_actuators"]) == {"ideal", "motors"}
    assert all(v > 0 for v in r["steps_per_s_by_actuators"].values())
    assert set(r["steps_per_s_by_controller"]) == {"reactive", "reactive-ff", "se3"}
    for name, by_act in r["steps_per_s_by_controller_and_actuators"].items():
        assert r["steps_per_s_by_controller"][name] == min(by_act.values())
    assert r["steps_per_s"] == min(r["steps_per_s_by_controller"].values())
    assert len(r["runs"]["motors"]) == 2
    assert r["meets_target"] == (r["steps_per_s"] >= 20_000)
    cpu = r["cpu_steps_per_s_by_controller_and_actuators"]
    assert set(cpu) == {"reactive", "reactive-ff", "se3"} and all(v > 0 for d in cpu.values() for v in d.values())


def test_that_bench_batch_reports_vehicle_steps_per_second():
    r = batch.run(argparse.Namespace(vehicles=40, steps=3, repeats=1, workers=2, json=True))
    for key in ("vehicle_steps_per_s_by_actuators", "one_process_vehicle_steps_per_s_by_actuators"):
        assert set(r[key]) == {"ideal", "motors"} and all(v > 0 for v in r[key].values())
    assert r["vehicle_steps_per_s"] == min(r["vehicle_steps_per_s_by_actuators"].values())
    assert r["vehicles"] == 40 and r["workers"] == 2


def test_that_the_cli_prints_one_json_object(capsys):
    assert main(["bench", "model", "--json", "--steps", "20", "--repeats", "1"]) == 0
    out = capsys.readouterr().out.strip()
    assert len(out.splitlines()) == 1 and json.loads(out)["steps_per_s"] > 0


def test_that_bad_bench_sizes_are_one_line_errors(capsys):
    assert main(["bench", "batch", "--vehicles", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--vehicles" in err


def test_that_bench_estimator_splits_the_exchange_into_critical_and_deferred_cpu(capsys):
    assert main(["bench", "estimator", "--json", "--sim-seconds", "1.5", "--repeats", "1"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["exchanges"] == 375 and r["clock"] == "thread_time"
    assert set(r["simulator_us"]) == {"ideal", "realistic"}
    assert r["simulator_us"]["ideal"]["step"] > 0 and r["simulator_us"]["ideal"]["prepare"] == 0.0
    ekf, truth = r["controller_us"]["ekf"], r["controller_us"]["truth"]
    assert abs(ekf["critical"] - (ekf["on_imu"] + ekf["on_gps"] + ekf["update"])) < 0.02
    assert ekf["deferred"] > 0 and truth["deferred"] < 1.0  # the EKF's covariance work waits; truth has none
    assert truth["on_imu"] < 1.0 and truth["update"] > 0
    assert r["ekf_extra_critical_us"] == round(ekf["critical"] - truth["critical"], 2)


def test_that_bad_estimator_bench_arguments_are_one_line_errors(capsys):
    assert main(["bench", "estimator", "--repeats", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--repeats" in err

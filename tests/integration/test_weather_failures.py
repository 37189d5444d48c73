"""Weather and failures with real processes: a controller holding a set-point in a steady wind
(the reactive law's steady offset, the wind in the truth CSV), and a motor switched off over the
sim link ending in a crash the simulator reports."""
from __future__ import annotations

import csv
import os
import signal

import pytest
from pymavlink.dialects.v20 import common as mavlink
from test_sitl_process import HOVER_U, Controller, start_sitl, wait_for_line
from vehicle_helpers import start_pair

pytestmark = pytest.mark.integration


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_that_a_held_set_point_in_a_steady_wind_drifts_downwind_and_the_truth_logs_the_wind(processes, instance,
                                                                                            tmp_path):
    truth = tmp_path / "truth.csv"
    sim, ctl = start_pair(processes, instance, sitl_args=("--wind", "0,6,0", "--truth-csv", str(truth)),
                          controller_args=("--fly-setpoint", "0,0,-5", "--exit-after", "30"))
    assert ctl.wait(timeout=180) == 0, processes.log(ctl)[-2000:]
    os.killpg(sim.pid, signal.SIGTERM)
    assert sim.wait(timeout=20) == 0
    rows = _rows(truth)
    assert all((r["wind_n"], r["wind_e"], r["wind_d"], r["crash"]) == ("0.0", "6.0", "0.0", "0") for r in rows)
    last = [r for r in rows if float(r["t"]) >= 25.0]
    east = [float(r["py"]) for r in last]
    # the law has no integral action: the drag of a 6 m/s wind holds it off the set-point, downwind
    assert min(east) > 0.5, east[-1]
    assert max(abs(float(r["px"])) for r in last) < 0.3
    assert max(east) - min(east) < 0.2  # a steady offset, not a drift


def test_that_a_motor_switched_off_over_the_sim_link_crashes_the_vehicle_and_the_simulator_says_so(processes,
                                                                                                  instance, tmp_path):
    truth = tmp_path / "truth.csv"
    sim = start_sitl(processes, instance, "--speed", "max", "--initial-position", "0,0,-10", "--truth-csv", str(truth))
    c = Controller(instance)
    c.fly(100, [HOVER_U] * 4)
    c.sock.sendall(c.tx.command_long_encode(1, 51, mavlink.MAV_CMD_INJECT_FAILURE, 0, 101, 1, 3, 0, 0, 0, 0)
                   .pack(c.tx))
    seen = {}
    s = c.last
    for _ in range(250 * 10):
        c.answer(s["HIL_STATE_QUATERNION"].time_usec, [HOVER_U] * 4)
        s = c.state()
        for kind in ("COMMAND_ACK", "STATUSTEXT"):
            if kind in s:
                seen.setdefault(kind, []).append(s[kind])
        if any(m.text.startswith("crash") for m in seen.get("STATUSTEXT", [])):
            break
    assert [(m.command, m.result) for m in seen["COMMAND_ACK"]] == [(420, mavlink.MAV_RESULT_ACCEPTED)]
    texts = [(m.severity, m.text) for m in seen["STATUSTEXT"]]
    assert texts[0] == (mavlink.MAV_SEVERITY_WARNING, "failure: motor 3 off")
    assert texts[-1][0] == mavlink.MAV_SEVERITY_CRITICAL and texts[-1][1].startswith("crash: hit ground")
    c.fly(30, [HOVER_U] * 4)  # past the next 100 Hz row
    log = wait_for_line(processes, sim, "sitl: crash: hit ground")
    assert "sitl: failure: motor 3 off at t=0.400s" in log
    os.killpg(sim.pid, signal.SIGTERM)
    assert sim.wait(timeout=20) == 0
    c.close()
    rows = _rows(truth)
    crashed = [r for r in rows if r["crash"] == "1"]
    assert crashed and float(crashed[0]["pz"]) == 0.0 and rows[-1]["crash"] == "1"
    assert all(r["crash"] == "0" for r in rows[:-len(crashed)])


def test_that_a_ground_station_changes_the_wind_in_flight_with_the_sim_wind_parameters(processes, instance, tmp_path):
    from vehicle_helpers import Client

    truth = tmp_path / "truth.csv"
    sim, ctl = start_pair(processes, instance, sitl_args=("--truth-csv", str(truth), "--speed", "4"),
                          controller_args=("--fly-setpoint", "0,0,-5", "--exit-after", "60"))
    c = Client(instance)
    c.connect()
    assert c.set_param("SIM_WIND_DIR", 270).param_value == 270  # from the west...
    assert c.set_param("SIM_WIND_SPD", 6).param_value == 6  # ... at 6 m/s
    said = c.wait_type("STATUSTEXT", 10, lambda m: m.text.startswith("sim: wind 6.0 m/s from 270 deg"))
    assert said.text == "sim: wind 6.0 m/s from 270 deg, turb none"  # the simulator's, passed on
    assert c.set_param("SIM_WIND_TURB", 2).param_value == 2
    c.wait_type("STATUSTEXT", 10, lambda m: m.text == "sim: wind 6.0 m/s from 270 deg, turb moderate")
    c.close()
    assert ctl.wait(timeout=120) == 0, processes.log(ctl)[-2000:]
    os.killpg(sim.pid, signal.SIGTERM)
    assert sim.wait(timeout=20) == 0
    assert "sitl: SIM_WIND_SPD = 6: wind 6.0 m/s from 270 deg" in processes.log(sim)
    rows = _rows(truth)
    assert (rows[0]["wind_n"], rows[0]["wind_e"]) == ("0.0", "0.0")  # still air until the ground said
    last = [r for r in rows if float(r["t"]) >= 50.0]
    east = [float(r["wind_e"]) for r in last]
    assert 3.0 < sum(east) / len(east) < 9.0 and len(set(east)) > 1  # 6 m/s on average, turbulent
    assert sum(float(r["py"]) for r in last) / len(last) > 1.0  # blown downwind, to the east


def test_that_the_integral_term_parameter_flies_the_wind_offset_out(processes, instance, tmp_path):
    truth, params = tmp_path / "truth.csv", tmp_path / "params.txt"
    params.write_text("RCT_KI 1\n")
    sim, ctl = start_pair(processes, instance, sitl_args=("--wind", "0,6,0", "--truth-csv", str(truth)),
                          controller_args=("--fly-setpoint", "0,0,-5", "--exit-after", "70", "--params", str(params)))
    assert ctl.wait(timeout=180) == 0, processes.log(ctl)[-2000:]
    os.killpg(sim.pid, signal.SIGTERM)
    assert sim.wait(timeout=20) == 0
    rows = _rows(truth)
    last = [r for r in rows if float(r["t"]) >= 65.0]
    # without the term the same flight holds 3.75 m downwind (the test above); with it
    assert max(abs(float(r["py"])) for r in last) < 0.1
    assert max(abs(float(r["pz"]) + 5.0) for r in last) < 0.1
    peak = max((float(r["tau_x"]) ** 2 + float(r["tau_y"]) ** 2 + float(r["tau_z"]) ** 2) ** 0.5 for r in rows)
    assert peak <= 10.0  # the rotors' torque stays within the law's bound 2 alpha

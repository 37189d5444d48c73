"""Determinism and fidelity of the two-process lockstep flight (sitl + controller at --speed max,
the paper's case 1 set-point flown with ``controller --fly-setpoint 5,5,-10``).

- Two runs of the same flight write byte-identical truth CSVs (they run at the same time, so
  they also see different scheduling).
- The flight agrees with the in-process ``run_case('case1', actuators='motors')`` at the same
  rates to within 1 mm at every 10 ms row, when the in-process law sees the state exactly as
  the controller does: through HIL_STATE_QUATERNION (``sitl.wire`` encoder, pymavlink decode,
  the vehicle's ``state_from_hil``), and with float32 motor commands (HIL_ACTUATOR_CONTROLS).
  Measured: 0.0 mm (bit-identical); 0.066 mm without the float32 commands; 10 mm with neither.
- With ``sitl --odometry`` (float32 local position and velocity) the flight agrees with the
  in-process run that sees the true state unrounded, to within 1 mm (measured 0.00005 mm).
"""
from __future__ import annotations

import csv
import signal

import pytest
from conftest import allocate_instance
from pymavlink.dialects.v20 import common as mavlink

from mavreact.estimation.state import LocalFrame, state_from_hil
from mavreact.reproduce.run import float32_controls, run_case
from sitl.geodesy import DEFAULT_HOME, Home
from sitl.local_geodetic import LocalGeodetic
from sitl.wire import Encoder

SIM_S = 20.0
TOLERANCE_M = 1e-3
pytestmark = [pytest.mark.integration, pytest.mark.slow]


def wire_observe(home: Home = Home(*DEFAULT_HOME)):
    """What the controller sees of the true state ``x``: the HIL_STATE_QUATERNION bytes the
    simulator would send, parsed and decoded as the vehicle decodes them."""
    geo, frame, enc, parser = LocalGeodetic(home), LocalFrame(home), Encoder(1, 200), mavlink.MAVLink(None)

    def observe(x):
        lat, lon, alt = geo.to_geodetic(x[0], x[1], x[2])
        (msg,) = parser.parse_buffer(enc.hil_state_quaternion(0, x[3:7], x[10:13], lat, lon, alt, x[7:10],
                                                               (0.0, 0.0, 0.0)))
        s = state_from_hil(msg, frame)
        return (*s.pos_ned_m, *s.q, *s.vel_ned_m_s, *s.omega_b_rad_s)
    return observe


def fly(processes, tmp_path, name: str, *sitl_args):
    """Start one lockstep case 1 flight; returns a function that waits for it and gives the CSV."""
    i = allocate_instance()
    truth = tmp_path / f"{name}.csv"
    sim = processes.mavreact("sitl", "--instance", str(i), "--speed", "max", "--truth-csv", str(truth), *sitl_args)
    ctl = processes.mavreact("controller", "--instance", str(i), "--gcs", f"127.0.0.1:{18570 + i}", "--api", "none",
                             "--fly-setpoint", "5,5,-10", "--exit-after", f"{SIM_S:g}")

    def finish() -> bytes:
        assert ctl.wait(timeout=60) == 0, processes.log(ctl)
        sim.send_signal(signal.SIGTERM)
        assert sim.wait(timeout=10) == 0, processes.log(sim)
        return truth.read_bytes()
    return finish


def rows(data: bytes) -> dict:
    reader = csv.DictReader(data.decode("ascii").splitlines())
    return {round(float(r["t"]) * 100): (float(r["px"]), float(r["py"]), float(r["pz"])) for r in reader}


def worst_distance_m(flight: dict, result) -> tuple[float, int]:
    worst, n = 0.0, 0
    for t, x in zip(result.t_s, result.state):
        p = flight.get(round(t * 100))
        if p is None:
            continue
        n += 1
        worst = max(worst, sum((a - b) ** 2 for a, b in zip(p, x[0:3])) ** 0.5)
    return worst, n


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    from conftest import Processes
    tmp = tmp_path_factory.mktemp("fidelity")
    procs = Processes(tmp)
    try:
        pending = {"a": fly(procs, tmp, "a"), "b": fly(procs, tmp, "b"), "odometry": fly(procs, tmp, "odo", "--odometry")}
        yield {k: f() for k, f in pending.items()}
    finally:
        procs.stop_all()


def test_that_two_lockstep_runs_write_identical_truth(flights):
    a, b = flights["a"], flights["b"]
    assert len(rows(a)) >= SIM_S * 100
    assert a == b


def test_that_the_lockstep_flight_matches_the_in_process_motors_run_within_1_mm(flights):
    result = run_case("case1", actuators="motors", control_rate_hz=250, duration_s=SIM_S, observe=wire_observe(),
                      actuate=float32_controls)
    worst, n = worst_distance_m(rows(flights["a"]), result)
    assert n >= SIM_S * 100
    assert worst < TOLERANCE_M, f"worst {worst * 1e3:.4f} mm over {n} rows"
    # the comparison can fail: without the wire model the in-process run differs by centimetres
    unrounded = run_case("case1", actuators="motors", control_rate_hz=250, duration_s=SIM_S)
    assert worst_distance_m(rows(flights["a"]), unrounded)[0] > 5 * TOLERANCE_M  # measured 10 mm


def test_that_the_odometry_flight_matches_the_unrounded_in_process_run_within_1_mm(flights):
    result = run_case("case1", actuators="motors", control_rate_hz=250, duration_s=SIM_S)
    worst, n = worst_distance_m(rows(flights["odometry"]), result)
    assert n >= SIM_S * 100
    assert worst < TOLERANCE_M, f"worst {worst * 1e3:.4f} mm over {n} rows"

"""The flight summary's rotor energy: a hover flown by the real law on the real plant, logged by the
controller's own ``LawLog``, against the hover computed by hand (4 c_Q σ_h³ t with m g = 4 c_T σ_h²)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mavreact.control.controllers import law_from_state, make_law
from mavreact.control.law import Reference
from mavreact.control.mixer import PAPER_QUAD_GEOMETRY, mix, rotor_energy_j
from mavreact.flightlog.flight import TRUTH_COLUMNS, load_flight
from mavreact.flightlog.report import summarize
from mavreact.vehicle.logger.law_log import LawLog
from sitl.airframe import load_airframe
from sitl.simulator import Simulator

HOVER_S = 20.0
GAP_S = 5.0  # disarmed on the ground between the two hovers: the law does not run, nothing is drawn
CONTROL_HZ, PHYSICS_HZ = 250, 1000


def hover_power_w() -> float:
    a = load_airframe()
    sigma = math.sqrt(a.mass_kg * a.gravity_m_s2 / (4 * a.thrust_coefficient_n_per_rad_s2))
    return 4 * a.torque_coefficient_nm_per_rad_s2 * sigma ** 3


def fly_hover(law_log: LawLog, t0_s: float, seconds: float) -> None:
    """The vehicle at rest at 10 m, the rotors at hover speed, the reactive law holding it there."""
    a = load_airframe()
    ref = Reference(pos_ned_m=(0.0, 0.0, -10.0))
    sim = Simulator(a, "motors", PHYSICS_HZ, state=(0, 0, -10, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0)
                    + (a.hover_rotor_speed_rad_s,) * 4, ground=False)
    law = make_law("reactive")
    every = PHYSICS_HZ // CONTROL_HZ
    for k in range(int(seconds * CONTROL_HZ)):
        c = law_from_state(law, sim.x, ref, a.mass_kg, a.gravity_m_s2)
        law_log.record(int(round((t0_s + k / CONTROL_HZ) * 1e6)), ref.pos_ned_m, sim.x[0:3], c.thrust_n,
                       (c.tau_x_nm, c.tau_y_nm, c.tau_z_nm), mission_seq=1)
        sim.step(mix(c.thrust_n, c.tau_x_nm, c.tau_y_nm, c.tau_z_nm, PAPER_QUAD_GEOMETRY), every)


def test_a_hover_draws_the_hover_power_for_its_duration(tmp_path):
    log = LawLog(tmp_path / "law.csv")
    fly_hover(log, 0.0, HOVER_S)
    fly_hover(log, HOVER_S + GAP_S, HOVER_S)
    log.close()
    with open(tmp_path / "truth.csv", "w") as fh:  # a flight directory has a truth log (here: resting)
        fh.write(",".join(TRUTH_COLUMNS) + "\n")
        for t in np.arange(0.0, 2 * HOVER_S + GAP_S, 0.01):
            fh.write(",".join([repr(float(t)), "0", "0", "-10", "1"] + ["0"] * (len(TRUTH_COLUMNS) - 5)) + "\n")
    summary = summarize(load_flight(tmp_path))
    expected = hover_power_w() * 2 * HOVER_S
    # The law holds the vehicle where it starts: its thrust stays m g to rounding and its torque
    # zero (measured: the same to 1e-12), so the only difference is the law's 50 Hz rows: each
    # counts 0.02 s until the next, and the last one before the gap counts nothing (one row of
    # 2,000: -0.05%, the figure measured). The 5 s gap counted would add 12.5%; one rotor for
    # four, or σ² for σ³, is off by factors.
    assert summary["rotor_energy_j"] == pytest.approx(expected, rel=1e-3)
    assert summary["energy_source"].startswith("law.csv")


def test_the_formula_is_compares():
    """``compare``'s metric goes through the same function: a constant hover command over 10 s."""
    from mavreact.compare.run import Trace, metrics
    a = load_airframe()
    t = np.arange(0, 1000) / 100.0
    cmd = np.tile([a.mass_kg * a.gravity_m_s2, 0, 0, 0], (len(t), 1))
    trace = Trace("reactive", t, np.zeros((len(t), 13)), cmd, np.zeros((len(t), 3)), np.ones(len(t), bool),
                  0.0, 0.0, 10.0)
    assert metrics(trace)["rotor_energy_j"] == rotor_energy_j(t, cmd, PAPER_QUAD_GEOMETRY)
    assert rotor_energy_j(t, cmd, PAPER_QUAD_GEOMETRY) == pytest.approx(hover_power_w() * 10.0, rel=1e-12)

"""Fly one scenario with one controller in-process, and the figures of merit of the flight.

Cases and circles go through ``mavreact.reproduce.run.run_case`` (the paper's continuous-time
loop for ``ideal`` actuators; a 250 Hz law, the mixer and the motors for ``motors``). Missions
go through the mission executor with the law at 250 Hz (``fly_mission``). Both are logged at
100 Hz into a ``Trace``; ``metrics`` turns a trace into the table's numbers.

- ``rms_m``, ``max_m``, ``final_m``: ‖p_d − p‖ over the rows the scenario scores (after the
  first 20 s for circles, in flight for missions, else the whole run).
- ``omega_max_rad_s``: the largest ‖ω‖ (every physics step for cases, the log otherwise);
  ``tau_max_nm``: the largest commanded ‖τ‖.
- ``saturated_s``: time the command, mixed for the airframe's rotors, has a motor at a limit
  (≥ 0.995, or ≤ 0.005 while another still drives), with ideal actuators too: it says when the
  controller asks for more than these rotors give.
- ``rotor_energy_j``: ∫ Σ c_Q σ_i³ dt, the rotors' aerodynamic shaft work, from the commanded
  rotor speeds σ_i = u_i σ_max (``control.mixer.rotor_energy_j``, which ``fly``'s summary uses too).
- ``duration_s``: the time to complete (the case's length, or the mission to touchdown).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mavreact.control.controllers import ControllerConfig, ControllerName, law_from_state
from mavreact.control.mixer import mix
from mavreact.control.noise import BandLimitedWhiteNoise, add_state_noise

from .scenarios import Scenario

CONTROL_RATE_HZ = 250.0
PHYSICS_RATE_HZ = 1000.0
LOG_EVERY = 10  # physics steps per logged row (100 Hz)
MISSION_MAX_S = 3600.0
MOTOR_HIGH, MOTOR_LOW, MOTOR_DRIVING = 0.995, 0.005, 0.05
METRIC_KEYS = ("rms_m", "max_m", "final_m", "omega_max_rad_s", "tau_max_nm", "saturated_s", "rotor_energy_j",
               "duration_s")


@dataclass(frozen=True)
class Trace:
    """A flight logged at 100 Hz: ``state`` (13 columns), ``command`` (T, τ), ``pos_des``,
    ``scored`` (rows the error statistics take), and the peaks over every step."""

    controller: str
    t_s: np.ndarray
    state: np.ndarray
    command: np.ndarray
    pos_des: np.ndarray
    scored: np.ndarray
    omega_max_rad_s: float
    tau_max_nm: float
    duration_s: float

    @property
    def error_m(self) -> np.ndarray:
        return np.linalg.norm(self.pos_des - self.state[:, 0:3], axis=1)


def _config(name) -> ControllerConfig | None:
    name = ControllerName.parse(name)
    return None if name is ControllerName.REACTIVE else ControllerConfig(name)


def fly(scenario: Scenario, controller: str, actuators: str = "ideal", seed: int = 0, weather=None) -> Trace:
    """Fly ``scenario`` with ``controller`` on ``actuators`` (ideal or motors), in ``weather``
    (``sitl.air.Weather``, seeded by ``seed``; None: still air)."""
    if scenario.kind == "mission":
        return fly_mission(scenario, controller, actuators, seed, weather)
    from mavreact.reproduce.run import run_case
    r = run_case(scenario.case, actuators=actuators, controller=_config(controller), noise_psd=scenario.noise_psd,
                 seed=seed, weather=weather)
    return Trace(ControllerName.parse(controller).value, r.t_s, r.state, r.command, r.pos_des_ned_m,
                 r.t_s >= scenario.error_after_s - 1e-9, r.omega_max_rad_s, r.tau_max_nm, r.duration_s)


def fly_mission(scenario: Scenario, controller: str, actuators: str = "ideal", seed: int = 0, weather=None) -> Trace:
    """The mission file flown by the executor from rest at home, the law at 250 Hz (held),
    until the mission completes; rows while it descends to land are not scored."""
    from mavreact.mission.executor import MissionExecutor
    from mavreact.mission.files import read_mission_file
    from mavreact.mission.stages import Limits
    from mavreact.vehicle.services.params import ParamTable
    from sitl.geodesy import DEFAULT_HOME, Home
    from sitl.simulator import Simulator

    mission = read_mission_file(scenario.mission_path)
    params = ParamTable()
    executor = MissionExecutor(mission.items, Home(*DEFAULT_HOME), Limits.from_params(params))
    from sitl.air import Air
    from sitl.airframe import load_airframe
    airframe = load_airframe()
    air = Air(weather, airframe.aero, seed) if weather is not None else None
    sim = Simulator(airframe, actuators=actuators, physics_rate_hz=PHYSICS_RATE_HZ, air=air)
    a = sim.airframe
    from mavreact.reproduce.run import mixer_geometry
    geo = mixer_geometry(a)
    name = ControllerName.parse(controller)
    law = ControllerConfig(name).law
    every = int(round(PHYSICS_RATE_HZ / CONTROL_RATE_HZ))
    noise = BandLimitedWhiteNoise(scenario.noise_psd, 1.0 / CONTROL_RATE_HZ, seed) if scenario.noise_psd else None
    motors = actuators == "motors"
    rows_t, rows_x, rows_c, rows_pd, rows_ok = [], [], [], [], []
    cmd = u = (0.0, 0.0, 0.0, 0.0)
    pd, landing = (0.0, 0.0, 0.0), False
    tau2, w2 = 0.0, 0.0
    dt = 1.0 / PHYSICS_RATE_HZ
    n_max = int(MISSION_MAX_S * PHYSICS_RATE_HZ)
    t = 0.0
    for i in range(n_max):
        t = i * dt
        x = sim.x
        if i % every == 0:
            xo = x if noise is None else add_state_noise(x, noise.at(t))
            ref = executor.reference(t, xo[0:3], xo[7:10])
            executor.drain_events()
            if ref is None:
                break
            cmd = tuple(law_from_state(law, xo, ref, a.mass_kg, a.gravity_m_s2))
            u = mix(cmd[0], cmd[1], cmd[2], cmd[3], geo) if motors else cmd
            pd, landing = ref.pos_ned_m, executor.wants_disarm
            tau2 = max(tau2, cmd[1] * cmd[1] + cmd[2] * cmd[2] + cmd[3] * cmd[3])
        if i % LOG_EVERY == 0:
            if not all(math.isfinite(v) for v in x[:13]):
                break
            rows_t.append(t)
            rows_x.append(x[:13])
            rows_c.append(cmd)
            rows_pd.append(pd)
            rows_ok.append(not landing)
        x = sim.step(u, 1)
        w2 = max(w2, x[10] * x[10] + x[11] * x[11] + x[12] * x[12])
    if not rows_t:  # the executor had no reference for the first step: nothing to compare
        from mavreact.errors import UserError
        raise UserError(f"{scenario.mission_path}: the mission gives no position to fly to (only DO_ items?)")
    return Trace(name.value, np.array(rows_t), np.array(rows_x, dtype=float), np.array(rows_c, dtype=float),
                 np.array(rows_pd, dtype=float), np.array(rows_ok, dtype=bool), math.sqrt(w2), math.sqrt(tau2), t)


def metrics(trace: Trace, geometry=None) -> dict:
    """The table's numbers for one trace (keys ``METRIC_KEYS``, SI units)."""
    from mavreact.control.mixer import PAPER_QUAD_GEOMETRY, rotor_energy_j
    geo = geometry or PAPER_QUAD_GEOMETRY
    e = trace.error_m[trace.scored] if trace.scored.any() else trace.error_m
    c = trace.command
    u = np.array(mix(c[:, 0], c[:, 1], c[:, 2], c[:, 3], geo, _array_ns())).T if len(c) else np.zeros((0, 4))
    dt = np.diff(trace.t_s, append=trace.t_s[-1] + (trace.t_s[1] - trace.t_s[0] if len(trace.t_s) > 1 else 0.0))
    hi, lo = u.max(axis=1), u.min(axis=1)
    sat = (hi >= MOTOR_HIGH) | ((lo <= MOTOR_LOW) & (hi > MOTOR_DRIVING))
    return {
        "rms_m": float(np.sqrt(np.mean(e * e))),
        "max_m": float(e.max()),
        "final_m": float(e[-1]),
        "omega_max_rad_s": float(trace.omega_max_rad_s),
        "tau_max_nm": float(trace.tau_max_nm),
        "saturated_s": float(np.sum(dt[sat])),
        "rotor_energy_j": rotor_energy_j(trace.t_s, c, geo),
        "duration_s": float(trace.duration_s),
    }


def _array_ns():
    from sitl.mathops import ARRAY
    return ARRAY

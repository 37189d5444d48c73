"""Fly one of the paper's cases in-process: plant (``sitl``) and reactive law in one loop.

Two actuator models:

- ``ideal`` (the paper's simulations): thrust and torque act directly and the law is
  evaluated continuously, inside every RK4 stage (``Simulator.step_closed_loop``), so the
  loop integrates the continuous-time closed-loop equations.
- ``motors``: the law runs at a discrete ``control_rate_hz`` (default 250 Hz) with a
  zero-order hold, its (T, τ) goes through ``mavreact.control.mixer.mix`` with the
  airframe's rotor geometry, and the motors (first-order lag, speed limits) integrate at the
  physics rate (default 1 kHz).

With noise (case 2) the law sees ``add_state_noise(x, n(t))`` where ``n`` is a held
band-limited white noise (see ``mavreact.control.noise``); an ``observe(state) -> state``
hook then transforms what the controller sees (e.g. MAVLink quantisation), and for
``motors`` an ``actuate(u) -> u`` hook what the motors get of the four mixed commands
(``float32_controls``: HIL_ACTUATOR_CONTROLS carries them as float32). The logged state is
always the true one.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from mavreact.control.controllers import ControllerConfig, law_from_state
from mavreact.control.gains import Gains
from mavreact.control.integral import IntegralGains, PositionIntegral
from mavreact.control.law import control_from_state
from mavreact.control.mixer import MixerGeometry, mix
from mavreact.control.noise import BandLimitedWhiteNoise, add_state_noise
from sitl.air import Air, Weather
from sitl.airframe import Airframe, load_airframe
from sitl.simulator import Actuators, Simulator

from .cases import Case, CaseName, get_case

DEFAULT_CONTROL_RATE_HZ = 250.0
DEFAULT_PHYSICS_RATE_HZ = 1000.0
LOG_RATE_HZ = 100.0
ERR_AT_S = (5, 10, 20, 30)
STEADY_WINDOW_S = 20.0
PAPER_CASE2_STEADY_ERROR_M = 0.2

Observe = Callable[[Sequence[float]], Sequence[float]]


def float32_controls(u: Sequence[float]) -> tuple:
    """The four motor commands as HIL_ACTUATOR_CONTROLS carries them: rounded to float32."""
    import struct
    return struct.unpack("<4f", struct.pack("<4f", *u))


class SimulationDiverged(RuntimeError):
    """The closed loop left the finite numbers; the message gives the time."""


@dataclass(frozen=True)
class RunResult:
    """A flown case, logged at 100 Hz (SI, NED/FRD).

    ``state`` rows are ``px py pz qw qx qy qz vx vy vz wx wy wz`` (true state), ``command``
    rows ``thrust_n tau_x_nm tau_y_nm tau_z_nm`` as the law commanded at that instant,
    ``pos_des_ned_m`` the set-point then. ``omega_max_rad_s`` is the largest ||ω|| over every
    physics step; ``tau_max_nm`` the largest ||τ|| over every evaluation of the law;
    ``mass_kg`` the mass the controller was given.
    """

    case: Case
    actuators: Actuators
    gains: Gains
    seed: int
    duration_s: float
    physics_rate_hz: float
    control_rate_hz: float | None
    noise_psd: float
    noise_sample_time_s: float
    t_s: np.ndarray
    state: np.ndarray
    command: np.ndarray
    pos_des_ned_m: np.ndarray
    tau0_nm: tuple
    omega_max_rad_s: float
    tau_max_nm: float
    mass_kg: float
    controller: ControllerConfig | None = None  # None: the paper's law with ``gains``

    @property
    def error_m(self) -> np.ndarray:
        """||p_d − p|| at every logged sample (m)."""
        return np.linalg.norm(self.pos_des_ned_m - self.state[:, 0:3], axis=1)

    def error_at(self, t_s: float) -> float | None:
        """Position error norm at the logged sample nearest ``t_s``; None past the end."""
        if t_s > self.t_s[-1] + 1e-9:
            return None
        return float(self.error_m[int(np.argmin(np.abs(self.t_s - t_s)))])

    def steady_error_m(self, window_s: float = STEADY_WINDOW_S) -> float:
        """Mean position error over the last ``window_s`` seconds (m)."""
        sel = self.t_s >= self.t_s[-1] - window_s - 1e-9
        return float(np.mean(self.error_m[sel]))

    def summary(self) -> dict:
        """The figures of the run, as written to ``<case>.json``."""
        g = self.gains
        ctrl = self.controller
        bounds = ctrl.bounds() if ctrl is not None else {"omega_bound_rad_s": g.omega_bound_rad_s,
                                                          "torque_bound_nm": g.torque_bound_nm}
        out = {
            "case": self.case.name.value,
            "controller": "reactive" if ctrl is None else ctrl.name.value,
            "actuators": self.actuators.value,
            "thrust_law": g.thrust_law.value,
            "saturation": g.saturation.value,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "physics_rate_hz": self.physics_rate_hz,
            "control_rate_hz": self.control_rate_hz,
            "noise_psd": self.noise_psd,
            "noise_sample_time_s": self.noise_sample_time_s if self.noise_psd > 0 else None,
            "gains": {k: getattr(g, k) for k in ("k_p", "k_d", "k_omega", "alpha", "delta", "k_f", "k_e")},
            "tau0": list(self.tau0_nm),
            "omega_max": self.omega_max_rad_s,
            "omega_bound": bounds["omega_bound_rad_s"],
            "tau_max": self.tau_max_nm,
            "tau_bound": bounds["torque_bound_nm"],
            "err_final": float(self.error_m[-1]),
            "err_at": {str(s): self.error_at(s) for s in ERR_AT_S},
        }
        if self.case.name is CaseName.CASE2:
            out["steady_error_mean_last20s_m"] = self.steady_error_m()
            out["paper_steady_error_m"] = PAPER_CASE2_STEADY_ERROR_M
        return out


def mixer_geometry(airframe: Airframe) -> MixerGeometry:
    """The rotor constants the controller needs to mix, from the airframe file."""
    return MixerGeometry(airframe.thrust_coefficient_n_per_rad_s2, airframe.torque_coefficient_nm_per_rad_s2,
                         airframe.arm_length_m, airframe.rotor_speed_min_rad_s, airframe.rotor_speed_max_rad_s)


def _ratio(a_hz: float, b_hz: float, what: str) -> int:
    n = a_hz / b_hz
    k = int(round(n))
    if k < 1 or abs(n - k) > 1e-9:
        raise ValueError(f"{what}: {a_hz:g} Hz is not a whole multiple of {b_hz:g} Hz")
    return k


def _with_integral(reference, integ: PositionIntegral):
    """The case's reference carrying the integral term's present force."""
    def with_integral(t_s: float):
        return integ.applied(reference(t_s))
    return with_integral


def run_case(case: str | CaseName | Case, *, actuators: str | Actuators = Actuators.IDEAL,
             thrust_law: str | None = None, saturation: str | None = None, seed: int = 0,
             duration_s: float | None = None, gains: Gains | None = None, airframe: Airframe | None = None,
             control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ,
             physics_rate_hz: float = DEFAULT_PHYSICS_RATE_HZ,
             observe: Observe | None = None, noise_psd: float | None = None,
             noise_sample_time_s: float | None = None,
             controller_mass_kg: float | None = None, actuate: Observe | None = None,
             controller: ControllerConfig | None = None, weather: Weather | None = None,
             integral: IntegralGains | None = None) -> RunResult:
    """Fly ``case`` and return its 100 Hz log and figures.

    ``thrust_law``/``saturation`` override those of ``gains`` (default: the paper's case 1
    gains, ``norm``, ``exp``). ``airframe`` is the plant (default: the paper's quadrotor);
    the controller gets only its mass (``controller_mass_kg`` overrides it) and, for
    ``motors``, its rotor geometry. ``noise_psd`` overrides the case's noise PSD (0: none).
    ``control_rate_hz`` is used by ``motors`` only and must divide ``physics_rate_hz``.
    ``noise_sample_time_s`` defaults to the law's evaluation period: the physics step for
    ``ideal`` (the law runs in every RK4 stage), the control period for ``motors``.
    ``actuate`` (``motors`` only) maps the four mixed commands to what the motors get.
    ``weather`` is the air the plant flies in (``sitl.air``, seeded by ``seed``; default still air,
    no drag: the paper's plant). ``integral`` turns on the reactive laws' bounded integral term
    (``mavreact.control.integral``; None, the default: off, the paper's law).
    ``controller`` flies another controller (``mavreact.control.controllers``); None is the
    paper's reactive law with ``gains``, evaluated exactly as it always was.
    """
    case = case if isinstance(case, Case) else get_case(case)
    actuators = Actuators(actuators)
    gains = gains or (controller.gains if controller is not None else Gains())
    if thrust_law is not None:
        gains = gains.replace(thrust_law=thrust_law)
    if saturation is not None:
        gains = gains.replace(saturation=saturation)
    if controller is not None and controller.gains != gains:
        controller = dataclasses.replace(controller, gains=gains)
    duration_s = case.duration_s if duration_s is None else float(duration_s)
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration must be a finite number > 0 s, got {duration_s!r}")
    airframe = airframe or load_airframe()
    mass = airframe.mass_kg if controller_mass_kg is None else float(controller_mass_kg)
    psd = case.noise_psd if noise_psd is None else float(noise_psd)
    if noise_sample_time_s is None:
        noise_sample_time_s = 1.0 / (control_rate_hz if actuators is Actuators.MOTORS else physics_rate_hz)
    noise = BandLimitedWhiteNoise(psd, noise_sample_time_s, seed) if psd > 0 else None
    log_every = _ratio(physics_rate_hz, LOG_RATE_HZ, "physics rate")
    n_steps = int(round(duration_s * physics_rate_hz))
    dt = 1.0 / physics_rate_hz
    air = Air(weather, airframe.aero, seed) if weather is not None else None
    sim = Simulator(airframe, actuators=actuators, physics_rate_hz=physics_rate_hz, state=case.initial_state,
                    air=air)
    reference = case.reference

    law = None if controller is None else controller.law
    integ = PositionIntegral(integral) if integral is not None else None
    if integ is not None:
        reference = _with_integral(case.reference, integ)
    held = [noise.at(0.0) if noise else None]
    peak = [0.0]  # largest ||τ||² over every evaluation of the law

    def closed_loop(t: float, x) -> tuple:
        xo = x if noise is None else add_state_noise(x, held[0])
        if observe is not None:
            xo = observe(tuple(xo[:13]))
        out = control_from_state(xo, reference(t), gains, mass) if law is None else \
            law_from_state(law, xo, reference(t), mass)
        n2 = out[1] * out[1] + out[2] * out[2] + out[3] * out[3]
        if n2 > peak[0]:
            peak[0] = n2
        return out

    log_t, log_x, log_c, log_pd = [], [], [], []
    w2_max = 0.0
    motors = actuators is Actuators.MOTORS
    sub = _ratio(physics_rate_hz, control_rate_hz, "control rate") if motors else 1
    geo = mixer_geometry(airframe)
    cmd = u = None
    for i in range(n_steps + 1):
        t = i * dt
        x = sim.x
        if noise is not None:
            held[0] = noise.at(t)
        if integ is not None and (not motors or i % sub == 0):
            xo = x if noise is None else add_state_noise(x, held[0])
            integ.update(xo[0:3], case.reference(t).pos_ned_m, dt * (sub if motors else 1))
        if motors and i % sub == 0:
            cmd = closed_loop(t, x)
            u = mix(cmd[0], cmd[1], cmd[2], cmd[3], geo)
            if actuate is not None:
                u = tuple(actuate(u))
        if i % log_every == 0:
            if not all(math.isfinite(v) for v in x):
                raise SimulationDiverged(f"{case.name.value}: the state is no longer finite at t = {t:.2f} s")
            log_t.append(t)
            log_x.append(x[:13])
            log_c.append(cmd if motors else closed_loop(t, x))
            log_pd.append(reference(t).pos_ned_m)
        if i == n_steps:
            break
        x = sim.step(u, 1) if motors else sim.step_closed_loop(closed_loop, 1)
        w2 = x[10] * x[10] + x[11] * x[11] + x[12] * x[12]
        if w2 > w2_max:
            w2_max = w2

    command = np.array(log_c, dtype=float)
    return RunResult(
        case=case, actuators=actuators, gains=gains, seed=int(seed), duration_s=duration_s,
        physics_rate_hz=float(physics_rate_hz), control_rate_hz=float(control_rate_hz) if motors else None,
        noise_psd=psd, noise_sample_time_s=float(noise_sample_time_s),
        t_s=np.array(log_t), state=np.array(log_x, dtype=float), command=command,
        pos_des_ned_m=np.array(log_pd, dtype=float), tau0_nm=tuple(float(v) + 0.0 for v in command[0, 1:4]),
        omega_max_rad_s=math.sqrt(w2_max), tau_max_nm=math.sqrt(peak[0]), mass_kg=mass, controller=controller,
    )

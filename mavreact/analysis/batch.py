"""N vehicles at once: the same equations, the same controller and the same RK4, on numpy rows.

The plant is ``sitl.model`` (eqs. 5-13), the controller ``mavreact.control.law`` (and the
mixer for the ``motors`` actuators), both called with ``xp=ARRAY`` on a state array of shape
``(13, N)`` (ideal) or ``(17, N)`` (motors) whose rows are the components
``px py pz qw qx qy qz vx vy vz wx wy wz [s1..s4]``. The integrator is the classical RK4 of
``sitl.integrator.rk4_step`` followed by its quaternion renormalisation, called on the rows,
so a vehicle of the batch follows ``sitl.simulator.Simulator`` to rounding (tests check 1e-9).

The controller is evaluated once every ``control_every`` physics steps and its command held
(zero-order hold) over those steps, exactly as ``Simulator.step(command, n_steps)`` holds it.

Vehicles are independent, so a batch splits across processes (``Workers``); threads do not
help here: each numpy call on 5,000 elements is short enough that the GIL hand-over costs
more than the parallel part gains (measured: 2 threads are slower than 1).
"""
from __future__ import annotations

import dataclasses
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from mavreact.control.controllers import law_from_state
from mavreact.control.gains import CASE1, Gains
from mavreact.control.law import Reference, control_from_state
from mavreact.control.mixer import MixerGeometry, mix
from sitl.airframe import Airframe, load_airframe
from sitl.integrator import ground_contact, renormalize_quaternion, rk4_step
from sitl.mathops import ARRAY
from sitl.model import N_MOTORS, N_RIGID, PlantParams, motors_derivative, rigid_body_derivative
from sitl.simulator import DEFAULT_PHYSICS_RATE_HZ, Actuators

CASE1_REFERENCE = Reference(pos_ned_m=(5.0, 5.0, -10.0))
"""The paper's case 1 set-point, NED (m)."""


@dataclass(frozen=True)
class LoopSetup:
    """What every vehicle of a batch shares: airframe, gains, actuators, set-point, rates.

    ``max_thrust_n`` (N) clips the commanded collective thrust of the ``ideal`` actuators
    (None: unlimited, as in the paper); the ``motors`` actuators are limited by the
    airframe's rotor speed maximum instead. ``control_every`` is the number of physics steps
    (of ``1 / physics_rate_hz`` s) the command is held. ``ground`` enables ground contact.
    """

    airframe: Airframe = field(default_factory=load_airframe)
    gains: Gains = CASE1
    actuators: Actuators = Actuators.IDEAL
    reference: Reference = CASE1_REFERENCE
    max_thrust_n: float | None = None
    physics_rate_hz: float = DEFAULT_PHYSICS_RATE_HZ
    control_every: int = 1
    ground: bool = False
    controller: str = "reactive"  # mavreact.control.controllers name; "reactive" is the paper's law with ``gains``

    def __post_init__(self) -> None:
        object.__setattr__(self, "actuators", Actuators(self.actuators))
        if self.max_thrust_n is not None:
            if self.actuators is Actuators.MOTORS:
                raise ValueError("max_thrust_n applies to ideal actuators; limit motors by their rotor speed")
            if not np.isfinite(self.max_thrust_n) or self.max_thrust_n <= 0:
                raise ValueError(f"max_thrust_n must be a finite number > 0 N, got {self.max_thrust_n!r}")
        if not np.isfinite(self.physics_rate_hz) or self.physics_rate_hz <= 0:
            raise ValueError(f"physics_rate_hz must be > 0, got {self.physics_rate_hz!r}")
        if not isinstance(self.control_every, int) or self.control_every < 1:
            raise ValueError(f"control_every must be an integer >= 1, got {self.control_every!r}")

    @property
    def n_states(self) -> int:
        return N_MOTORS if self.actuators is Actuators.MOTORS else N_RIGID

    @property
    def dt_s(self) -> float:
        return 1.0 / self.physics_rate_hz

    @property
    def params(self) -> PlantParams:
        return PlantParams.from_airframe(self.airframe)

    @property
    def geometry(self) -> MixerGeometry:
        """The mixer's view of the airframe: the controller knows its own motors."""
        a = self.airframe
        return MixerGeometry(a.thrust_coefficient_n_per_rad_s2, a.torque_coefficient_nm_per_rad_s2,
                             a.arm_length_m, a.rotor_speed_min_rad_s, a.rotor_speed_max_rad_s)

    def replace(self, **changes) -> LoopSetup:
        return dataclasses.replace(self, **changes)


def _law(name: str, gains: Gains):
    from mavreact.control.controllers import make_law
    return make_law(name, gains)


def command(x, setup: LoopSetup, xp=ARRAY) -> tuple:
    """The command the controller sends for state(s) ``x``: ``(T, tau_x, tau_y, tau_z)`` (N, N m)
    for ideal actuators (T clipped to ``max_thrust_n``), ``(u1..u4)`` in [0, 1] for motors.

    Array-generic: ``xp=SCALAR`` on a tuple of floats gives one vehicle's command.
    """
    a = setup.airframe
    if setup.controller == "reactive":
        c = control_from_state(x, setup.reference, setup.gains, a.mass_kg, a.gravity_m_s2, xp)
    else:
        c = law_from_state(_law(setup.controller, setup.gains), x, setup.reference, a.mass_kg, a.gravity_m_s2, xp)
    if setup.actuators is Actuators.MOTORS:
        return mix(c.thrust_n, c.tau_x_nm, c.tau_y_nm, c.tau_z_nm, setup.geometry, xp)
    t = c.thrust_n
    if setup.max_thrust_n is not None:
        t = xp.minimum(t, setup.max_thrust_n)
    return (t, c.tau_x_nm, c.tau_y_nm, c.tau_z_nm)


class BatchSimulator:
    """``N`` vehicles advanced together in fixed physics steps, each under its own controller.

    ``x0`` has shape ``(n_states, N)`` (see ``LoopSetup.n_states``). The state is kept as a
    tuple of rows (``rows``), which is what the array-generic model, law and integrator
    take; ``x`` stacks it into a fresh ``(n_states, N)`` array.

    Each step is ``Simulator.step``'s, with numpy rows: ``rk4_step``, then
    ``renormalize_quaternion``, then (if enabled) ``ground_contact``. Fresh temporaries beat
    preallocated buffers here (measured 1.5-2x): numpy's freed 80 kB rows are reused while
    still in cache, whereas five preallocated (17, N) buffers do not fit in L2.
    """

    def __init__(self, setup: LoopSetup, x0: np.ndarray) -> None:
        x0 = np.asarray(x0, dtype=np.float64)
        if x0.ndim != 2 or x0.shape[0] != setup.n_states:
            raise ValueError(f"x0 must have shape ({setup.n_states}, N) for {setup.actuators.value} "
                             f"actuators, got {x0.shape}")
        self.setup = setup
        self.params = setup.params
        self.t_s = 0.0
        self.n_vehicles = x0.shape[1]
        self.rows: tuple = tuple(np.array(r) for r in x0)
        self._since_control = 0
        self._f: Callable | None = None

    @property
    def x(self) -> np.ndarray:
        return np.vstack(self.rows)

    def step(self, n_steps: int = 1) -> tuple:
        """Advance ``n_steps`` physics steps; the controller runs every ``control_every`` steps."""
        setup = self.setup
        every, dt, ground = setup.control_every, setup.dt_s, setup.ground
        x, t, f = self.rows, self.t_s, self._f
        with np.errstate(all="ignore"):  # a diverging vehicle must not stop the others
            for _ in range(n_steps):
                if self._since_control == 0 or f is None:
                    f = self._derivative(command(x, setup, ARRAY))
                x = renormalize_quaternion(rk4_step(f, t, x, dt), ARRAY)
                if ground:
                    x = ground_contact(x, ARRAY)
                self._since_control = (self._since_control + 1) % every
                t += dt
        self.rows, self.t_s, self._f = x, t, f
        return x

    def hold(self, cmd: tuple, n_steps: int = 1) -> tuple:
        """Advance ``n_steps`` physics steps holding ``cmd`` (one row per vehicle, as ``command``
        gives it), whoever computed it (the batch campaign's own reference per vehicle); the
        integration is ``step``'s."""
        setup = self.setup
        dt, ground, x, t = setup.dt_s, setup.ground, self.rows, self.t_s
        f = self._derivative(cmd)
        with np.errstate(all="ignore"):
            for _ in range(n_steps):
                x = renormalize_quaternion(rk4_step(f, t, x, dt), ARRAY)
                if ground:
                    x = ground_contact(x, ARRAY)
                t += dt
        self.rows, self.t_s, self._f, self._since_control = x, t, f, 0
        return x

    def _derivative(self, cmd: tuple) -> Callable:
        p = self.params
        c0, c1, c2, c3 = cmd
        if self.setup.actuators is Actuators.MOTORS:
            return lambda _t, s: motors_derivative(s, c0, c1, c2, c3, p, ARRAY)
        return lambda _t, s: rigid_body_derivative(s, c0, c1, c2, c3, p)


# --- initial states ---------------------------------------------------------------------------
def stack_states(pos_ned_m: np.ndarray, quat: np.ndarray, vel_ned_m_s: np.ndarray, rates_rad_s: np.ndarray,
                 setup: LoopSetup, rotor_speed_rad_s: float | None = None) -> np.ndarray:
    """Build a ``(n_states, N)`` state array from ``(3, N)``, ``(4, N)``, ``(3, N)``, ``(3, N)`` parts.

    For motors the four rotors start at ``rotor_speed_rad_s`` (default: the hover speed).
    """
    parts = [np.asarray(pos_ned_m, float), np.asarray(quat, float), np.asarray(vel_ned_m_s, float),
             np.asarray(rates_rad_s, float)]
    x = np.vstack(parts)
    if setup.actuators is Actuators.MOTORS:
        s = setup.airframe.hover_rotor_speed_rad_s if rotor_speed_rad_s is None else rotor_speed_rad_s
        x = np.vstack([x, np.full((4, x.shape[1]), float(s))])
    return x


# --- processes -------------------------------------------------------------------------------
def default_workers() -> int:
    """One worker per CPU this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def split(n: int, parts: int) -> list[slice]:
    """``parts`` contiguous slices covering ``range(n)``, sizes differing by at most one."""
    parts = max(1, min(parts, n)) if n > 0 else 1
    edges = np.linspace(0, n, parts + 1).round().astype(int)
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


class Workers:
    """A pool of ``n`` worker processes (``n == 1``: run in this process). A context manager.

    Workers are forked where the platform allows it (no threads or sessions exist in the
    analysis process), so they start in milliseconds and inherit the imported modules. They
    get SIGTERM when the process that started them dies (``processes.die_with_parent``).
    """

    def __init__(self, n: int = 1) -> None:
        if n < 1:
            raise ValueError(f"workers must be >= 1, got {n}")
        self.n = n
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> Workers:
        if self.n > 1:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
            from mavreact.processes import die_with_parent  # a killed analysis leaves no worker running on
            self._pool = ProcessPoolExecutor(max_workers=self.n, mp_context=ctx, initializer=die_with_parent)
        return self

    def __exit__(self, exc_type, *exc) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if exc_type is not None and not issubclass(exc_type, Exception):
            # stopped (Ctrl-C, SIGTERM): the workers' running tasks are not waited for
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)

    def map(self, fn: Callable, arg_tuples: Sequence[tuple]) -> list:
        """``[fn(*args) for args in arg_tuples]``, in parallel when the pool has > 1 worker."""
        if self._pool is None or len(arg_tuples) <= 1:
            return [fn(*a) for a in arg_tuples]
        futures = [self._pool.submit(fn, *a) for a in arg_tuples]
        return [f.result() for f in futures]

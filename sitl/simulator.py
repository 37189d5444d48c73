"""One simulated quadrotor: state, actuator model, fixed-step RK4 and ground contact."""
from __future__ import annotations

import enum
import math
from collections.abc import Sequence

from .air import Air, motors_steps_in_air_fast, rigid_derivative_in_air
from .airframe import Airframe, load_airframe
from .fastpath import motors_steps, rigid_steps
from .integrator import ground_contact, renormalize_quaternion, rk4_step
from .model import N_MOTORS, N_RIGID, PlantParams, motors_derivative, rigid_body_derivative, rotor_wrench

DEFAULT_PHYSICS_RATE_HZ = 1000.0


class Actuators(str, enum.Enum):
    """``ideal``: thrust and torque applied directly (the paper's simulations).
    ``motors``: normalised rotor commands through first-order motors with speed limits."""

    IDEAL = "ideal"
    MOTORS = "motors"


class Simulator:
    """A single vehicle advanced in fixed physics steps (default 1 kHz)."""

    def __init__(self, airframe: Airframe | None = None, actuators: Actuators | str = Actuators.MOTORS,
                 physics_rate_hz: float = DEFAULT_PHYSICS_RATE_HZ, state: Sequence[float] | None = None,
                 ground: bool = True, air: Air | None = None) -> None:
        if physics_rate_hz <= 0:
            raise ValueError(f"physics rate must be > 0 Hz, got {physics_rate_hz}")
        self.airframe = airframe or load_airframe()
        self.params = PlantParams.from_airframe(self.airframe)
        self.actuators = Actuators(actuators)
        self.dt_s = 1.0 / physics_rate_hz
        self.ground = ground
        self.air = air  # the weather (``sitl.air``); None or inactive: still air, no drag
        self.t_s = 0.0
        n = N_MOTORS if self.actuators is Actuators.MOTORS else N_RIGID
        if state is None:
            state = (0.0, 0.0, 0.0, 1.0) + (0.0,) * (n - 4)
        state = tuple(float(v) for v in state)
        if len(state) == N_RIGID and n == N_MOTORS:
            state = state + (0.0,) * 4
        if len(state) != n:
            raise ValueError(f"state must have {n} components for {self.actuators.value} actuators")
        self.x = state

    # --- stepping -------------------------------------------------------------------------
    def step(self, command: Sequence[float], n_steps: int = 1) -> tuple:
        """Advance ``n_steps`` physics steps holding ``command``.

        ``command`` is ``(T, tau_x, tau_y, tau_z)`` for ideal actuators and the four
        normalised motor commands ``(u1..u4)`` for motors.
        """
        p = self.params
        c0, c1, c2, c3 = command
        air = self.air
        if air is not None and air.active:  # the wind held over the call, drag inside every stage
            wind = air.advance(self.t_s, self.x, n_steps * self.dt_s)
            if self.actuators is Actuators.MOTORS:
                self.x = motors_steps_in_air_fast(self.x, c0, c1, c2, c3, p, self.dt_s, n_steps, wind, air.aero,
                                             self.ground)
                for _ in range(n_steps):
                    self.t_s += self.dt_s
                return self.x

            def f_air(_t, x):
                return rigid_derivative_in_air(x, c0, c1, c2, c3, p, wind, air.aero)
            return self._advance(f_air, n_steps)
        if self.actuators is Actuators.MOTORS and all(map(math.isfinite, command)):
            # the hand-flattened path: bit-identical to the generic one below, 3x faster
            self.x = motors_steps(self.x, c0, c1, c2, c3, p, self.dt_s, n_steps, self.ground)
            for _ in range(n_steps):  # the same sum as the generic loop below
                self.t_s += self.dt_s
            return self.x
        if all(map(math.isfinite, command)):  # the ideal model's hand-flattened path, bit-identical
            self.x = rigid_steps(self.x, c0, c1, c2, c3, p, self.dt_s, n_steps, self.ground)
            for _ in range(n_steps):
                self.t_s += self.dt_s
            return self.x
        if self.actuators is Actuators.MOTORS:
            def f(_t, x):
                return motors_derivative(x, c0, c1, c2, c3, p)
        else:
            def f(_t, x):
                return rigid_body_derivative(x, c0, c1, c2, c3, p)
        return self._advance(f, n_steps)

    def step_closed_loop(self, control, n_steps: int = 1) -> tuple:
        """Advance with the command re-evaluated inside every RK4 stage: ``control(t, x)``.

        This integrates the continuous-time closed loop (as the paper's simulations do);
        only meaningful for ideal actuators.
        """
        p = self.params
        air = self.air
        if air is not None and air.active:
            wind = air.advance(self.t_s, self.x, n_steps * self.dt_s)

            def f_air(t, x):
                c0, c1, c2, c3 = control(t, x)
                return rigid_derivative_in_air(x, c0, c1, c2, c3, p, wind, air.aero)
            return self._advance(f_air, n_steps)

        def f(t, x):
            c0, c1, c2, c3 = control(t, x)
            return rigid_body_derivative(x, c0, c1, c2, c3, p)

        return self._advance(f, n_steps)

    def _advance(self, f, n_steps: int) -> tuple:
        """``n_steps`` RK4 steps of ``ẋ = f(t, x)``, each renormalised and ground-checked."""
        x, t, dt = self.x, self.t_s, self.dt_s
        for _ in range(n_steps):
            x = renormalize_quaternion(rk4_step(f, t, x, dt))
            if self.ground:
                x = ground_contact(x)
            t += dt
        self.x, self.t_s = x, t
        return x

    # --- views ------------------------------------------------------------------------------
    def wrench(self) -> tuple:
        """Thrust (N) and torques (N m) the rotors produce now (motors model only)."""
        if self.actuators is not Actuators.MOTORS:
            raise ValueError("the ideal actuator model has no rotor state")
        return rotor_wrench(*self.x[13:17], self.params)

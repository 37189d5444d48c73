"""The position controllers the vehicle can fly, by name and by ``RCT_CTRL`` code, with one
call signature: ``law(pos, vel, q, omega_b, ref, mass_kg, g, xp) -> ControlOutput``.

- ``reactive`` (0, the default): the paper's law (``mavreact.control.law``), unchanged.
- ``reactive-ff`` (1): the paper's law with the reference's body rate and angular acceleration
  fed forward (``mavreact.control.feedforward``), bounded.
- ``se3`` (2): Lee, Leok and McClamroch's geometric controller (``mavreact.control.se3``).
"""
from __future__ import annotations

import dataclasses
import enum
from collections.abc import Callable
from dataclasses import dataclass, field

from sitl.mathops import SCALAR

from .feedforward import DEFAULT_FEEDFORWARD, FeedForward, feedforward_force, reactive_ff_control
from .gains import CASE1, Gains
from .law import WORLD_GRAVITY_M_S2, ControlOutput, force_vector, reactive_control, reactive_of_force
from .se3 import LEE2010, SE3Gains, se3_control, se3_force


class ControllerName(str, enum.Enum):
    REACTIVE = "reactive"
    REACTIVE_FF = "reactive-ff"
    SE3 = "se3"

    @property
    def code(self) -> int:
        """The ``RCT_CTRL`` value."""
        return _CODES[self]

    @classmethod
    def from_code(cls, code) -> ControllerName:
        for name, c in _CODES.items():
            if c == int(code):
                return name
        raise ValueError(f"RCT_CTRL={code!r} is not a controller code (0 reactive, 1 reactive-ff, 2 se3)")

    @classmethod
    def parse(cls, text) -> ControllerName:
        """A name (``reactive``, ``reactive-ff``, ``se3``) or a code (0, 1, 2); ValueError naming
        the valid ones otherwise."""
        if isinstance(text, ControllerName):
            return text
        s = str(text).strip().lower()
        if s.isdigit():
            return cls.from_code(int(s))
        try:
            return cls(s)
        except ValueError:
            raise ValueError(f"unknown controller {text!r}; choose one of {', '.join(NAMES)}") from None


_CODES = {ControllerName.REACTIVE: 0, ControllerName.REACTIVE_FF: 1, ControllerName.SE3: 2}
NAMES = tuple(c.value for c in ControllerName)

Law = Callable[..., ControlOutput]


@dataclass(frozen=True)
class ControllerConfig:
    """Which controller, and the settings of all three (only the chosen one's are used)."""

    name: ControllerName = ControllerName.REACTIVE
    gains: Gains = CASE1
    feedforward: FeedForward = DEFAULT_FEEDFORWARD
    se3: SE3Gains = LEE2010
    law: Law = field(init=False, repr=False, compare=False)
    force: Callable = field(init=False, repr=False, compare=False)
    limited_law: Law = field(init=False, repr=False, compare=False)
    # ``law`` from ``force``'s output, ``of_force(f, q, omega_b, ref)``, where the law is a function of
    # that force (the paper's law: the control step computes it once for the envelope and the law)
    of_force: Callable | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", ControllerName.parse(self.name))
        object.__setattr__(self, "law", make_law(self.name, self.gains, self.feedforward, self.se3))
        object.__setattr__(self, "force", make_force(self.name, self.gains, self.feedforward, self.se3))
        of_force = None
        if self.name is ControllerName.REACTIVE:
            gains = self.gains

            def of_force(f_u, q, omega_b, ref):
                return reactive_of_force(f_u, q, omega_b, ref, gains)
        object.__setattr__(self, "of_force", of_force)
        # flown while the envelope limits the force (``mavreact.control.envelope``): the reactive
        # laws as they are (their feed-forward comes from the reference's jerk and snap, which the
        # envelope drops); SE(3) without its rate feed-forward, which differentiates the unlimited
        # force (a 13 m/s velocity error then asks for a tumble), and holding the heading it has:
        # its attitude error mixes yaw into tilt, and a yaw error it cannot fix (a spinning vehicle:
        # 10 N m asked of a 0.7 N m yaw) turned its tilt correction around near 180°. Tilt first, as
        # PX4's attitude controller gives yaw the lowest priority.
        limited = self.law
        if self.name is ControllerName.SE3:
            se3_law = make_law(self.name, self.gains, self.feedforward, dataclasses.replace(self.se3, feedforward=False))

            def limited(pos, vel, q, omega_b, ref, mass_kg, g=WORLD_GRAVITY_M_S2, xp=SCALAR):
                return se3_law(pos, vel, q, omega_b, ref._replace(heading_ned=None), mass_kg, g, xp)
        object.__setattr__(self, "limited_law", limited)

    def bounds(self) -> dict:
        """The proven bounds of this controller (None where it promises none)."""
        return controller_bounds(self.name, self.gains, self.feedforward)

    def describe(self) -> str:
        """A short line (one STATUSTEXT) naming the controller and its bounds."""
        return describe(self.name, self.bounds())


def describe(name, bounds: dict) -> str:
    """``reactive |w|<=1.67 |tau|<=10.0`` (rad/s, N m), or ``se3 (no proven bounds)``."""
    name = ControllerName.parse(name)
    if bounds.get("omega_bound_rad_s") is None:
        return f"{name.value} (no proven bounds)"
    return f"{name.value} |w|<={bounds['omega_bound_rad_s']:.2f} |tau|<={bounds['torque_bound_nm']:.1f}"


def make_law(name, gains: Gains = CASE1, ff: FeedForward = DEFAULT_FEEDFORWARD, se3: SE3Gains = LEE2010) -> Law:
    """``law(pos, vel, q, omega_b, ref, mass_kg, g=WORLD_GRAVITY_M_S2, xp=SCALAR) -> ControlOutput``."""
    name = ControllerName.parse(name)
    if name is ControllerName.REACTIVE:
        def law(pos, vel, q, omega_b, ref, mass_kg, g=WORLD_GRAVITY_M_S2, xp=SCALAR):
            return reactive_control(pos, vel, q, omega_b, ref, gains, mass_kg, g, xp)
    elif name is ControllerName.REACTIVE_FF:
        def law(pos, vel, q, omega_b, ref, mass_kg, g=WORLD_GRAVITY_M_S2, xp=SCALAR):
            return reactive_ff_control(pos, vel, q, omega_b, ref, gains, mass_kg, g, xp, ff)
    else:
        def law(pos, vel, q, omega_b, ref, mass_kg, g=WORLD_GRAVITY_M_S2, xp=SCALAR):
            return se3_control(pos, vel, q, omega_b, ref, se3, mass_kg, g, xp)
    return law


def make_force(name, gains: Gains = CASE1, ff: FeedForward = DEFAULT_FEEDFORWARD, se3: SE3Gains = LEE2010):
    """``force(pos, vel, ref, mass_kg, g) -> f``: the desired force (N, NED, along body z) the
    controller ``name`` computes for ``ref`` (what ``mavreact.control.envelope`` limits). In all
    three f is affine in the reference acceleration with coefficient -m."""
    name = ControllerName.parse(name)
    if name is ControllerName.REACTIVE:
        def force(pos, vel, ref, mass_kg, g=WORLD_GRAVITY_M_S2):
            return force_vector(pos, vel, ref, gains, mass_kg, g)
    elif name is ControllerName.REACTIVE_FF:
        def force(pos, vel, ref, mass_kg, g=WORLD_GRAVITY_M_S2):
            return feedforward_force(pos, vel, ref, mass_kg, ff, g)
    else:
        def force(pos, vel, ref, mass_kg, g=WORLD_GRAVITY_M_S2):
            return se3_force(pos, vel, ref, se3, mass_kg, g)
    return force


def controller_bounds(name, gains: Gains = CASE1, ff: FeedForward = DEFAULT_FEEDFORWARD) -> dict:
    """``omega_bound_rad_s`` and ``torque_bound_nm`` as proven (Theorem 2, or its extension
    in ``feedforward``), or None for SE(3), which proves none."""
    name = ControllerName.parse(name)
    if name is ControllerName.REACTIVE:
        return {"omega_bound_rad_s": gains.omega_bound_rad_s, "torque_bound_nm": gains.torque_bound_nm}
    if name is ControllerName.REACTIVE_FF:
        return {"omega_bound_rad_s": ff.omega_bound_rad_s(gains), "torque_bound_nm": ff.torque_bound_nm(gains)}
    return {"omega_bound_rad_s": None, "torque_bound_nm": None}


def law_from_state(law: Law, x, ref, mass_kg: float, g: float = WORLD_GRAVITY_M_S2, xp=SCALAR) -> ControlOutput:
    """``law`` on a state laid out as ``px py pz qw qx qy qz vx vy vz wx wy wz``."""
    return law(x[0:3], x[7:10], x[3:7], x[10:13], ref, mass_kg, g, xp)

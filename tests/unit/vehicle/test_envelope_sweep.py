"""The flight envelope in closed loop: from random states (climbing or falling at up to 15 m/s,
tilted up to 60°, turning at up to 3 rad/s) each mode is entered with each controller, on the
in-process plant. After a short transient the tilt stays within ``MPC_TILTMAX_AIR`` (a small
overshoot allowed), and the vehicle never climbs above the apex of its climb braked by gravity
against the envelope's least thrust (``MPC_THR_MIN``: 0.12 of full thrust, so the braking is
g - T_min/m = 7.5 m/s², not g), started after the motors' response (``RESPONSE_S``)."""
from __future__ import annotations

import math
import random

import pytest
from _autopilot_rig import Rig

from mavreact.control.envelope import tilt_rad
from mavreact.control.law import WORLD_GRAVITY_M_S2
from mavreact.protocol.modes import FlightMode
from sitl.quaternion import from_euler

START_ALT_M = 80.0
TRANSIENT_S = 2.0
FLIGHT_S = 7.0
TILT_OVERSHOOT_DEG = 5.0
APEX_MARGIN_M = 1.0  # a set-point at the start altitude may be overshot a little
RESPONSE_S = 0.15  # the rotors' spin-down (30 ms time constant) and the attitude's first turn
SEED = 25
STATES_PER_CASE = 4


def _random_state(rng: random.Random, hover_rad_s: float) -> tuple:
    vz = rng.choice((-1.0, 1.0)) * rng.uniform(5.0, 15.0)
    heading = rng.uniform(-math.pi, math.pi)
    vh = rng.uniform(0.0, 10.0)
    tilt = rng.uniform(0.0, math.radians(60.0))
    axis = rng.uniform(-math.pi, math.pi)
    q = from_euler(tilt * math.cos(axis), tilt * math.sin(axis), rng.uniform(-math.pi, math.pi))
    w = [rng.gauss(0.0, 1.0) for _ in range(3)]
    n = math.sqrt(sum(c * c for c in w)) or 1.0
    rate = rng.uniform(0.0, 3.0)
    omega = tuple(rate * c / n for c in w)
    vel = (vh * math.cos(heading), vh * math.sin(heading), vz)
    return (0.0, 0.0, -START_ALT_M) + tuple(q) + vel + omega + (hover_rad_s,) * 4


def _enter(rig: Rig, mode: FlightMode) -> None:
    ap = rig.ap
    ap.state = rig.state()
    ap.home_ned_m = (0.0, 0.0, 0.0)
    ap.take_over_in_air()
    if mode is FlightMode.LAND:
        ap.land()
    elif mode is FlightMode.RETURN:
        ap.return_to_launch()
    elif mode is FlightMode.OFFBOARD:
        ap.offboard_setpoint((0.0, 0.0, -START_ALT_M), None, None, None, 0.0)
        ap.offboard_persistent = True
        ap.set_mode(FlightMode.OFFBOARD, 0.0)
    elif mode is FlightMode.ORBIT:
        assert ap.enter_mode_plan(FlightMode.ORBIT, 0.0)[1] == ""
    assert ap.mode is mode


MODES = (FlightMode.HOLD, FlightMode.LAND, FlightMode.RETURN, FlightMode.OFFBOARD, FlightMode.ORBIT)


@pytest.mark.parametrize("controller", (0, 1, 2), ids=("reactive", "reactive-ff", "se3"))
@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name.lower())
def test_that_every_mode_entered_from_a_wild_state_keeps_the_envelope(mode, controller):
    rng = random.Random(f"{SEED}-{mode.name}-{controller}")
    hover_rad_s = 0.0
    for n in range(STATES_PER_CASE):
        rig = Rig()
        rig.params.set("RCT_CTRL", controller)
        hover_rad_s = math.sqrt(rig.params.mass_kg * WORLD_GRAVITY_M_S2 / (4 * rig.params.mixer_geometry.thrust_coefficient_n_per_rad_s2))
        rig.x = _random_state(rng, hover_rad_s)
        rig.k = 1
        x0 = rig.x
        _enter(rig, mode)
        env, m = rig.params.envelope, rig.params.mass_kg
        climb = max(0.0, -x0[9])
        braking = WORLD_GRAVITY_M_S2 - env.thrust_min_n / m
        apex_m = START_ALT_M + climb * RESPONSE_S + climb * climb / (2.0 * braking) + APEX_MARGIN_M
        limit_deg = math.degrees(env.tilt_max_rad) + TILT_OVERSHOOT_DEG
        worst_tilt, top = 0.0, 0.0
        for k in range(int(FLIGHT_S * 50)):
            rig.run(0.02)
            top = max(top, -rig.x[2])
            if k * 0.02 >= TRANSIENT_S:
                worst_tilt = max(worst_tilt, math.degrees(tilt_rad(rig.x[3:7])))
        case = f"state {n}: v=({x0[7]:.1f}, {x0[8]:.1f}, {x0[9]:.1f}) m/s, tilt {math.degrees(tilt_rad(x0[3:7])):.0f} deg"
        assert rig.ap.armed, case
        assert worst_tilt <= limit_deg, f"{case}: tilt {worst_tilt:.1f} deg after {TRANSIENT_S} s"
        assert top <= apex_m, f"{case}: climbed to {top:.1f} m, apex {apex_m:.1f} m"
        assert -rig.x[2] > 5.0, f"{case}: fell to {-rig.x[2]:.1f} m"

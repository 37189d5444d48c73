"""Where the vehicle turns what the mode asks for into thrust and torque, inside the flight
envelope (``mavreact.control.envelope``), for every controller and every mode.

A ``Reference`` goes to the controller ``RCT_CTRL`` selects, its acceleration first shifted so
that the controller's force stays within ``MPC_TILTMAX_AIR`` and [``MPC_THR_MIN``,
``MPC_THR_MAX``] (unchanged inside: the paper's law as published). An ``AttitudeTarget``
(offboard attitude, the stick modes) goes to the law's attitude part with its tilt clipped to
``MPC_TILTMAX_AIR``.
"""
from __future__ import annotations

from mavreact.control.attitude import AttitudeTarget, attitude_control
from mavreact.control.envelope import limit_attitude, limit_reference


def enveloped_reference(state, ref, params):
    """``ref`` as the controller will fly it: within the envelope (``ref`` itself inside)."""
    ctrl = params.controller
    f = ctrl.force(state.pos_ned_m, state.vel_ned_m_s, ref, params.mass_kg)
    return limit_reference(ref, f, params.envelope, params.mass_kg)


def enveloped_attitude(target: AttitudeTarget, params) -> AttitudeTarget:
    """``target`` with its attitude's tilt within ``MPC_TILTMAX_AIR`` (itself when within)."""
    if target.q_d is None:
        return target
    q = limit_attitude(target.q_d, params.envelope.tilt_max_rad)
    return target if q is target.q_d else target._replace(q_d=q)


def controls(state, ref, attitude, params):
    """Thrust (N) and body torque (N m) for a ``Reference`` (``ref``) or an ``AttitudeTarget``
    (``attitude``), inside the envelope."""
    if attitude is not None:
        return attitude_control(state.q, state.omega_b_rad_s, enveloped_attitude(attitude, params), params.gains)
    ctrl = params.controller
    mass_kg = params.mass_kg
    pos, vel = state.pos_ned_m, state.vel_ned_m_s
    f = ctrl.force(pos, vel, ref, mass_kg)
    limited = limit_reference(ref, f, params.envelope, mass_kg)  # enveloped_reference's, its force kept
    if limited is not ref:
        return ctrl.limited_law(pos, vel, state.q, state.omega_b_rad_s, limited, mass_kg)
    of_force = ctrl.of_force
    if of_force is not None:  # the law of the force just computed: the same numbers, one force less
        return of_force(f, state.q, state.omega_b_rad_s, ref)
    return ctrl.law(pos, vel, state.q, state.omega_b_rad_s, ref, mass_kg)

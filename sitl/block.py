"""The ``motors`` RK4 of ``sitl.fastpath`` over a block of vehicles: one numpy step for all.

``motors_substep_block(X, C, P, dt_s)`` advances every column of ``X`` (shape (17, n), the
state layout of ``sitl.model``, one vehicle per column) by one physics step of ``dt_s`` holding
the clipped rotor commands ``C`` (4, n), with the plant numbers ``P`` of each vehicle
(``BlockParams``). Per element it performs the floating-point operations of
``fastpath.motors_steps(x, ..., n_steps=1)`` in the same order: ``+ - * /`` and ``sqrt`` are
correctly rounded in numpy as in Python, components that share the same expression go through
one array operation (their rows stacked), a subtraction ``a - b c`` becomes ``a + (-b) c``
(negation is exact, so the sum is the same number) and ``min``/``max`` become ``np.where`` with
Python's comparison, so that a signed zero or a tie comes out as Python's does. The results are
bit-identical to the scalar path (``tests/unit/sitl/test_block.py`` checks it over random states
and controls for many steps); nothing transcendental is involved.

A numpy call costs about a microsecond whatever the block's size (a block step of 4 physics
steps about 0.5 ms), the scalar fast path about 25 µs per vehicle: the block pays from about
twenty vehicles up (``--block-min``, default 24; measured with ``tests/tools/sim_fleet_cpu.py``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .air import in_air_derivative
from .model import PlantParams

# Rows of the state: p 0-2, q 3-6 (w x y z), v 7-9, w 10-12, s 13-16.
# One gather of the stage state gives every product the derivative needs:
#   rows 0-11  the quaternion factors of q̇ = q ⊗ ω (w-row terms 0-3, then 4-7, then 8-11),
#   rows 12-23 the rate factors beside them,
#   rows 24-29 the rates of the gyroscopic term (w_y w_z, w_z w_x, w_x w_y).
_QW, _QX, _QY, _QZ, _WX, _WY, _WZ = 3, 4, 5, 6, 10, 11, 12
_GATHER = np.array([
    _QX, _QW, _QW, _QW, _QY, _QY, _QZ, _QX, _QZ, _QZ, _QX, _QY,
    _WX, _WX, _WY, _WZ, _WY, _WZ, _WX, _WY, _WZ, _WY, _WZ, _WX,
    _WY, _WZ, _WX, _WZ, _WX, _WY,
])
# -q_x w_x and -q_y w_y of the w row: the negated factor makes ``a - b`` an exact ``a + (-b)``
_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])[:, None]
_SIGN_VY = np.array([1.0, -1.0])[:, None]  # a_vy = a2 (q_y q_z + (-q_w q_x))


class BlockParams(NamedTuple):
    """The plant numbers of a block's vehicles as arrays over the vehicle axis (shape (n,),
    or (3, n) for the inertia rows), the derived ones computed as ``fastpath`` computes them."""

    mass: np.ndarray
    g: np.ndarray
    ct: np.ndarray
    cq: np.ndarray
    act: np.ndarray  # arm * c_t
    k: np.ndarray  # 1 / tau_m
    s_min: np.ndarray
    s_max: np.ndarray
    j_cross: np.ndarray  # (3, n): jz - jy, jx - jz, jy - jx
    j: np.ndarray  # (3, n): jx, jy, jz

    @classmethod
    def of(cls, params: list[PlantParams]) -> BlockParams:
        a = np.array(params, dtype=np.float64).T  # rows in PlantParams' field order
        mass, g, jx, jy, jz, ct, cq, arm, s_min, s_max, tau_m = a
        return cls(mass, g, ct, cq, arm * ct, 1.0 / tau_m, s_min, s_max,
                   np.stack((jz - jy, jx - jz, jy - jx)), np.stack((jx, jy, jz)))


def clip_commands(u: np.ndarray, p: BlockParams) -> np.ndarray:
    """``min(max(u * s_max, s_min), s_max)`` per element, as Python's ``min``/``max`` pick."""
    lo, hi = p.s_min, p.s_max
    c = u * hi
    c = np.where(lo > c, lo, c)  # max(c, lo): lo only if lo > c
    return np.where(hi < c, hi, c)  # min(c, hi): hi only if hi < c


def _derivative(y: np.ndarray, c: np.ndarray, p: BlockParams, out: np.ndarray) -> None:
    """``out[3:17]`` = the derivative of the attitude, velocity, rates and rotor speeds at the
    stage state ``y`` (the position's derivative is ``y[7:10]`` itself)."""
    sq = y[13:17] * y[13:17]
    tot = sq[0] + sq[1]
    tot += sq[2]
    tot += sq[3]
    a = p.ct * tot
    a /= p.mass
    a2 = -2.0 * a
    torque = np.empty_like(out[10:13])
    np.subtract(sq[1::-1], sq[3:1:-1], out=torque[0:2])  # q2 - q4, q1 - q3
    torque[0:2] *= p.act
    t = sq[0] - sq[1]
    t += sq[2]
    t -= sq[3]
    np.multiply(p.cq, t, out=torque[2])
    gat = y[_GATHER]
    f = gat[0:12] * _SIGN
    f *= gat[12:24]
    qd = f[0:4] + f[4:8]
    np.subtract(qd, f[8:12], out=out[3:7])
    gyro = p.j_cross * gat[24:27]
    gyro *= gat[27:30]
    np.subtract(torque, gyro, out=out[10:13])
    out[10:13] /= p.j
    q = y[3:7]
    r = q[1:3] * q[3]  # q_x q_z, q_y q_z
    b = q[0] * q[2:0:-1]  # q_w q_y, q_w q_x
    b *= _SIGN_VY
    r += b
    np.multiply(a2, r, out=out[7:9])
    h = q[1:3] * q[1:3]
    s = h[0] + h[1]
    s *= 2.0
    s = 1.0 - s
    s *= a
    np.subtract(p.g, s, out=out[9])
    np.subtract(c, y[13:17], out=out[13:17])
    out[13:17] *= p.k


def motors_substep_block(x: np.ndarray, c: np.ndarray, p: BlockParams, dt_s: float) -> np.ndarray:
    """One RK4 step of ``dt_s`` of every column of ``x`` (17, n) holding the clipped commands
    ``c`` (4, n), then the attitude renormalised and the ground's contact; a new array."""
    h2 = 0.5 * dt_s
    h6 = dt_s / 6.0
    h4, h12 = 0.5 * h2, 0.5 * h6
    step_half = np.array([h4] * 4 + [h2] * 10)[:, None]  # rows 3-16 of a half step
    step_full = np.array([h2] * 4 + [dt_s] * 10)[:, None]
    combine = np.array([h6] * 3 + [h12] * 4 + [h6] * 10)[:, None]
    k1, k2, k3, k4 = (np.empty_like(x) for _ in range(4))
    _derivative(x, c, p, k1)
    k1[0:3] = x[7:10]
    y = np.empty_like(x)
    np.multiply(step_half, k1[3:17], out=y[3:17])
    y[3:17] += x[3:17]
    _derivative(y, c, p, k2)
    k2[0:3] = y[7:10]
    np.multiply(step_half, k2[3:17], out=y[3:17])
    y[3:17] += x[3:17]
    _derivative(y, c, p, k3)
    k3[0:3] = y[7:10]
    np.multiply(step_full, k3[3:17], out=y[3:17])
    y[3:17] += x[3:17]
    _derivative(y, c, p, k4)
    k4[0:3] = y[7:10]
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= combine
    xn = x + k2
    q = xn[3:7]
    n2 = q * q
    norm = n2[0] + n2[1]
    norm += n2[2]
    norm += n2[3]
    inv = 1.0 / np.sqrt(norm)
    q *= inv
    _ground(xn)
    return xn


class AirParams(NamedTuple):
    """The numbers ``air.motors_steps_in_air_fast`` takes per vehicle, as arrays (n,); the
    wind is the step's, per vehicle (``Air.advance``, each vehicle's own seeded stream)."""

    wn: np.ndarray
    we: np.ndarray
    wd: np.ndarray
    kd: np.ndarray  # rotor drag / mass
    cxy: np.ndarray  # body drag xy / mass
    cz: np.ndarray  # body drag z / mass

    @classmethod
    def of(cls, winds: list, aeros: list, mass: np.ndarray) -> AirParams:
        w = np.array(winds, dtype=np.float64).T
        d = np.array([(a.rotor_drag_coefficient_kg_per_rad, a.body_drag_xy_kg_per_m, a.body_drag_z_kg_per_m)
                      for a in aeros], dtype=np.float64).T
        return cls(w[0], w[1], w[2], d[0] / mass, d[1] / mass, d[2] / mass)


def motors_substep_in_air_block(x: np.ndarray, c: np.ndarray, p: BlockParams, air: AirParams,
                                dt_s: float) -> np.ndarray:
    """``air.motors_steps_in_air_fast(..., n_steps=1)`` of every column of ``x`` (17, n): its
    expressions written over arrays (the same operations in the same order per element), the
    state a new array."""
    sqrt = np.sqrt
    f = in_air_derivative(p.mass, p.g, p.ct, p.cq, p.act, p.k, p.j, p.j_cross, c, (air.wn, air.we, air.wd),
                          air.kd, air.cxy, air.cz, sqrt)


    h2, h6 = 0.5 * dt_s, dt_s / 6.0
    s0 = list(x)
    d1 = f(*s0[3:])
    y = [a + h2 * b for a, b in zip(s0, d1)]
    d2 = f(*y[3:])
    y = [a + h2 * b for a, b in zip(s0, d2)]
    d3 = f(*y[3:])
    y = [a + dt_s * b for a, b in zip(s0, d3)]
    d4 = f(*y[3:])
    xn = np.array([a + h6 * (b + 2.0 * (cc + d) + e) for a, b, cc, d, e in zip(s0, d1, d2, d3, d4)])
    q = xn[3:7]
    inv = 1.0 / sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q *= inv
    _ground(xn)
    return xn


def _ground(xn: np.ndarray) -> None:
    """``ground_contact`` of every column: below the ground, on it, at rest but for a climb."""
    down = xn[2] > 0.0
    if down.any():
        xn[2] = np.where(down, 0.0, xn[2])
        xn[9] = np.where(down & (xn[9] > 0.0), 0.0, xn[9])  # min(vz, 0.0): 0.0 only if 0.0 < vz
        rows = [7, 8, 10, 11, 12]
        xn[rows] = np.where(down, 0.0, xn[rows])


class BlockStepper:
    """Answers the controls of several vehicles (``sitl.exchange.Exchange``) in one step: each
    vehicle's own part of the step (its controls, faults, gripper, canopy, then its rig, impact
    check, truth log and frames) stays its own; the physics of those whose step has the block's
    form (``Exchange.block_form``: still air, or moving air) runs as one
    ``motors_substep_block`` (``motors_substep_in_air_block``) per physics step when at least
    ``block_min`` of them share the form and a step size, else vehicle by vehicle."""

    def __init__(self, block_min: int) -> None:
        self.block_min = block_min
        self._params_of: list = []  # the PlantParams objects the cached BlockParams were made of
        self._params: BlockParams | None = None
        self.block_steps = 0  # vehicle steps flown in a block (for the tests and the bench)

    def answer(self, exchanges: list, controls: list) -> None:
        """Step each of ``exchanges`` with its ``controls``, which must answer its current state."""
        groups: dict = {}
        for ex, c in zip(exchanges, controls):
            x_before = ex.begin_step(c)
            form = ex.block_form
            if form is not None:
                groups.setdefault((form, ex.dt_s, ex.sub_us, ex.substeps), []).append((ex, x_before))
            else:
                ex.physics()
                ex.end_step(x_before)
        for (form, *_), group in groups.items():
            if len(group) >= self.block_min:
                self._physics([ex for ex, _ in group], form == "air")
                self.block_steps += len(group)
            else:
                for ex, _ in group:
                    ex.physics()
            for ex, x_before in group:
                ex.end_step(x_before)

    def _block_params(self, exchanges: list) -> BlockParams:
        params = [ex.params for ex in exchanges]
        cached = self._params_of
        if len(cached) != len(params) or any(a is not b for a, b in zip(cached, params)):
            self._params_of, self._params = params, BlockParams.of(params)
        return self._params

    def _physics(self, exchanges: list, in_air: bool) -> None:
        p = self._block_params(exchanges)
        x = np.array([ex.x for ex in exchanges], dtype=np.float64).T.copy()
        c = clip_commands(np.array([ex.last_controls for ex in exchanges], dtype=np.float64).T, p)
        first = exchanges[0]
        dt_s, sub_us = first.dt_s, first.sub_us
        air = None
        if in_air:  # each vehicle's air over the step, from its own seeded stream, as alone
            winds = [ex.air.advance(ex.time_usec * 1e-6, ex.x, ex.period_us * 1e-6) for ex in exchanges]
            air = AirParams.of(winds, [ex.air.aero for ex in exchanges], p.mass)
        logged = [(j, ex) for j, ex in enumerate(exchanges) if ex.truth is not None]
        for k in range(1, first.substeps + 1):
            if air is None:
                x = motors_substep_block(x, c, p, dt_s)
            else:
                x = motors_substep_in_air_block(x, c, p, air, dt_s)
            for j, ex in logged:  # the truth log's rows fall between physics steps, as alone
                t_us = ex.time_usec + k * sub_us
                if t_us >= ex.next_truth_us:
                    ex.x = tuple(x[:, j].tolist())
                    ex.log_truth(t_us)
        for ex, row in zip(exchanges, x.T.tolist()):
            ex.x = tuple(row)

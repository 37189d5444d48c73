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

A numpy call on a few dozen numbers costs its overhead (about 0.6 µs here) whatever the block's
size, so the still-air step makes as few as it can: every product of the derivative is one row
of one gathered, signed ``L * R`` (27 calls per derivative), and the buffers and their views are
made once per block size (``_Workspace``). A block step of 4 physics steps costs about 0.43 ms
(0.64 ms before), the scalar fast path about 21 µs per vehicle: the block pays from about twenty
vehicles up (``--block-min``, default 20; measured in one process, alternating the two, with
``tests/tools/sim_fleet_cpu.py`` for the whole simulator).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .air import in_air_derivative
from .model import PlantParams

# Rows of the state: p 0-2, q 3-6 (w x y z), v 7-9, w 10-12, s 13-16.
_QW, _QX, _QY, _QZ, _WX, _WY, _WZ = 3, 4, 5, 6, 10, 11, 12
_S1, _S2, _S3, _S4 = 13, 14, 15, 16
# Every product the derivative needs is one row of L * R, with L and R gathered from the stage
# state in one ``take`` and L's rows signed first (``(-a) b`` is exactly ``-(a b)``, ``a 1.0``
# exactly ``a``, so each product is the number the scalar path forms):
#   0-11   q̇ = q ⊗ ω: the w-row terms 0-3, then 4-7, then 8-11 (rows 0-3 + 4-7 - 8-11),
#   12-19  the rotor speeds squared, then squared with signs + - + - (summed: thrust, yaw torque),
#   20-21  q_x², q_y² (the vertical acceleration), 22-23 q_x q_z, q_y q_z and 24-25 q_w q_y,
#          -q_w q_x (the horizontal ones: rows 22-23 + 24-25),
#   26-28  w_y, w_z, w_x beside w_z, w_x, w_y (the gyroscopic term, (J_cross w_a) w_b: not from P).
_L = [_QX, _QW, _QW, _QW, _QY, _QY, _QZ, _QX, _QZ, _QZ, _QX, _QY,
      _S1, _S2, _S3, _S4, _S1, _S2, _S3, _S4, _QX, _QY, _QX, _QY, _QW, _QW, _WY, _WZ, _WX]
_R = [_WX, _WX, _WY, _WZ, _WY, _WZ, _WX, _WY, _WZ, _WY, _WZ, _WX,
      _S1, _S2, _S3, _S4, _S1, _S2, _S3, _S4, _QX, _QY, _QZ, _QZ, _QY, _QX, _WZ, _WX, _WY]
_NP = len(_L)
_GATHER = np.array(_L + _R)
_SIGN = np.array([-1.0, 1.0, 1.0, 1.0, -1.0] + [1.0] * 11 + [1.0, -1.0, 1.0, -1.0]
                 + [1.0] * 5 + [-1.0] + [1.0] * 3)[:, None]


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
    ctq: np.ndarray  # (2, n): ct, cq

    @classmethod
    def of(cls, params: list[PlantParams]) -> BlockParams:
        a = np.array(params, dtype=np.float64).T  # rows in PlantParams' field order
        mass, g, jx, jy, jz, ct, cq, arm, s_min, s_max, tau_m = a
        return cls(mass, g, ct, cq, arm * ct, 1.0 / tau_m, s_min, s_max,
                   np.stack((jz - jy, jx - jz, jy - jx)), np.stack((jx, jy, jz)), np.stack((ct, cq)))


def clip_commands(u: np.ndarray, p: BlockParams) -> np.ndarray:
    """``min(max(u * s_max, s_min), s_max)`` per element, as Python's ``min``/``max`` pick."""
    lo, hi = p.s_min, p.s_max
    c = u * hi
    c = np.where(lo > c, lo, c)  # max(c, lo): lo only if lo > c
    return np.where(hi < c, hi, c)  # min(c, hi): hi only if hi < c


class _Workspace:
    """The buffers of a block step of ``n`` vehicles and their views, made once per size: a numpy
    call on a few dozen numbers costs its overhead, so the step makes no array it can reuse."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.lr = np.empty((2 * _NP, n))
        self.l, self.r = self.lr[:_NP], self.lr[_NP:]
        self.p = np.empty((_NP, n))
        p = self.p
        self.f0, self.f1, self.f2 = p[0:4], p[4:8], p[8:12]
        sq_pair = p[12:20].reshape(2, 4, n)  # squares, signed squares: summed in order
        self.sq0, self.sq1, self.sq2, self.sq3 = (sq_pair[:, i] for i in range(4))
        self.sq_a, self.sq_b = p[13:11:-1], p[15:13:-1]  # (q2, q1), (q4, q3): torques x, y (views)
        self.h0, self.h1 = p[20], p[21]
        self.rr, self.bb = p[22:24], p[24:26]
        self.wa, self.wb = self.l[26:29], self.r[26:29]
        self.tt = np.empty((2, n))  # thrust sum, yaw sum
        self.w = np.empty((4, n))  # ct * thrust sum, torque x, y, cq * yaw sum
        self.w03, self.w12, self.torque = self.w[0::3], self.w[1:3], self.w[1:4]
        self.a = np.empty(n)
        self.a2 = np.empty(n)
        self.s = np.empty(n)
        self.gyro = np.empty((3, n))
        self.r2 = np.empty((2, n))
        self.qd = np.empty((4, n))
        self.k = [np.empty((17, n)) for _ in range(4)]
        self.k_pos = [k[0:3] for k in self.k]  # the position rows of each stage's derivative
        self.k_rest = [k[3:17] for k in self.k]
        self.y = np.empty((17, n))
        self.y_rest, self.y_vel = self.y[3:17], self.y[7:10]
        self.n2 = np.empty((4, n))
        self.n2_rows = tuple(self.n2)
        self.norm = np.empty(n)


_WORKSPACES: dict = {}


def _workspace(n: int) -> _Workspace:
    ws = _WORKSPACES.get(n)
    if ws is None:
        ws = _WORKSPACES[n] = _Workspace(n)
    return ws


def _derivative(y: np.ndarray, c: np.ndarray, p: BlockParams, out: np.ndarray, ws: _Workspace) -> None:
    """``out[3:17]`` = the derivative of the attitude, velocity, rates and rotor speeds at the
    stage state ``y`` (the position's derivative is ``y[7:10]`` itself)."""
    mul, add, sub = np.multiply, np.add, np.subtract
    np.take(y, _GATHER, axis=0, out=ws.lr)
    ws.l *= _SIGN
    mul(ws.l, ws.r, out=ws.p)
    add(ws.f0, ws.f1, out=ws.qd)
    sub(ws.qd, ws.f2, out=out[3:7])  # q̇ (halved: the ½ is in the step sizes)
    tt = ws.tt  # ((s1² + s2²) + s3²) + s4², ((s1² - s2²) + s3²) - s4², in that order
    add(ws.sq0, ws.sq1, out=tt)  # (a reduce would not promise the order)
    tt += ws.sq2
    tt += ws.sq3
    mul(p.ctq, ws.tt, out=ws.w03)
    a = ws.a
    np.divide(ws.w[0], p.mass, out=a)
    sub(ws.sq_a, ws.sq_b, out=ws.w12)  # q2 - q4, q1 - q3
    ws.w12 *= p.act
    gyro = ws.gyro
    mul(p.j_cross, ws.wa, out=gyro)
    gyro *= ws.wb
    rates = out[10:13]
    sub(ws.torque, gyro, out=rates)
    rates /= p.j
    mul(-2.0, a, out=ws.a2)
    add(ws.rr, ws.bb, out=ws.r2)
    mul(ws.a2, ws.r2, out=out[7:9])
    s = ws.s
    add(ws.h0, ws.h1, out=s)
    s *= 2.0
    sub(1.0, s, out=s)
    s *= a
    sub(p.g, s, out=out[9])
    motors = out[13:17]
    sub(c, y[13:17], out=motors)
    motors *= p.k


def motors_substep_block(x: np.ndarray, c: np.ndarray, p: BlockParams, dt_s: float) -> np.ndarray:
    """One RK4 step of ``dt_s`` of every column of ``x`` (17, n) holding the clipped commands
    ``c`` (4, n), then the attitude renormalised and the ground's contact; a new array."""
    ws = _workspace(x.shape[1])
    steps = _STEPS.get(dt_s)
    if steps is None:
        h2 = 0.5 * dt_s
        h6 = dt_s / 6.0
        h4, h12 = 0.5 * h2, 0.5 * h6
        steps = _STEPS[dt_s] = (np.array([h4] * 4 + [h2] * 10)[:, None],  # rows 3-16 of a half step
                                np.array([h2] * 4 + [dt_s] * 10)[:, None],
                                np.array([h6] * 3 + [h12] * 4 + [h6] * 10)[:, None])
    step_half, step_full, combine = steps
    k1, k2, k3, k4 = ws.k
    (k1p, k2p, k3p, k4p), (k1r, k2r, k3r, _) = ws.k_pos, ws.k_rest
    y, y3, yv = ws.y, ws.y_rest, ws.y_vel
    x3 = x[3:17]
    mul = np.multiply
    _derivative(x, c, p, k1, ws)
    k1p[...] = x[7:10]
    mul(step_half, k1r, out=y3)
    y3 += x3
    _derivative(y, c, p, k2, ws)
    k2p[...] = yv
    mul(step_half, k2r, out=y3)
    y3 += x3
    _derivative(y, c, p, k3, ws)
    k3p[...] = yv
    mul(step_full, k3r, out=y3)
    y3 += x3
    _derivative(y, c, p, k4, ws)
    k4p[...] = yv
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= combine
    xn = x + k2
    q = xn[3:7]
    n2 = ws.n2
    mul(q, q, out=n2)
    norm = ws.norm
    w2, x2, y2, z2 = ws.n2_rows
    np.add(w2, x2, out=norm)  # ((w² + x²) + y²) + z², in order
    norm += y2
    norm += z2
    np.sqrt(norm, out=norm)
    np.divide(1.0, norm, out=norm)
    q *= norm
    _ground(xn)
    return xn


_STEPS: dict = {}  # dt -> the step-size columns of a half step, a full step and the combination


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
    ``block_min`` of them share the form and a step size, else vehicle by vehicle.
    ``compiled_still``: the vehicles' still-air physics is compiled (``sitl.compiled``, about 3 µs
    a vehicle-step), so those steps go vehicle by vehicle at any block size."""

    def __init__(self, block_min: int, compiled_still: bool = False) -> None:
        self.block_min = block_min
        # the still-air physics is compiled (``sitl.compiled``): vehicle by vehicle beats any numpy block
        self.compiled_still = compiled_still
        self._params_of: list = []  # the PlantParams objects the cached BlockParams were made of
        self._params: BlockParams | None = None
        self.block_steps = 0  # vehicle steps flown in a block (for the tests and the bench)
        self.compiled_steps = 0  # vehicle steps of the compiled still-air physics

    def answer(self, exchanges: list, controls: list) -> None:
        """Step each of ``exchanges`` with its ``controls``, which must answer its current state."""
        groups: dict = {}
        for ex, c in zip(exchanges, controls):
            x_before = ex.begin_step(c)
            form = ex.block_form
            if form == "still" and self.compiled_still:
                form = None
                self.compiled_steps += 1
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

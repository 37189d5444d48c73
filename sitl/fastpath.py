"""A hand-flattened RK4 step of the 17-state ``motors`` model, for the simulator's hot loop.

It computes what ``Simulator(actuators='motors').step(u, n)`` computes (``rk4_step`` of
``model.motors_derivative``, then ``renormalize_quaternion`` and ``ground_contact``) with the
same floating-point operations in the same order, except for scalings by powers of two moved
between factors (exact in binary floating point), so today the results are bit-identical. It
works on local variables: no closures, no generator expressions, no per-stage tuples; the
rotor commands are clipped once per call since they are held over the step. A unit test
checks it against the generic path to 1e-12 per step. About 3x faster than the generic path.

State layout (``sitl.model``): ``px py pz qw qx qy qz vx vy vz wx wy wz s1 s2 s3 s4``.
"""
from __future__ import annotations

import math

from .model import PlantParams


def motors_steps(x, u1: float, u2: float, u3: float, u4: float, p: PlantParams, dt_s: float,
                 n_steps: int = 1, ground: bool = True) -> tuple:
    """Advance the 17-state motors model ``n_steps`` RK4 steps of ``dt_s`` holding ``u1..u4``.

    ``u_i`` are normalised rotor commands (the caller guarantees finite values; they are
    clipped here to the rotor speed limits after scaling by ``s_max``). Returns the new state.
    """
    px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4 = x
    mass, g, jx, jy, jz, ct, cq, arm = p.mass, p.g, p.jx, p.jy, p.jz, p.c_t, p.c_q, p.arm
    lo, hi = p.s_min, p.s_max
    # min(max(u hi, lo), hi) written as Python evaluates it (a NaN, a tie of signed zeros come out
    # the same), so that ``sitl.compiled`` compiles the same numbers
    c1, c2, c3, c4 = u1 * hi, u2 * hi, u3 * hi, u4 * hi
    c1 = lo if lo > c1 else c1
    c2 = lo if lo > c2 else c2
    c3 = lo if lo > c3 else c3
    c4 = lo if lo > c4 else c4
    c1 = hi if hi < c1 else c1
    c2 = hi if hi < c2 else c2
    c3 = hi if hi < c3 else c3
    c4 = hi if hi < c4 else c4
    k = 1.0 / p.tau_m
    act = arm * ct
    jzy, jxz, jyx = jz - jy, jx - jz, jy - jx
    h2 = 0.5 * dt_s
    h6 = dt_s / 6.0
    # q̇ = ½ q ⊗ ω: the ½ is folded into the step sizes below; scaling by a power of two is
    # exact, so the result is bit-identical to the generic path.
    h4, h12 = 0.5 * h2, 0.5 * h6
    sqrt = math.sqrt
    for _ in range(n_steps):
        # ---- stage 1: derivative at x -------------------------------------------------
        q1, q2, q3, q4 = s1 * s1, s2 * s2, s3 * s3, s4 * s4
        a = ct * (q1 + q2 + q3 + q4) / mass
        a2 = -2.0 * a  # exact: (-a)(2 r) == (-2a) r bit for bit
        tx = act * (q2 - q4)
        ty = act * (q1 - q3)
        tz = cq * (q1 - q2 + q3 - q4)
        a_vx = a2 * (qx * qz + qw * qy)
        a_vy = a2 * (qy * qz - qw * qx)
        a_vz = g - a * (1.0 - 2.0 * (qx * qx + qy * qy))
        a_qw = (-qx * wx - qy * wy - qz * wz)
        a_qx = (qw * wx + qy * wz - qz * wy)
        a_qy = (qw * wy + qz * wx - qx * wz)
        a_qz = (qw * wz + qx * wy - qy * wx)
        a_wx = (tx - jzy * wy * wz) / jx
        a_wy = (ty - jxz * wz * wx) / jy
        a_wz = (tz - jyx * wx * wy) / jz
        a_s1 = k * (c1 - s1)
        a_s2 = k * (c2 - s2)
        a_s3 = k * (c3 - s3)
        a_s4 = k * (c4 - s4)
        # ---- stage 2: derivative at x + h/2 k1 ----------------------------------------
        Qw = qw + h4 * a_qw
        Qx = qx + h4 * a_qx
        Qy = qy + h4 * a_qy
        Qz = qz + h4 * a_qz
        Vx = vx + h2 * a_vx
        Vy = vy + h2 * a_vy
        Vz = vz + h2 * a_vz
        Wx = wx + h2 * a_wx
        Wy = wy + h2 * a_wy
        Wz = wz + h2 * a_wz
        S1 = s1 + h2 * a_s1
        S2 = s2 + h2 * a_s2
        S3 = s3 + h2 * a_s3
        S4 = s4 + h2 * a_s4
        b_px, b_py, b_pz = Vx, Vy, Vz
        q1, q2, q3, q4 = S1 * S1, S2 * S2, S3 * S3, S4 * S4
        a = ct * (q1 + q2 + q3 + q4) / mass
        a2 = -2.0 * a  # exact: (-a)(2 r) == (-2a) r bit for bit
        tx = act * (q2 - q4)
        ty = act * (q1 - q3)
        tz = cq * (q1 - q2 + q3 - q4)
        b_vx = a2 * (Qx * Qz + Qw * Qy)
        b_vy = a2 * (Qy * Qz - Qw * Qx)
        b_vz = g - a * (1.0 - 2.0 * (Qx * Qx + Qy * Qy))
        b_qw = (-Qx * Wx - Qy * Wy - Qz * Wz)
        b_qx = (Qw * Wx + Qy * Wz - Qz * Wy)
        b_qy = (Qw * Wy + Qz * Wx - Qx * Wz)
        b_qz = (Qw * Wz + Qx * Wy - Qy * Wx)
        b_wx = (tx - jzy * Wy * Wz) / jx
        b_wy = (ty - jxz * Wz * Wx) / jy
        b_wz = (tz - jyx * Wx * Wy) / jz
        b_s1 = k * (c1 - S1)
        b_s2 = k * (c2 - S2)
        b_s3 = k * (c3 - S3)
        b_s4 = k * (c4 - S4)
        # ---- stage 3: derivative at x + h/2 k2 ----------------------------------------
        Qw = qw + h4 * b_qw
        Qx = qx + h4 * b_qx
        Qy = qy + h4 * b_qy
        Qz = qz + h4 * b_qz
        Vx = vx + h2 * b_vx
        Vy = vy + h2 * b_vy
        Vz = vz + h2 * b_vz
        Wx = wx + h2 * b_wx
        Wy = wy + h2 * b_wy
        Wz = wz + h2 * b_wz
        S1 = s1 + h2 * b_s1
        S2 = s2 + h2 * b_s2
        S3 = s3 + h2 * b_s3
        S4 = s4 + h2 * b_s4
        c_px, c_py, c_pz = Vx, Vy, Vz
        q1, q2, q3, q4 = S1 * S1, S2 * S2, S3 * S3, S4 * S4
        a = ct * (q1 + q2 + q3 + q4) / mass
        a2 = -2.0 * a  # exact: (-a)(2 r) == (-2a) r bit for bit
        tx = act * (q2 - q4)
        ty = act * (q1 - q3)
        tz = cq * (q1 - q2 + q3 - q4)
        c_vx = a2 * (Qx * Qz + Qw * Qy)
        c_vy = a2 * (Qy * Qz - Qw * Qx)
        c_vz = g - a * (1.0 - 2.0 * (Qx * Qx + Qy * Qy))
        c_qw = (-Qx * Wx - Qy * Wy - Qz * Wz)
        c_qx = (Qw * Wx + Qy * Wz - Qz * Wy)
        c_qy = (Qw * Wy + Qz * Wx - Qx * Wz)
        c_qz = (Qw * Wz + Qx * Wy - Qy * Wx)
        c_wx = (tx - jzy * Wy * Wz) / jx
        c_wy = (ty - jxz * Wz * Wx) / jy
        c_wz = (tz - jyx * Wx * Wy) / jz
        c_s1 = k * (c1 - S1)
        c_s2 = k * (c2 - S2)
        c_s3 = k * (c3 - S3)
        c_s4 = k * (c4 - S4)
        # ---- stage 4: derivative at x + h k3 ------------------------------------------
        Qw = qw + h2 * c_qw
        Qx = qx + h2 * c_qx
        Qy = qy + h2 * c_qy
        Qz = qz + h2 * c_qz
        Vx = vx + dt_s * c_vx
        Vy = vy + dt_s * c_vy
        Vz = vz + dt_s * c_vz
        Wx = wx + dt_s * c_wx
        Wy = wy + dt_s * c_wy
        Wz = wz + dt_s * c_wz
        S1 = s1 + dt_s * c_s1
        S2 = s2 + dt_s * c_s2
        S3 = s3 + dt_s * c_s3
        S4 = s4 + dt_s * c_s4
        q1, q2, q3, q4 = S1 * S1, S2 * S2, S3 * S3, S4 * S4
        a = ct * (q1 + q2 + q3 + q4) / mass
        a2 = -2.0 * a  # exact: (-a)(2 r) == (-2a) r bit for bit
        tx = act * (q2 - q4)
        ty = act * (q1 - q3)
        tz = cq * (q1 - q2 + q3 - q4)
        # ---- combine: x + h/6 (k1 + 2 (k2 + k3) + k4) -----------------------------------
        px = px + h6 * (vx + 2.0 * (b_px + c_px) + Vx)
        py = py + h6 * (vy + 2.0 * (b_py + c_py) + Vy)
        pz = pz + h6 * (vz + 2.0 * (b_pz + c_pz) + Vz)
        nqw = qw + h12 * (a_qw + 2.0 * (b_qw + c_qw) + (-Qx * Wx - Qy * Wy - Qz * Wz))
        nqx = qx + h12 * (a_qx + 2.0 * (b_qx + c_qx) + (Qw * Wx + Qy * Wz - Qz * Wy))
        nqy = qy + h12 * (a_qy + 2.0 * (b_qy + c_qy) + (Qw * Wy + Qz * Wx - Qx * Wz))
        nqz = qz + h12 * (a_qz + 2.0 * (b_qz + c_qz) + (Qw * Wz + Qx * Wy - Qy * Wx))
        vx = vx + h6 * (a_vx + 2.0 * (b_vx + c_vx) + a2 * (Qx * Qz + Qw * Qy))
        vy = vy + h6 * (a_vy + 2.0 * (b_vy + c_vy) + a2 * (Qy * Qz - Qw * Qx))
        vz = vz + h6 * (a_vz + 2.0 * (b_vz + c_vz) + (g - a * (1.0 - 2.0 * (Qx * Qx + Qy * Qy))))
        wx = wx + h6 * (a_wx + 2.0 * (b_wx + c_wx) + (tx - jzy * Wy * Wz) / jx)
        wy = wy + h6 * (a_wy + 2.0 * (b_wy + c_wy) + (ty - jxz * Wz * Wx) / jy)
        wz = wz + h6 * (a_wz + 2.0 * (b_wz + c_wz) + (tz - jyx * Wx * Wy) / jz)
        s1 = s1 + h6 * (a_s1 + 2.0 * (b_s1 + c_s1) + k * (c1 - S1))
        s2 = s2 + h6 * (a_s2 + 2.0 * (b_s2 + c_s2) + k * (c2 - S2))
        s3 = s3 + h6 * (a_s3 + 2.0 * (b_s3 + c_s3) + k * (c3 - S3))
        s4 = s4 + h6 * (a_s4 + 2.0 * (b_s4 + c_s4) + k * (c4 - S4))
        # ---- renormalise the attitude, then the ground --------------------------------
        inv = 1.0 / sqrt(nqw * nqw + nqx * nqx + nqy * nqy + nqz * nqz)
        qw, qx, qy, qz = nqw * inv, nqx * inv, nqy * inv, nqz * inv
        if ground and pz > 0.0:
            pz = 0.0
            vx = vy = 0.0
            vz = 0.0 if 0.0 < vz else vz  # min(vz, 0.0)
            wx = wy = wz = 0.0
    return (px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4)


def rigid_steps(x, thrust_n: float, tau_x: float, tau_y: float, tau_z: float, p: PlantParams, dt_s: float,
                n_steps: int = 1, ground: bool = True) -> tuple:
    """Advance the 13-state ``ideal`` model ``n_steps`` RK4 steps of ``dt_s`` holding the thrust
    (N) and body torques (N m): what ``rk4_step`` of ``model.rigid_body_derivative`` then
    ``renormalize_quaternion`` and ``ground_contact`` compute, with the same operations in the
    same order (powers of two moved between factors, as in ``motors_steps``): bit-identical.
    """
    px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz = x
    g, jx, jy, jz = p.g, p.jx, p.jy, p.jz
    a = thrust_n / p.mass
    a2 = -2.0 * a  # exact: (-a)(2 r) == (-2a) r bit for bit
    jzy, jxz, jyx = jz - jy, jx - jz, jy - jx
    h2 = 0.5 * dt_s
    h6 = dt_s / 6.0
    h4, h12 = 0.5 * h2, 0.5 * h6  # the ½ of q̇ = ½ q ⊗ ω folded into the steps (exact)
    sqrt = math.sqrt
    for _ in range(n_steps):
        # ---- stage 1 --------------------------------------------------------------------
        a_vx = a2 * (qx * qz + qw * qy)
        a_vy = a2 * (qy * qz - qw * qx)
        a_vz = g - a * (1.0 - 2.0 * (qx * qx + qy * qy))
        a_qw = (-qx * wx - qy * wy - qz * wz)
        a_qx = (qw * wx + qy * wz - qz * wy)
        a_qy = (qw * wy + qz * wx - qx * wz)
        a_qz = (qw * wz + qx * wy - qy * wx)
        a_wx = (tau_x - jzy * wy * wz) / jx
        a_wy = (tau_y - jxz * wz * wx) / jy
        a_wz = (tau_z - jyx * wx * wy) / jz
        # ---- stage 2 --------------------------------------------------------------------
        Qw = qw + h4 * a_qw
        Qx = qx + h4 * a_qx
        Qy = qy + h4 * a_qy
        Qz = qz + h4 * a_qz
        Vx = vx + h2 * a_vx
        Vy = vy + h2 * a_vy
        Vz = vz + h2 * a_vz
        Wx = wx + h2 * a_wx
        Wy = wy + h2 * a_wy
        Wz = wz + h2 * a_wz
        b_px, b_py, b_pz = Vx, Vy, Vz
        b_vx = a2 * (Qx * Qz + Qw * Qy)
        b_vy = a2 * (Qy * Qz - Qw * Qx)
        b_vz = g - a * (1.0 - 2.0 * (Qx * Qx + Qy * Qy))
        b_qw = (-Qx * Wx - Qy * Wy - Qz * Wz)
        b_qx = (Qw * Wx + Qy * Wz - Qz * Wy)
        b_qy = (Qw * Wy + Qz * Wx - Qx * Wz)
        b_qz = (Qw * Wz + Qx * Wy - Qy * Wx)
        b_wx = (tau_x - jzy * Wy * Wz) / jx
        b_wy = (tau_y - jxz * Wz * Wx) / jy
        b_wz = (tau_z - jyx * Wx * Wy) / jz
        # ---- stage 3 --------------------------------------------------------------------
        Qw = qw + h4 * b_qw
        Qx = qx + h4 * b_qx
        Qy = qy + h4 * b_qy
        Qz = qz + h4 * b_qz
        Vx = vx + h2 * b_vx
        Vy = vy + h2 * b_vy
        Vz = vz + h2 * b_vz
        Wx = wx + h2 * b_wx
        Wy = wy + h2 * b_wy
        Wz = wz + h2 * b_wz
        c_px, c_py, c_pz = Vx, Vy, Vz
        c_vx = a2 * (Qx * Qz + Qw * Qy)
        c_vy = a2 * (Qy * Qz - Qw * Qx)
        c_vz = g - a * (1.0 - 2.0 * (Qx * Qx + Qy * Qy))
        c_qw = (-Qx * Wx - Qy * Wy - Qz * Wz)
        c_qx = (Qw * Wx + Qy * Wz - Qz * Wy)
        c_qy = (Qw * Wy + Qz * Wx - Qx * Wz)
        c_qz = (Qw * Wz + Qx * Wy - Qy * Wx)
        c_wx = (tau_x - jzy * Wy * Wz) / jx
        c_wy = (tau_y - jxz * Wz * Wx) / jy
        c_wz = (tau_z - jyx * Wx * Wy) / jz
        # ---- stage 4 --------------------------------------------------------------------
        Qw = qw + h2 * c_qw
        Qx = qx + h2 * c_qx
        Qy = qy + h2 * c_qy
        Qz = qz + h2 * c_qz
        Vx = vx + dt_s * c_vx
        Vy = vy + dt_s * c_vy
        Vz = vz + dt_s * c_vz
        Wx = wx + dt_s * c_wx
        Wy = wy + dt_s * c_wy
        Wz = wz + dt_s * c_wz
        # ---- combine --------------------------------------------------------------------
        px = px + h6 * (vx + 2.0 * (b_px + c_px) + Vx)
        py = py + h6 * (vy + 2.0 * (b_py + c_py) + Vy)
        pz = pz + h6 * (vz + 2.0 * (b_pz + c_pz) + Vz)
        nqw = qw + h12 * (a_qw + 2.0 * (b_qw + c_qw) + (-Qx * Wx - Qy * Wy - Qz * Wz))
        nqx = qx + h12 * (a_qx + 2.0 * (b_qx + c_qx) + (Qw * Wx + Qy * Wz - Qz * Wy))
        nqy = qy + h12 * (a_qy + 2.0 * (b_qy + c_qy) + (Qw * Wy + Qz * Wx - Qx * Wz))
        nqz = qz + h12 * (a_qz + 2.0 * (b_qz + c_qz) + (Qw * Wz + Qx * Wy - Qy * Wx))
        vx = vx + h6 * (a_vx + 2.0 * (b_vx + c_vx) + a2 * (Qx * Qz + Qw * Qy))
        vy = vy + h6 * (a_vy + 2.0 * (b_vy + c_vy) + a2 * (Qy * Qz - Qw * Qx))
        vz = vz + h6 * (a_vz + 2.0 * (b_vz + c_vz) + (g - a * (1.0 - 2.0 * (Qx * Qx + Qy * Qy))))
        wx = wx + h6 * (a_wx + 2.0 * (b_wx + c_wx) + (tau_x - jzy * Wy * Wz) / jx)
        wy = wy + h6 * (a_wy + 2.0 * (b_wy + c_wy) + (tau_y - jxz * Wz * Wx) / jy)
        wz = wz + h6 * (a_wz + 2.0 * (b_wz + c_wz) + (tau_z - jyx * Wx * Wy) / jz)
        inv = 1.0 / sqrt(nqw * nqw + nqx * nqx + nqy * nqy + nqz * nqz)
        qw, qx, qy, qz = nqw * inv, nqx * inv, nqy * inv, nqz * inv
        if ground and pz > 0.0:
            pz = 0.0
            vx = vy = 0.0
            vz = min(vz, 0.0)
            wx = wy = wz = 0.0
    return (px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz)

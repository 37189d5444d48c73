"""The reactive law as pure, array-generic functions.

Eq. (34) (which reduces to (16) for a constant set-point), saturation (19) or (20), the
torque of (21) with the sign that tilts body z towards f̃ (see ``torque``), thrust (31) or
(32), and the case 2 yaw law. Inputs are NED positions/velocities, a body->NED quaternion
and FRD body rates, as MAVLink's ``HIL_STATE_QUATERNION`` carries them.
"""
from __future__ import annotations

from typing import NamedTuple

from sitl.mathops import SCALAR

from .gains import Gains, Saturation, ThrustLaw

# The world's gravity (m/s²): the paper's value (its notes write f_G = m g e3 with g = 9.81), the
# plant's (``gravity_m_s2`` of sitl/airframes). Not the unit 1 g in which an IMU reports
# (``mavreact.protocol.codec.STANDARD_GRAVITY_M_S2``, 9.80665).
WORLD_GRAVITY_M_S2 = 9.81


class Reference(NamedTuple):
    """Desired motion: position (m), velocity (m/s), acceleration (m/s²), jerk (m/s³) and
    snap (m/s⁴), all NED.

    ``heading_ned`` is the desired pointing vector b (its x, y), or None for no yaw
    control; ``yaw_rate_rad_s`` is ω̄_z, the rate at which b turns. The paper's law uses
    position, velocity and acceleration only; jerk and snap are what the feed-forward laws
    (``mavreact.control.feedforward``, ``mavreact.control.se3``) turn into the body rate and
    angular acceleration the reference needs.

    ``integral_force_ned_n`` is the bounded integral term's force (``mavreact.control.integral``,
    off by default: None), which the reactive laws take from f_u before the saturation.
    """

    pos_ned_m: tuple = (0.0, 0.0, 0.0)
    vel_ned_m_s: tuple = (0.0, 0.0, 0.0)
    acc_ned_m_s2: tuple = (0.0, 0.0, 0.0)
    heading_ned: tuple | None = None
    yaw_rate_rad_s: float = 0.0
    jerk_ned_m_s3: tuple = (0.0, 0.0, 0.0)
    snap_ned_m_s4: tuple = (0.0, 0.0, 0.0)
    integral_force_ned_n: tuple | None = None


class ControlOutput(NamedTuple):
    thrust_n: float
    tau_x_nm: float
    tau_y_nm: float
    tau_z_nm: float


def force_vector(pos, vel, ref: Reference, gains: Gains, mass_kg: float, g: float = WORLD_GRAVITY_M_S2) -> tuple:
    """Eq. (34): f_u = f_G − m p̈_d − (1 + k_p k_d) p̃ − (m k_p + k_d) ṽ  (N, NED), minus the
    integral term's force when the reference carries one (``Reference.integral_force_ned_n``)."""
    c1 = 1.0 + gains.k_p * gains.k_d
    c2 = mass_kg * gains.k_p + gains.k_d
    pd, vd, ad = ref.pos_ned_m, ref.vel_ned_m_s, ref.acc_ned_m_s2
    f = (
        -mass_kg * ad[0] - c1 * (pd[0] - pos[0]) - c2 * (vd[0] - vel[0]),
        -mass_kg * ad[1] - c1 * (pd[1] - pos[1]) - c2 * (vd[1] - vel[1]),
        mass_kg * g - mass_kg * ad[2] - c1 * (pd[2] - pos[2]) - c2 * (vd[2] - vel[2]),
    )
    i = ref.integral_force_ned_n
    if i is None:
        return f
    return (f[0] - i[0], f[1] - i[1], f[2] - i[2])


def saturate(f, gains: Gains, xp=SCALAR) -> tuple:
    """Bound the injected force by α.

    ``exp`` is eq. (19): α (1 − e^{−k_f ||f||}) f / sqrt(||f||² + Δ²).
    ``hard`` is eq. (20) read so that its own claim (||f̃|| ≤ α) holds: k_f f while
    k_f ||f|| < α, else α f / sqrt(||f||² + Δ²). As printed, the first branch is f itself,
    whose norm reaches α/k_f = 2α with the case 1 gains.
    """
    fx, fy, fz = f
    n2 = fx * fx + fy * fy + fz * fz
    n = xp.sqrt(n2)
    den = xp.sqrt(n2 + gains.delta * gains.delta)
    if gains.saturation is Saturation.EXP:
        s = gains.alpha * (1.0 - xp.exp(-gains.k_f * n)) / den
    else:
        s = xp.where(gains.k_f * n < gains.alpha, gains.k_f + 0.0 * n, gains.alpha / den)
    return (s * fx, s * fy, s * fz)


def to_body(q, v) -> tuple:
    """``q* ⊗ v ⊗ q``: an NED vector in the body frame (rows of Rᵀ)."""
    w, x, y, z = q
    vx, vy, vz = v
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y + w * z) * vy + 2.0 * (x * z - w * y) * vz,
        2.0 * (x * y - w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z + w * x) * vz,
        2.0 * (x * z + w * y) * vx + 2.0 * (y * z - w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


def torque(f_sat_b, omega_b, gains: Gains) -> tuple:
    """Eq. (21) with its sign corrected: τ = +e3 × f̃_b − k_ω ω  (N m, body).

    ``+e3 × f̃_b`` turns body z towards f̃, which is what the proof and the case 1 text
    (initial torque ≈ [1, −1, 0]) need; the printed ``−e3 ×`` turns it away.
    """
    k = gains.k_omega
    return (-f_sat_b[1] - k * omega_b[0], f_sat_b[0] - k * omega_b[1], -k * omega_b[2])


def yaw_torque(q, omega_z, heading_ned, yaw_rate_rad_s, gains: Gains):
    """Case 2 yaw law, z component: τ_z = k_e b̃_z + k_ω (ω̄_z − ω_z).

    b̃ = proj(q ⊗ e1 ⊗ q*) × proj(b); both vectors are projected on the NED xy-plane
    (not renormalised), so b̃ is vertical and b̃_z = sin(ψ_d − ψ) for a level vehicle. It
    replaces the −k_ω ω_z damping of (21) (adding both would damp yaw twice).
    """
    w, x, y, z = q
    ex = 1.0 - 2.0 * (y * y + z * z)
    ey = 2.0 * (x * y + w * z)
    b_tilde_z = ex * heading_ned[1] - ey * heading_ned[0]
    return gains.k_e * b_tilde_z + gains.k_omega * (yaw_rate_rad_s - omega_z)


def thrust(f_u_n, q, gains: Gains, xp=SCALAR):
    """Eq. (32) ``norm``: ||f_u||; eq. (31) ``proj``: e3ᵀ(q* ⊗ f_u ⊗ q), clipped at 0."""
    fx, fy, fz = f_u_n
    if gains.thrust_law is ThrustLaw.NORM:
        return xp.sqrt(fx * fx + fy * fy + fz * fz)
    w, x, y, z = q
    t = 2.0 * (x * z + w * y) * fx + 2.0 * (y * z - w * x) * fy + (1.0 - 2.0 * (x * x + y * y)) * fz
    return xp.maximum(t, 0.0 * t)


def reactive_control(pos, vel, q, omega_b, ref: Reference, gains: Gains, mass_kg: float,
                     g: float = WORLD_GRAVITY_M_S2, xp=SCALAR) -> ControlOutput:
    """The whole law: thrust (N) and body torque (N m) from the measured state."""
    return reactive_of_force(force_vector(pos, vel, ref, gains, mass_kg, g), q, omega_b, ref, gains, xp)


def reactive_of_force(f_u, q, omega_b, ref: Reference, gains: Gains, xp=SCALAR) -> ControlOutput:
    """``reactive_control`` from its force (34) ``f_u`` (N, NED, ``force_vector``'s) already
    computed: the vehicle's control step has it from the envelope's check (``control_step``)."""
    f_sat_b = to_body(q, saturate(f_u, gains, xp))
    tx, ty, tz = torque(f_sat_b, omega_b, gains)
    if ref.heading_ned is not None:
        tz = yaw_torque(q, omega_b[2], ref.heading_ned, ref.yaw_rate_rad_s, gains)
    return ControlOutput(thrust(f_u, q, gains, xp), tx, ty, tz)


def control_from_state(x, ref: Reference, gains: Gains, mass_kg: float,
                       g: float = WORLD_GRAVITY_M_S2, xp=SCALAR) -> ControlOutput:
    """``reactive_control`` on a state laid out as ``px py pz qw qx qy qz vx vy vz wx wy wz``."""
    return reactive_control(x[0:3], x[7:10], x[3:7], x[10:13], ref, gains, mass_kg, g, xp)

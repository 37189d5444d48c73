"""The air the vehicle flies through: steady wind, discrete gusts, Dryden turbulence, and the
aerodynamic forces of the air-relative velocity (rotor drag, body drag). Pure and seeded.

**Wind.** The air velocity at the vehicle (NED, m/s) is the sum of a steady wind, any number of
discrete "1-cosine" gusts (MIL-F-8785C §3.7.3 / MIL-HDBK-1797 §4.9.3:
``v = (v_m / 2) (1 - cos(2 pi (t - t0) / T))`` over ``t0 <= t <= t0 + T``, a full rise and fall)
and Dryden turbulence.

**Dryden turbulence**, MIL-F-8785C §3.7.2 (the same spectra as MIL-HDBK-1797 §4.9.2, whose form
writes ``2 L`` where 8785C writes ``L`` for the lateral and vertical components). With ``V`` the
speed at which the vehicle crosses the frozen turbulence field and ``Omega = omega / V``, the
one-sided spectra in temporal frequency ``omega`` (rad/s) are

    Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2)
    Phi_v(omega) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2
    Phi_w(omega) = sigma_w^2 (L_w / (pi V)) (1 + 3 (L_w omega / V)^2) / (1 + (L_w omega / V)^2)^2

(``integral_0^inf Phi d omega = sigma^2``), the outputs of the shaping filters (8785C Table V,
MIL-HDBK-1797 Table 4.9-2) driven by white noise:

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2
    H_w(s) = sigma_w sqrt(L_w / (pi V)) (1 + sqrt(3) (L_w / V) s) / (1 + (L_w / V) s)^2

Low-altitude scale lengths and intensities (8785C §3.7.2.3, h in feet, 10 ft <= h <= 1000 ft;
below 10 ft the 10 ft values are used, above 1000 ft the 1000 ft ones, a vehicle of this
project flies low): ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``,
``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``, with ``W20``
the wind speed at 20 ft: 15 kt light, 30 kt moderate, 45 kt severe (8785C Figure 11 / 1797
Figure 4.9-4). The turbulence axes are the mean wind's (u along its horizontal direction, v to
its right, w down); in calm air (no steady wind) u points north.

*Discretisation.* The filters run in the turbulence field's own coordinate, the distance
crossed in scale lengths ``xi = x / L``: there each filter is a fixed stationary process of unit
variance (a first-order Gauss-Markov process for u; for v and w the double pole
``z2' = -z2 + eta``, ``z1' = -z1 + z2``, output ``(1 - sqrt 3) z1 + sqrt 3 z2`` of unit-intensity
white noise ``eta``), and one simulator step of ``dt`` seconds advances it by ``d xi = V dt / L``.
Each step is the exact discrete equivalent (the transition matrix ``e^{A d xi}`` and the
covariance ``integral_0^{d xi} e^{A s} B B^T e^{A^T s} ds`` of the noise it gathers, so the samples
have the continuous process's statistics for any step, no bilinear approximation); the state
starts in the stationary distribution (no warm-up). A change of altitude or airspeed changes
only the rate at which the field is crossed, so the variance stays right. The vehicle crosses
the field at its speed relative to the steady wind, at least ``V_MIN_M_S`` (a hovering vehicle in
calm air would otherwise freeze the field). RotorPy (``rotorpy/wind/dryden_utils.py``) uses the
same spectra with a Tustin discretisation at a fixed ``V = 1 m/s``; PX4's Gazebo wind plugin has
no Dryden model (a steady wind with random-walk gusts).

The noise is a numpy ``Generator`` seeded from the simulator's seed (its own stream, not the
sensors'): the same seed gives the same air.

**Aerodynamic forces** of the air-relative velocity ``v_a = v - w`` (NED):

- rotor drag, the linear induced drag of blade flapping and induced inflow that dominates a
  quadrotor's horizontal drag: ``F = -k_d (sum_i omega_i) v_a_perp``, ``v_a_perp`` the part of
  ``v_a`` perpendicular to the rotor axis (body z) (RotorPy's ``multirotor.py``; Faessler et al.,
  "Differential flatness of quadrotor dynamics subject to rotor drag", RA-L 2018, and Kai et al.,
  IFAC 2017, write it ``-R D R^T v`` per unit mass);
- body (parasitic) drag, quadratic, in body axes: ``F_b = -c |v_a| v_a_b`` with ``c = c_xy`` on
  body x and y and ``c_z`` on body z (RotorPy's ``c_Dx, c_Dy, c_Dz``).

No aerodynamic torques are modelled. The coefficients are the airframe file's ``[aero]`` table.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .aero import AeroSpec, aero_acceleration
from .integrator import ground_contact, renormalize_quaternion, rk4_step
from .model import PlantParams, motors_derivative, rigid_body_derivative

FT_M = 0.3048
KT_M_S = 1852.0 / 3600.0
W20_KT = {"none": 0.0, "light": 15.0, "moderate": 30.0, "severe": 45.0}
TURBULENCE_LEVELS = tuple(W20_KT)
H_MIN_FT, H_MAX_FT = 10.0, 1000.0
V_MIN_M_S = 1.0
SQRT3 = math.sqrt(3.0)
NORMALS_BATCH = 5 * 4096
SEED_STREAM = 0x41495221  # the air's stream of the simulator's seed ("AIR!")
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
GL_NODES = tuple(float(v) for v in _GL_X)
GL_WEIGHTS = tuple(float(v) for v in _GL_W)


# --- the standard's numbers ---------------------------------------------------------------------
def low_altitude_turbulence(h_m: float, w20_m_s: float) -> tuple:
    """MIL-F-8785C low-altitude scale lengths (m) and intensities (m/s) at height ``h_m``:
    ``(L_u, L_v, L_w, sigma_u, sigma_v, sigma_w)``; ``h`` is held to 10..1000 ft."""
    h = min(max(h_m / FT_M, H_MIN_FT), H_MAX_FT)
    d = 0.177 + 0.000823 * h
    l_w = h * FT_M
    l_uv = h / d ** 1.2 * FT_M
    s_w = 0.1 * w20_m_s
    s_uv = s_w / d ** 0.4
    return l_uv, l_uv, l_w, s_uv, s_uv, s_w


def dryden_psd(omega_rad_s, sigma: float, scale_m: float, v_m_s: float, component: str):
    """The one-sided Dryden spectrum ``Phi(omega)`` ((m/s)^2 per rad/s) of ``component``
    'u' (first order) or 'v'/'w' (second order); arrays welcome."""
    r = scale_m * np.asarray(omega_rad_s) / v_m_s
    if component == "u":
        return sigma ** 2 * 2.0 * scale_m / (math.pi * v_m_s) / (1.0 + r * r)
    return sigma ** 2 * scale_m / (math.pi * v_m_s) * (1.0 + 3.0 * r * r) / (1.0 + r * r) ** 2


def _second_order_step(h: float) -> tuple:
    """Exact discretisation over ``h`` scale lengths of ``z2' = -z2 + eta``, ``z1' = -z1 + z2``
    (unit-intensity white ``eta``): ``(e, e h, l11, l21, l22)``, the transition
    ``e^{-h} [[1, h], [0, 1]]`` and the Cholesky factor of the gathered noise's covariance
    ``integral_0^h e^{-2s} [[s^2, s], [s, 1]] ds`` (8-point Gauss-Legendre: exact to rounding for
    the short steps a simulator takes, 1e-9 relative at h = 5)."""
    a = b = c = 0.0
    half = 0.5 * h
    for x, w in zip(GL_NODES, GL_WEIGHTS):
        s = half * (x + 1.0)
        k = w * half * math.exp(-2.0 * s)
        a += k * s * s
        b += k * s
        c += k
    l11 = math.sqrt(a)
    l21 = b / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(c - l21 * l21, 0.0))
    e = math.exp(-h)
    return e, e * h, l11, l21, l22


# the stationary covariance of the double-pole state: [[1/4, 1/4], [1/4, 1/2]], Cholesky factor
STATIONARY_L11, STATIONARY_L21, STATIONARY_L22 = 0.5, 0.5, 0.5


class Dryden:
    """Three Dryden components (u, v, w) at one level, seeded; ``step`` advances one step."""

    def __init__(self, level: str, rng: np.random.Generator) -> None:
        if level not in W20_KT:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE_LEVELS)}, got {level!r}")
        self.level = level
        self.w20_m_s = W20_KT[level] * KT_M_S
        self.rng = rng
        self._normals: list = []
        self._next = 0
        n = self._draw(5)
        self.yu = n[0]  # unit-variance states, drawn from the stationary distribution
        self.zv = (STATIONARY_L11 * n[1], STATIONARY_L21 * n[1] + STATIONARY_L22 * n[2])
        self.zw = (STATIONARY_L11 * n[3], STATIONARY_L21 * n[3] + STATIONARY_L22 * n[4])

    def _draw(self, k: int) -> list:
        if self._next + k > len(self._normals):
            self._normals = self.rng.standard_normal(NORMALS_BATCH).tolist()
            self._next = 0
        i = self._next
        self._next = i + k
        return self._normals[i:i + k]

    def step(self, dt_s: float, h_m: float, v_m_s: float) -> tuple:
        """Advance ``dt_s`` at height ``h_m`` crossing the field at ``v_m_s``; the turbulence
        velocity (u, v, w) in m/s in the turbulence axes."""
        l_u, l_v, l_w, s_u, s_v, s_w = low_altitude_turbulence(h_m, self.w20_m_s)
        dx = max(v_m_s, V_MIN_M_S) * dt_s
        n = self._draw(5)
        e = math.exp(-dx / l_u)
        self.yu = e * self.yu + math.sqrt(-math.expm1(-2.0 * dx / l_u)) * n[0]
        self.zv = _advance(self.zv, dx / l_v, n[1], n[2])
        self.zw = _advance(self.zw, dx / l_w, n[3], n[4])
        return (s_u * self.yu,
                s_v * ((1.0 - SQRT3) * self.zv[0] + SQRT3 * self.zv[1]),
                s_w * ((1.0 - SQRT3) * self.zw[0] + SQRT3 * self.zw[1]))


def _advance(z: tuple, h: float, n1: float, n2: float) -> tuple:
    e, eh, l11, l21, l22 = _second_order_step(h)
    z1, z2 = z
    return e * z1 + eh * z2 + l11 * n1, e * z2 + l21 * n1 + l22 * n2


# --- the weather ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Gust:
    """A 1-cosine discrete gust: peak ``amplitude_ned_m_s`` at ``start_s + duration_s / 2``."""

    amplitude_ned_m_s: tuple
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if len(self.amplitude_ned_m_s) != 3 or not all(math.isfinite(v) for v in self.amplitude_ned_m_s):
            raise ValueError(f"gust amplitude must be three finite numbers N,E,D, got {self.amplitude_ned_m_s}")
        if not (math.isfinite(self.start_s) and self.start_s >= 0.0):
            raise ValueError(f"gust start must be >= 0 s, got {self.start_s}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"gust duration must be > 0 s, got {self.duration_s}")

    def at(self, t_s: float) -> tuple:
        r = (t_s - self.start_s) / self.duration_s
        if not 0.0 <= r <= 1.0:
            return 0.0, 0.0, 0.0
        k = 0.5 * (1.0 - math.cos(2.0 * math.pi * r))
        a = self.amplitude_ned_m_s
        return k * a[0], k * a[1], k * a[2]


MAX_WIND_M_S = 50.0


@dataclass(frozen=True)
class Weather:
    """The air of a run: steady wind (NED, m/s), gusts, a turbulence level, and whether the
    aerodynamic drag acts (``drag`` None: only when there is wind, gusts or turbulence, so that
    still air flies the drag-free plant of the paper, bit for bit)."""

    wind_ned_m_s: tuple = (0.0, 0.0, 0.0)
    turbulence: str = "none"
    gusts: tuple = ()
    drag: bool | None = None

    def __post_init__(self) -> None:
        w = tuple(float(v) for v in self.wind_ned_m_s)
        if len(w) != 3 or not all(math.isfinite(v) for v in w):
            raise ValueError(f"wind must be three finite numbers N,E,D (m/s), got {self.wind_ned_m_s}")
        if math.sqrt(sum(v * v for v in w)) > MAX_WIND_M_S:
            raise ValueError(f"wind must be at most {MAX_WIND_M_S:g} m/s, got {w}")
        object.__setattr__(self, "wind_ned_m_s", w)
        if self.turbulence not in W20_KT:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE_LEVELS)}, got {self.turbulence!r}")

    @property
    def still(self) -> bool:
        return not any(self.wind_ned_m_s) and self.turbulence == "none" and not self.gusts

    @property
    def drag_on(self) -> bool:
        return (not self.still) if self.drag is None else bool(self.drag)

    def replace(self, **changes) -> Weather:
        return dataclasses.replace(self, **changes)

    @property
    def wind_speed_m_s(self) -> float:
        """ArduPilot's SIM_WIND_SPD: the horizontal wind speed."""
        return math.hypot(self.wind_ned_m_s[0], self.wind_ned_m_s[1])

    @property
    def wind_from_deg(self) -> float:
        """ArduPilot's SIM_WIND_DIR: where the wind comes from, degrees clockwise from north."""
        n, e = self.wind_ned_m_s[0], self.wind_ned_m_s[1]
        return math.degrees(math.atan2(-e, -n)) % 360.0 if (n or e) else 0.0

    def with_sim_param(self, name: str, value: float, from_deg: float | None = None) -> Weather:
        """The weather with one of ArduPilot's SIM_WIND_* parameters set: ``SIM_WIND_SPD`` (m/s,
        horizontal), ``SIM_WIND_DIR`` (deg, where it comes from), ``SIM_WIND_TURB`` (this
        project's level: 0 none, 1 light, 2 moderate, 3 severe; ArduPilot's is an amplitude in
        m/s). ``from_deg``: the direction set last (a calm wind has none of its own). ValueError
        for another name or a bad value."""
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
        spd, down = self.wind_speed_m_s, self.wind_ned_m_s[2]
        frm = self.wind_from_deg if from_deg is None else from_deg
        if name == "SIM_WIND_SPD":
            if not 0.0 <= value <= MAX_WIND_M_S:
                raise ValueError(f"SIM_WIND_SPD must be in [0, {MAX_WIND_M_S:g}] m/s, got {value:g}")
            spd = value
        elif name == "SIM_WIND_DIR":
            frm = value % 360.0
        elif name == "SIM_WIND_TURB":
            level = int(value)
            if level != value or not 0 <= level < len(TURBULENCE_LEVELS):
                raise ValueError(f"SIM_WIND_TURB must be 0, 1, 2 or 3, got {value:g}")
            return self.replace(turbulence=TURBULENCE_LEVELS[level])
        else:
            raise ValueError(f"{name} is not a parameter of the simulator's air")
        r = math.radians(frm)
        return self.replace(wind_ned_m_s=(-spd * math.cos(r), -spd * math.sin(r), down))


class Air:
    """The weather of one vehicle in motion: ``advance`` once per simulator step gives the air
    velocity at the vehicle (held over the step's physics sub-steps)."""

    def __init__(self, weather: Weather | None = None, aero: AeroSpec | None = None, seed: int = 0) -> None:
        self.aero = aero or AeroSpec()
        self.rng = np.random.default_rng([int(seed), SEED_STREAM])
        self.weather = Weather()
        self.turbulence: Dryden | None = None
        self.wind_ned_m_s = (0.0, 0.0, 0.0)
        self.set_weather(weather or Weather())

    def set_weather(self, weather: Weather) -> None:
        """Change the weather (in flight: a ground station's SIM_WIND_* parameters). A new level
        of turbulence starts its filters afresh from the same seeded stream."""
        if self.turbulence is None or weather.turbulence != self.weather.turbulence:
            self.turbulence = Dryden(weather.turbulence, self.rng) if weather.turbulence != "none" else None
        self.weather = weather
        self.wind_ned_m_s = weather.wind_ned_m_s  # the steady part until the next advance
        self._active = weather.drag_on  # asked every vehicle-step; the weather is frozen

    @property
    def active(self) -> bool:
        """Does the air act on the vehicle (else the drag-free plant runs, bit for bit)?"""
        return self._active

    def advance(self, t_s: float, x, dt_s: float) -> tuple:
        """The air velocity (NED, m/s) over the step from ``t_s`` to ``t_s + dt_s`` with the
        vehicle at state ``x`` (its height and its speed through the turbulence)."""
        w = self.weather
        wn, we, wd = w.wind_ned_m_s
        for g in w.gusts:
            gn, ge, gd = g.at(t_s)
            wn, we, wd = wn + gn, we + ge, wd + gd
        if self.turbulence is not None:
            sn, se, sd = w.wind_ned_m_s
            rel = math.sqrt((x[7] - sn) ** 2 + (x[8] - se) ** 2 + (x[9] - sd) ** 2)
            u, v, d = self.turbulence.step(dt_s, -x[2], rel)
            horizontal = math.hypot(sn, se)
            c, s = (sn / horizontal, se / horizontal) if horizontal > 0.1 else (1.0, 0.0)
            wn, we, wd = wn + c * u - s * v, we + s * u + c * v, wd + d
        self.wind_ned_m_s = (wn, we, wd)
        return self.wind_ned_m_s


# --- stepping the plant in moving air --------------------------------------------------------------
def motors_steps_in_air(x, u1: float, u2: float, u3: float, u4: float, p: PlantParams, dt_s: float,
                        n_steps: int, wind_ned, aero: AeroSpec, ground: bool = True) -> tuple:
    """``sitl.fastpath.motors_steps`` with the aerodynamic forces of the air moving at
    ``wind_ned`` added inside every RK4 stage (the generic path: rk4_step, renormalisation,
    ground contact)."""

    def f(_t, s):
        d = motors_derivative(s, u1, u2, u3, u4, p)
        a = aero_acceleration(s, wind_ned, s[13] + s[14] + s[15] + s[16], aero, p.mass)
        return d[:7] + (d[7] + a[0], d[8] + a[1], d[9] + a[2]) + d[10:]

    for _ in range(n_steps):
        x = renormalize_quaternion(rk4_step(f, 0.0, x, dt_s))
        if ground:
            x = ground_contact(x)
    return x


def ideal_sum_omega(thrust_n: float, p: PlantParams) -> float:
    """The rotors' speed sum that an ideal actuator's thrust implies (four equal rotors)."""
    return 4.0 * math.sqrt(max(thrust_n, 0.0) / (4.0 * p.c_t))


def rigid_derivative_in_air(x, thrust_n, tau_x, tau_y, tau_z, p: PlantParams, wind_ned, aero: AeroSpec) -> tuple:
    """``model.rigid_body_derivative`` plus the aerodynamic acceleration (ideal actuators)."""
    d = rigid_body_derivative(x, thrust_n, tau_x, tau_y, tau_z, p)
    a = aero_acceleration(x, wind_ned, ideal_sum_omega(thrust_n, p), aero, p.mass)
    return d[:7] + (d[7] + a[0], d[8] + a[1], d[9] + a[2]) + d[10:]


def in_air_derivative(mass, g, ct, cq, act, k, j, j_cross, c, wind_ned, kd, cxy, cz, sqrt):
    """The motors model's derivative with rotor and body drag, ``f(q, v, omega, sigma)`` of the
    state without its position, for fixed rotor commands ``c`` and air ``wind_ned``. One set of
    expressions for floats (``sqrt=math.sqrt``, ``motors_steps_in_air_fast``) and for numpy
    arrays over vehicles (``sitl.block``): the same operations in the same order per element,
    so both give the same bits. ``kd``, ``cxy``, ``cz``: the drag coefficients over the mass."""
    jx, jy, jz = j
    jzy, jxz, jyx = j_cross
    c1, c2, c3, c4 = c
    wn, we, wd = wind_ned

    def f(qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4):
        a1, a2, a3, a4 = s1 * s1, s2 * s2, s3 * s3, s4 * s4
        a = ct * (a1 + a2 + a3 + a4) / mass
        r11 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r12 = 2.0 * (qx * qy - qw * qz)
        r13 = 2.0 * (qx * qz + qw * qy)
        r21 = 2.0 * (qx * qy + qw * qz)
        r22 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r23 = 2.0 * (qy * qz - qw * qx)
        r31 = 2.0 * (qx * qz - qw * qy)
        r32 = 2.0 * (qy * qz + qw * qx)
        r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
        ax, ay, az = vx - wn, vy - we, vz - wd
        bx = r11 * ax + r21 * ay + r31 * az
        by = r12 * ax + r22 * ay + r32 * az
        bz = r13 * ax + r23 * ay + r33 * az
        speed = sqrt(ax * ax + ay * ay + az * az)
        kxy = kd * (s1 + s2 + s3 + s4) + cxy * speed
        fx, fy, fz = -kxy * bx, -kxy * by, -cz * speed * bz
        return (vx, vy, vz,
                0.5 * (-qx * wx - qy * wy - qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
                0.5 * (qw * wy + qz * wx - qx * wz), 0.5 * (qw * wz + qx * wy - qy * wx),
                -a * r13 + r11 * fx + r12 * fy + r13 * fz,
                -a * r23 + r21 * fx + r22 * fy + r23 * fz,
                g - a * r33 + r31 * fx + r32 * fy + r33 * fz,
                (act * (a2 - a4) - jzy * wy * wz) / jx, (act * (a1 - a3) - jxz * wz * wx) / jy,
                (cq * (a1 - a2 + a3 - a4) - jyx * wx * wy) / jz,
                k * (c1 - s1), k * (c2 - s2), k * (c3 - s3), k * (c4 - s4))

    return f


def motors_steps_in_air_fast(x, u1: float, u2: float, u3: float, u4: float, p: PlantParams, dt_s: float,
                             n_steps: int, wind_ned, aero: AeroSpec, ground: bool = True) -> tuple:
    """What ``motors_steps_in_air`` computes (the same equations, RK4 with the drag in every
    stage, renormalisation, ground contact), on local floats: about 2x faster. A unit test holds
    it to the generic path within 1e-12 per step."""
    mass, g, jx, jy, jz, ct, cq, arm = p.mass, p.g, p.jx, p.jy, p.jz, p.c_t, p.c_q, p.arm
    lo, hi = p.s_min, p.s_max
    c1 = min(max(u1 * hi, lo), hi)
    c2 = min(max(u2 * hi, lo), hi)
    c3 = min(max(u3 * hi, lo), hi)
    c4 = min(max(u4 * hi, lo), hi)
    k = 1.0 / p.tau_m
    act = arm * ct
    jzy, jxz, jyx = jz - jy, jx - jz, jy - jx
    sqrt = math.sqrt
    f = in_air_derivative(mass, g, ct, cq, act, k, (jx, jy, jz), (jzy, jxz, jyx), (c1, c2, c3, c4), wind_ned,
                          aero.rotor_drag_coefficient_kg_per_rad / mass, aero.body_drag_xy_kg_per_m / mass,
                          aero.body_drag_z_kg_per_m / mass, sqrt)
    h2, h6 = 0.5 * dt_s, dt_s / 6.0
    px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4 = x
    for _ in range(n_steps):
        s0 = (px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4)
        d1 = f(qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4)
        y = [a + h2 * b for a, b in zip(s0, d1)]
        d2 = f(*y[3:])
        y = [a + h2 * b for a, b in zip(s0, d2)]
        d3 = f(*y[3:])
        y = [a + dt_s * b for a, b in zip(s0, d3)]
        d4 = f(*y[3:])
        px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4 = (
            a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(s0, d1, d2, d3, d4))
        inv = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
        if ground and pz > 0.0:
            pz = 0.0
            vx = vy = 0.0
            vz = min(vz, 0.0)
            wx = wy = wz = 0.0
    return (px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, s1, s2, s3, s4)

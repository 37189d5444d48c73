"""Monte Carlo region of attraction of the full underactuated closed loop.

Every sample starts at the origin, at rest in translation, with an attitude drawn uniformly
on SO(3) (inverted ones included) and a body rate drawn uniformly in a ball of radius
``max_rate_rad_s``; the set-point is the paper's case 1, ``[5, 5, -10]`` m NED. Ground
contact is off: this is a free-flight question (would the loop recover, given the room?),
and a vehicle that passes below z = 0 simply keeps flying.

A sample has converged when, at the end, its position error is under ``pos_tol_m`` and it
is at rest (``|v| < vel_tol_m_s`` and ``|ω| < rate_tol_rad_s``). Its settle time is the first
check time after which it stays converged to the end. Checks run every ``check_every``
physics steps (10 ms by default).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from sitl.simulator import Actuators

from .batch import BatchSimulator, LoopSetup, Workers, split, stack_states

DIVERGED_ERROR_M = 1.0e3
"""A sample whose position error exceeds this (or is not finite) is counted as diverged."""


@dataclass(frozen=True)
class RoaConfig:
    """Sampling and convergence settings (SI units)."""

    samples: int = 1000
    seed: int = 0
    duration_s: float = 30.0
    max_rate_rad_s: float = 2.0
    pos_tol_m: float = 0.05
    vel_tol_m_s: float = 0.05
    rate_tol_rad_s: float = 0.05
    check_every: int = 10
    tilt_bin_deg: float = 15.0

    def __post_init__(self) -> None:
        if not isinstance(self.samples, int) or self.samples < 1:
            raise ValueError(f"samples must be an integer >= 1, got {self.samples!r}")
        if not isinstance(self.check_every, int) or self.check_every < 1:
            raise ValueError(f"check_every must be an integer >= 1, got {self.check_every!r}")
        for name in ("duration_s", "pos_tol_m", "vel_tol_m_s", "rate_tol_rad_s", "tilt_bin_deg"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not math.isfinite(self.max_rate_rad_s) or self.max_rate_rad_s < 0:
            raise ValueError(f"max_rate_rad_s must be a finite number >= 0, got {self.max_rate_rad_s!r}")


def make_setup(thrust_law: str = "norm", saturation: str = "exp", actuators: str = "ideal",
               max_thrust_ratio: float | None = None, airframe=None, controller: str = "reactive") -> LoopSetup:
    """The case 1 loop with a thrust law, a saturation, actuators and a thrust limit.

    ``max_thrust_ratio`` R: ideal actuators clip the collective thrust at R m g; motors get
    the rotor speed maximum sqrt(R m g / (4 c_T)), so that their thrust-to-weight ratio is R
    (None: unlimited ideal thrust, or the airframe's own motors).
    """
    from mavreact.control.gains import Gains
    from sitl.airframe import load_airframe

    a = airframe or load_airframe()
    gains = Gains(thrust_law=thrust_law, saturation=saturation)
    act = Actuators(actuators)
    if max_thrust_ratio is not None and (not math.isfinite(max_thrust_ratio) or max_thrust_ratio <= 1.0):
        raise ValueError(f"max thrust ratio must be a finite number > 1 (at or below 1 the vehicle "
                         f"cannot hover), got {max_thrust_ratio!r}")
    weight_n = a.mass_kg * a.gravity_m_s2
    if act is Actuators.MOTORS:
        if max_thrust_ratio is not None:
            s_max = math.sqrt(max_thrust_ratio * weight_n / (4.0 * a.thrust_coefficient_n_per_rad_s2))
            a = a.replace(rotor_speed_max_rad_s=s_max)
        return LoopSetup(airframe=a, gains=gains, actuators=act, controller=controller)
    limit = None if max_thrust_ratio is None else max_thrust_ratio * weight_n
    return LoopSetup(airframe=a, gains=gains, actuators=act, max_thrust_n=limit, controller=controller)


# --- sampling --------------------------------------------------------------------------------
def uniform_quaternions(n: int, rng: np.random.Generator) -> np.ndarray:
    """``(4, n)`` unit quaternions uniform on SO(3): normalised 4-D standard Gaussians (the
    Gaussian is isotropic, so its direction is uniform on S³, the double cover of SO(3))."""
    q = rng.standard_normal((4, n))
    return q / np.linalg.norm(q, axis=0)


def uniform_ball(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    """``(3, n)`` vectors uniform in the ball of ``radius``: isotropic direction, |r| ~ R U^(1/3)."""
    d = rng.standard_normal((3, n))
    d /= np.linalg.norm(d, axis=0)
    return d * (radius * np.cbrt(rng.random(n)))


def tilt_rad(quat: np.ndarray) -> np.ndarray:
    """Angle (rad) between body z and NED z (down): ``arccos(R33)``, 0 level, π inverted."""
    qx, qy = quat[1], quat[2]
    return np.arccos(np.clip(1.0 - 2.0 * (qx * qx + qy * qy), -1.0, 1.0))


def sample_initial_states(config: RoaConfig, setup: LoopSetup) -> tuple[np.ndarray, np.ndarray]:
    """Seeded initial states ``(n_states, samples)`` and their tilts (rad).

    Origin, zero velocity, attitude uniform on SO(3), body rate uniform in the ball of
    ``max_rate_rad_s``; for motors the rotors start at hover speed (a vehicle in flight).
    """
    rng = np.random.default_rng(config.seed)
    n = config.samples
    q = uniform_quaternions(n, rng)
    w = uniform_ball(n, config.max_rate_rad_s, rng)
    x0 = stack_states(np.zeros((3, n)), q, np.zeros((3, n)), w, setup)
    return x0, tilt_rad(q)


# --- simulation ------------------------------------------------------------------------------
def convergence_state(x, setup: LoopSetup, config: RoaConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per vehicle: (converged now, position error in m)."""
    pd = setup.reference.pos_ned_m
    err = np.sqrt((x[0] - pd[0]) ** 2 + (x[1] - pd[1]) ** 2 + (x[2] - pd[2]) ** 2)
    speed2 = x[7] ** 2 + x[8] ** 2 + x[9] ** 2
    rate2 = x[10] ** 2 + x[11] ** 2 + x[12] ** 2
    ok = (err < config.pos_tol_m) & (speed2 < config.vel_tol_m_s ** 2) & (rate2 < config.rate_tol_rad_s ** 2)
    return ok, err


def simulate_chunk(setup: LoopSetup, x0: np.ndarray, config: RoaConfig) -> tuple[np.ndarray, np.ndarray]:
    """Fly one chunk of samples for ``duration_s``; returns (settle time s or NaN, final error m)."""
    sim = BatchSimulator(setup, x0)
    n_checks = max(1, int(round(config.duration_s / (setup.dt_s * config.check_every))))
    check_dt = setup.dt_s * config.check_every
    last_bad = np.zeros(x0.shape[1])
    ok = np.zeros(x0.shape[1], dtype=bool)
    err = np.full(x0.shape[1], np.inf)
    with np.errstate(invalid="ignore", over="ignore"):
        ok, err = convergence_state(sim.rows, setup, config)
        for k in range(1, n_checks + 1):
            sim.step(config.check_every)
            ok, err = convergence_state(sim.rows, setup, config)
            last_bad[~ok] = k * check_dt
    settle = np.where(ok, last_bad, np.nan)
    return settle, err


@dataclass(frozen=True)
class RoaResult:
    """Per-sample outcome of a run and how long it took (wall time)."""

    setup: LoopSetup
    config: RoaConfig
    tilt_rad: np.ndarray
    rate_rad_s: np.ndarray
    settle_s: np.ndarray
    final_error_m: np.ndarray
    elapsed_s: float

    @property
    def converged(self) -> np.ndarray:
        return np.isfinite(self.settle_s)

    @property
    def diverged(self) -> np.ndarray:
        return ~np.isfinite(self.final_error_m) | (self.final_error_m > DIVERGED_ERROR_M)


def run_roa(setup: LoopSetup, config: RoaConfig, workers: int = 1, scheduler: str | None = None) -> RoaResult:
    """Sample, fly every sample (split across ``workers`` processes, or across the threads of
    the Dask cluster at ``scheduler``), and collect the outcome. Each sample is flown alone of
    the others, so the split changes nothing in the result."""
    x0, tilt = sample_initial_states(config, setup)
    t0 = time.perf_counter()
    if scheduler:
        parts = run_on_cluster(scheduler, setup, x0, config)
    else:
        n_chunks = workers if config.samples >= 64 * workers else 1
        chunks = split(config.samples, n_chunks)
        with Workers(min(workers, len(chunks))) as pool:
            parts = pool.map(simulate_chunk, [(setup, x0[:, c], config) for c in chunks])
    elapsed = time.perf_counter() - t0
    settle = np.concatenate([p[0] for p in parts])
    err = np.concatenate([p[1] for p in parts])
    rate = np.linalg.norm(x0[10:13], axis=0)
    return RoaResult(setup, config, tilt, rate, settle, err, elapsed)


def run_on_cluster(scheduler: str, setup: LoopSetup, x0: np.ndarray, config: RoaConfig) -> list:
    """``simulate_chunk`` over the Dask cluster at ``scheduler`` (``dask scheduler`` / ``dask
    worker``, as ``mavreact campaign --scheduler`` uses): a chunk per worker thread (at least 64
    samples each), gathered in order. The workers must import this mavreact.

    :raises OperationFailed: no scheduler answers at ``scheduler``.
    """
    from distributed import Client

    from mavreact.errors import OperationFailed, UserError

    if "://" not in scheduler:
        raise UserError(f"--scheduler {scheduler}: an address like tcp://HOST:8786")
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise OperationFailed(f"--scheduler {scheduler}: no Dask scheduler answers there ({exc})") from None
    try:
        threads = max(1, sum(client.nthreads().values()))
        chunks = split(config.samples, max(1, min(threads, config.samples // 64)))
        futures = client.map(simulate_chunk, [setup] * len(chunks), [x0[:, c] for c in chunks], [config] * len(chunks),
                             pure=False)
        return client.gather(futures)
    finally:
        client.close()


# --- summary ---------------------------------------------------------------------------------
def tilt_bins(result: RoaResult) -> list[dict]:
    """Convergence fraction per initial-tilt bin (degrees, 0 level to 180 inverted)."""
    width = result.config.tilt_bin_deg
    tilt_deg = np.degrees(result.tilt_rad)
    edges = np.arange(0.0, 180.0 + 1e-9, width)
    if edges[-1] < 180.0:
        edges = np.append(edges, 180.0)
    index = np.clip(np.searchsorted(edges, tilt_deg, side="right") - 1, 0, len(edges) - 2)
    conv = result.converged
    rows = []
    for b in range(len(edges) - 1):
        sel = index == b
        n = int(sel.sum())
        rows.append({
            "tilt_from_deg": float(edges[b]),
            "tilt_to_deg": float(edges[b + 1]),
            "samples": n,
            "converged_fraction": float(conv[sel].mean()) if n else None,
        })
    return rows


def _median(a: np.ndarray):
    return float(np.median(a)) if a.size else None


def summary(result: RoaResult) -> dict:
    """The JSON-able report of a run."""
    s, c = result.setup, result.config
    conv = result.converged
    failed_tilt = np.degrees(result.tilt_rad[~conv])
    settle = result.settle_s[conv]
    a = s.airframe
    twr = (s.max_thrust_n / (a.mass_kg * a.gravity_m_s2) if s.max_thrust_n is not None else None) \
        if s.actuators is Actuators.IDEAL else a.thrust_to_weight
    steps = c.samples * int(round(c.duration_s / s.dt_s))
    return {
        "samples": c.samples,
        "converged_fraction": float(conv.mean()),
        "diverged_fraction": float(result.diverged.mean()),
        "median_settle_s": _median(settle),
        "p90_settle_s": float(np.percentile(settle, 90)) if settle.size else None,
        "min_failed_tilt_deg": float(failed_tilt.min()) if failed_tilt.size else None,
        "tilt_bins": tilt_bins(result),
        "settings": {
            "controller": s.controller,
            "thrust_law": s.gains.thrust_law.value,
            "saturation": s.gains.saturation.value,
            "actuators": s.actuators.value,
            "thrust_to_weight": twr,
            "seed": c.seed,
            "duration_s": c.duration_s,
            "max_rate_rad_s": c.max_rate_rad_s,
            "set_point_ned_m": list(s.reference.pos_ned_m),
            "start": "origin, zero velocity, attitude uniform on SO(3), rate uniform in a ball",
            "ground_contact": s.ground,
            "converged_if": {"pos_err_m_lt": c.pos_tol_m, "speed_m_s_lt": c.vel_tol_m_s,
                             "rate_rad_s_lt": c.rate_tol_rad_s},
            "physics_rate_hz": s.physics_rate_hz,
            "control_rate_hz": s.physics_rate_hz / s.control_every,
        },
        "elapsed_s": result.elapsed_s,
        "vehicle_steps_per_s": steps / result.elapsed_s if result.elapsed_s > 0 else None,
    }

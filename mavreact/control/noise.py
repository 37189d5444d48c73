"""Seeded band-limited white noise on the states the control law uses (paper case 2).

The paper adds "band-limited white noise with power spectral density 5e-6" to every state
variable the control laws use. That is Simulink's *Band-Limited White Noise* block: a
zero-order-held sequence of independent Gaussian samples, one per ``sample_time_s``, of
variance ``psd / sample_time_s``, so that the held sequence has the requested power
spectral density ``psd`` (units² per Hz, e.g. m²/Hz on position) at frequencies well below
``1 / sample_time_s``.

Sample time: one sample per evaluation period of the law, so that the law sees exactly the
requested PSD. For the continuous-time (``ideal``) reproduction that is the physics step,
:data:`DEFAULT_SAMPLE_TIME_S` = 1 ms (σ = sqrt(5e-6 / 1e-3) ≈ 0.071 per component); for a
discrete controller at 250 Hz it is 4 ms (σ ≈ 0.035). Drawing at 1 ms and sampling at 4 ms
would hand the law independent samples of the 1 ms variance every 4 ms: four times the PSD.
The paper does not give its sample time.

The noise enters the 13 rigid-body states ``px py pz qw qx qy qz vx vy vz wx wy wz``
component-wise; the noisy quaternion is renormalised before the law sees it.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

DEFAULT_SAMPLE_TIME_S = 1e-3
PAPER_CASE2_PSD = 5e-6
N_CHANNELS = 13
_BLOCK_ROWS = 4096


class NoiseError(ValueError):
    """Invalid noise parameters; the message names the parameter."""


def noise_std(psd: float, sample_time_s: float) -> float:
    """Standard deviation of each held sample: sqrt(psd / sample_time_s)."""
    return math.sqrt(psd / sample_time_s)


class BandLimitedWhiteNoise:
    """``n_channels`` independent band-limited white noise channels, reproducible by seed.

    ``sample(k)`` is the k-th held sample (a tuple of ``n_channels`` floats); ``at(t_s)`` the
    sample held at time ``t_s`` (sample ``floor(t_s / sample_time_s)``). The realisation
    depends only on ``(psd, sample_time_s, seed, n_channels)``, not on the order or the rate at
    which it is read.
    """

    def __init__(self, psd: float, sample_time_s: float = DEFAULT_SAMPLE_TIME_S, seed: int = 0,
                 n_channels: int = N_CHANNELS) -> None:
        if not (isinstance(psd, (int, float)) and math.isfinite(psd) and psd >= 0):
            raise NoiseError(f"noise psd must be a finite number >= 0, got {psd!r}")
        if not (isinstance(sample_time_s, (int, float)) and math.isfinite(sample_time_s) and sample_time_s > 0):
            raise NoiseError(f"noise sample time must be a finite number > 0 s, got {sample_time_s!r}")
        if n_channels < 1:
            raise NoiseError(f"noise needs at least one channel, got {n_channels!r}")
        self.psd = float(psd)
        self.sample_time_s = float(sample_time_s)
        self.seed = int(seed)
        self.n_channels = int(n_channels)
        self.std = noise_std(self.psd, self.sample_time_s)
        self._rng = np.random.default_rng(self.seed)
        self._rows: list[tuple] = []

    def sample(self, k: int) -> tuple:
        """The k-th held sample (k >= 0)."""
        rows = self._rows
        while k >= len(rows):
            block = self._rng.standard_normal((_BLOCK_ROWS, self.n_channels)) * self.std
            rows.extend(tuple(r) for r in block.tolist())
        return rows[k]

    def index(self, t_s: float) -> int:
        """Index of the sample held at time ``t_s`` (a hair of tolerance for float times)."""
        return max(0, int(math.floor(t_s / self.sample_time_s + 1e-9)))

    def at(self, t_s: float) -> tuple:
        """The sample held at time ``t_s`` (s)."""
        return self.sample(self.index(t_s))


def add_state_noise(x: Sequence[float], n: Sequence[float]) -> tuple:
    """The 13 rigid-body states ``x`` plus noise ``n``, the quaternion renormalised.

    Components past the 13th (rotor speeds) are not seen by the law and are dropped.
    """
    qw, qx, qy, qz = x[3] + n[3], x[4] + n[4], x[5] + n[5], x[6] + n[6]
    inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return (
        x[0] + n[0], x[1] + n[1], x[2] + n[2],
        qw * inv, qx * inv, qy * inv, qz * inv,
        x[7] + n[7], x[8] + n[8], x[9] + n[9],
        x[10] + n[10], x[11] + n[11], x[12] + n[12],
    )

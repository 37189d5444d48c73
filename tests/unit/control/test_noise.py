"""Band-limited white noise as Simulink's block makes it: held samples of variance PSD / Ts."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import signal

from mavreact.control.noise import (
    DEFAULT_SAMPLE_TIME_S,
    PAPER_CASE2_PSD,
    BandLimitedWhiteNoise,
    NoiseError,
    add_state_noise,
)


def test_that_the_samples_have_variance_psd_over_sample_time():
    n = BandLimitedWhiteNoise(PAPER_CASE2_PSD, DEFAULT_SAMPLE_TIME_S, seed=1)
    x = np.array([n.sample(k) for k in range(20000)])
    expected = PAPER_CASE2_PSD / DEFAULT_SAMPLE_TIME_S
    assert np.allclose(x.var(axis=0), expected, rtol=0.05)
    assert np.all(np.abs(x.mean(axis=0)) < 4 * math.sqrt(expected / len(x)))
    # channels are independent
    c = np.corrcoef(x.T)
    assert np.max(np.abs(c - np.eye(13))) < 0.05


@pytest.mark.parametrize("ts", [1e-3, 1e-2])
def test_that_the_power_spectral_density_is_the_requested_one(ts):
    n = BandLimitedWhiteNoise(5e-6, ts, seed=2, n_channels=1)
    x = np.array([n.sample(k)[0] for k in range(2 ** 15)])
    f, pxx = signal.welch(x, fs=1.0 / ts, nperseg=1024, return_onesided=False)
    assert np.mean(pxx) == pytest.approx(5e-6, rel=0.05)  # two-sided PSD, units²/Hz


def test_that_a_sample_is_held_over_its_interval():
    n = BandLimitedWhiteNoise(1e-4, 0.01, seed=3)
    assert n.at(0.0) == n.at(0.004) == n.at(0.0099999)
    assert n.at(0.01) == n.sample(1) != n.sample(0)
    assert n.at(0.03) == n.sample(3)  # float 0.03 / 0.01 = 2.9999999999999996


def test_that_the_realisation_depends_only_on_the_seed():
    a = BandLimitedWhiteNoise(5e-6, seed=4)
    b = BandLimitedWhiteNoise(5e-6, seed=4)
    late_first = [b.sample(k) for k in (9000, 5, 100)]
    assert late_first == [a.sample(k) for k in (9000, 5, 100)]
    assert BandLimitedWhiteNoise(5e-6, seed=5).sample(0) != a.sample(0)


@given(st.tuples(*[st.floats(-1.0, 1.0)] * 13), st.tuples(*[st.floats(-0.1, 0.1)] * 13))
def test_that_state_noise_is_added_and_the_quaternion_renormalised(x, n):
    x = x[:3] + (1.0,) + x[4:]  # keep the quaternion away from zero
    y = add_state_noise(x + (400.0,) * 4, n)
    assert len(y) == 13
    assert np.allclose(y[0:3], np.add(x[0:3], n[0:3]))
    assert np.allclose(y[7:13], np.add(x[7:13], n[7:13]))
    q = np.add(x[3:7], n[3:7])
    assert np.allclose(y[3:7], q / np.linalg.norm(q))


@pytest.mark.parametrize("kw,name", [({"psd": -1.0}, "psd"), ({"psd": math.nan}, "psd"),
                                     ({"psd": 1e-6, "sample_time_s": 0.0}, "sample time")])
def test_that_bad_parameters_are_refused_by_name(kw, name):
    with pytest.raises(NoiseError, match=name):
        BandLimitedWhiteNoise(**kw)

"""sitl.compiled: the compiled still-air physics is the Python function's, bit for bit."""
from __future__ import annotations

import random

import pytest
from test_block import DT, P, bits, random_controls, random_params, random_state

from sitl.compiled import motors_steps_compiled, wants_jit
from sitl.exchange import SitlConfig
from sitl.fastpath import motors_steps
from sitl.model import PlantParams

KERNEL = motors_steps_compiled()
needs_numba = pytest.mark.skipif(KERNEL is None, reason="numba is not installed here")


@needs_numba
def test_the_compiled_physics_flies_the_python_numbers_bit_for_bit():
    """Random vehicles (each its own plant), states on and above the ground, controls at and
    inside the clip limits, one to five physics steps a call, chained over many calls: every
    state component has the same IEEE bytes as the Python function's, signed zeros included."""
    rng = random.Random(7)
    calls = 0
    for _ in range(60):
        p = random_params(rng)
        x_py = x_jit = random_state(rng, p)
        for _ in range(40):
            u = random_controls(rng)
            n = rng.randint(1, 5)
            x_py = motors_steps(x_py, *u, p, DT, n, True)
            x_jit = KERNEL(x_jit, *u, p, DT, n, True)
            assert bits(x_jit) == bits(x_py)
            calls += 1
    assert calls == 2400


@needs_numba
def test_the_clipping_keeps_pythons_signed_zeros_and_nan():
    """A rotor limit of 0 meets a command of -0.0 (Python's max keeps its first argument on a
    tie), and a NaN command stays NaN through the clip, in both."""
    p = P._replace(s_min=0.0)
    x = random_state(random.Random(3), p)
    for u in ((-0.0, 0.0, -0.0, 0.5), (float("nan"), 0.5, 0.5, 0.5)):
        assert bits(KERNEL(x, *u, p, DT, 1, True)) == bits(motors_steps(x, *u, p, DT, 1, True))


@needs_numba
def test_the_ground_flag_is_honoured():
    x = (0.0, 0.0, 0.5) + (1.0, 0.0, 0.0, 0.0) + (0.0, 0.0, 2.0) + (0.0,) * 3 + (400.0,) * 4
    for ground in (True, False):
        assert bits(KERNEL(x, 0.0, 0.0, 0.0, 0.0, P, DT, 1, ground)) == \
            bits(motors_steps(x, 0.0, 0.0, 0.0, 0.0, P, DT, 1, ground))
    assert KERNEL(x, 0.0, 0.0, 0.0, 0.0, P, DT, 1, True)[2] == 0.0


def test_plant_params_are_floats_whatever_the_airframe_file_wrote():
    """The compiled function takes floats only: an airframe's whole numbers become floats."""
    from sitl.airframe import load_airframe
    af = load_airframe()
    assert all(type(v) is float for v in PlantParams.from_airframe(af))


@pytest.mark.parametrize("mode, vehicles, expected", [
    ("auto", 1, False), ("auto", 2, True), ("auto", 50, True),
    ("on", 1, True), ("on", 3, True), ("off", 1, False), ("off", 20, False),
])
def test_which_processes_fly_the_compiled_physics(mode, vehicles, expected):
    assert wants_jit(mode, vehicles) is expected


def test_an_unknown_jit_mode_is_refused_by_the_config():
    with pytest.raises(ValueError, match="--jit: must be one of auto, on, off, got 'fast'"):
        SitlConfig(jit="fast")

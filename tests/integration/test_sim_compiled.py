"""A fleet simulator without numba (``sitl.compiled``): it says so once and flies the Python
physics; with numba every still-air step of a fleet is compiled (``sitl --jit``)."""
from __future__ import annotations

import os
import signal

import pytest
from conftest import REPO, allocate_instance
from test_sitl_process import HOVER_U, Controller, wait_for_line

pytestmark = pytest.mark.integration

STEPS = 50


def _fleet(processes, tmp_path, *extra: str, env: dict | None = None):
    i = allocate_instance(2)
    sim = processes.mavreact("sitl", "--instance", str(i), *extra, "--and", "--instance", str(i + 1), env=env)
    wait_for_line(processes, sim, f"sitl instance {i + 1} listening on tcp", 30.0)
    c = Controller(i)
    try:
        c.fly(STEPS, [HOVER_U] * 4)
    finally:
        c.close()
    os.killpg(sim.pid, signal.SIGTERM)
    assert sim.wait(timeout=20) == 0, processes.log(sim)
    log = processes.log(sim)
    words = next(line for line in log.splitlines() if " vehicle steps, " in line).split()
    return log, int(words[1]), int(words[words.index("compiled;") - 1])


def test_that_a_fleet_without_numba_says_so_and_flies_the_python_physics(processes, tmp_path):
    hidden = tmp_path / "no_numba"
    (hidden / "numba").mkdir(parents=True)
    (hidden / "numba" / "__init__.py").write_text('raise ImportError("numba is hidden by this test")\n')
    env = {"PYTHONPATH": os.pathsep.join([str(hidden), str(REPO)])}
    log, steps, compiled = _fleet(processes, tmp_path, env=env)
    assert "numba is not installed: the fleet's physics runs in Python" in log
    assert log.count("numba is not installed") == 1
    assert steps == STEPS and compiled == 0


def test_that_a_fleet_compiles_every_still_air_step_and_jit_off_none(processes, tmp_path):
    log, steps, compiled = _fleet(processes, tmp_path)
    assert steps == STEPS and compiled == STEPS
    assert "numba" not in log
    _, steps, compiled = _fleet(processes, tmp_path, "--jit", "off")
    assert steps == STEPS and compiled == 0

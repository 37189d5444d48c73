"""The still-air physics (``sitl.fastpath.motors_steps``) compiled to machine code, for a fleet.

``motors_steps_compiled()`` is ``fastpath.motors_steps`` itself, compiled by numba from its own
source (one fact, two ways to run it). It returns the numbers the Python function returns, bit
for bit: numba compiles ``+ - * /`` and ``sqrt`` to the correctly rounded IEEE operations
without fast-math, so it neither reorders nor fuses them (``tests/unit/sitl/test_compiled.py``
holds it to the Python function over random states, controls and steps), and the clipping is
written as comparisons, Python's semantics down to a signed zero. A call costs about 3 µs
against about 35 µs in Python for an exchange's four physics steps.

What it costs is numba's import, about 0.5 s per process, and a compilation of about 2 s the
first time an installation uses it (numba's cache keeps the machine code beside the module, or
in the user's cache directory when that is not writable). So a process that serves a fleet uses
it (``sitl --and``: ``--jit auto``), and a process of one vehicle does not, unless asked
(``--jit on``). Without numba, or when it cannot compile here, the fleet flies the Python
function, after one warning.
"""
from __future__ import annotations

import logging
from collections.abc import Callable
from functools import cache

from .fastpath import motors_steps
from .model import PlantParams

log = logging.getLogger(__name__)

JIT_CHOICES = ("auto", "on", "off")


def wants_jit(mode: str, vehicles: int) -> bool:
    """Does a process of ``vehicles`` vehicles fly the compiled physics under ``--jit mode``?"""
    if mode not in JIT_CHOICES:
        raise ValueError(f"--jit: must be one of {', '.join(JIT_CHOICES)}, got {mode!r}")
    return mode == "on" or (mode == "auto" and vehicles > 1)


def kernel_for(mode: str, vehicles: int) -> Callable | None:
    """The compiled physics a process of ``vehicles`` vehicles flies under ``--jit mode``, or None
    (the Python function: not asked for, or numba unavailable)."""
    return motors_steps_compiled() if wants_jit(mode, vehicles) else None


@cache
def motors_steps_compiled() -> Callable | None:
    """``fastpath.motors_steps`` compiled (its exact signature: the 17 floats of the state, four
    commands, the ``PlantParams`` of floats, the step, the step count and the ground flag), or
    None when numba is missing or cannot compile on this machine."""
    try:
        import numba
        from numba import types
    except ImportError:
        log.warning("sitl: numba is not installed: the fleet's physics runs in Python (about 10x slower)")
        return None
    f64 = types.float64
    state = types.UniTuple(f64, 17)
    params = types.NamedUniTuple(f64, len(PlantParams._fields), PlantParams)
    signature = state(state, f64, f64, f64, f64, params, f64, types.int64, types.boolean)
    for caching in (True, False):  # no writable cache directory: compile for this process alone
        try:
            return numba.njit(signature, cache=caching)(motors_steps)
        except Exception as exc:  # numba's errors have no common base; any of them leaves Python's path
            reason = exc
    log.warning("sitl: numba cannot compile the physics here (%s): the fleet's physics runs in Python", reason)
    return None

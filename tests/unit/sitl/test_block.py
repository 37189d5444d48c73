"""sitl.block: the block's numpy step equals the scalar fast path bit for bit, per vehicle."""
from __future__ import annotations

import random
import struct

import numpy as np
import pytest

from sitl import quaternion as Q
from sitl.aero import AeroSpec
from sitl.air import Weather, motors_steps_in_air_fast
from sitl.airframe import load_airframe
from sitl.block import (
    AirParams,
    BlockParams,
    BlockStepper,
    clip_commands,
    motors_substep_block,
    motors_substep_in_air_block,
)
from sitl.exchange import Exchange, SitlConfig
from sitl.fastpath import motors_steps
from sitl.model import PlantParams
from sitl.motor_faults import MAV_CMD_INJECT_FAILURE
from sitl.truth_log import TruthLog
from sitl.wire import CommandLong, Controls

AF = load_airframe()
P = PlantParams.from_airframe(AF)
DT = 1e-3


def bits(values) -> bytes:
    """The IEEE bytes: equal bytes is equal numbers, signed zeros and NaN payloads included."""
    return struct.pack(f"<{len(values)}d", *values)


def random_state(rng: random.Random, p: PlantParams) -> tuple:
    q = Q.normalize(tuple(rng.uniform(-1, 1) for _ in range(4)))
    # some on the ground or just above it, so the contact fires (and some vz of either sign)
    down = rng.choice((0.0, -0.0, rng.uniform(-1e-3, 0.0), rng.uniform(-30.0, -0.01)))
    pos = (rng.uniform(-50, 50), rng.uniform(-50, 50), down)
    v = tuple(rng.uniform(-10, 10) for _ in range(3))
    w = tuple(rng.uniform(-6, 6) for _ in range(3))
    s = tuple(rng.uniform(0, p.s_max) for _ in range(4))
    return pos + q + v + w + s


def random_params(rng: random.Random) -> PlantParams:
    """The paper's plant with every number scaled a little: each vehicle its own."""
    return PlantParams(*(v * rng.uniform(0.7, 1.3) for v in P))


def random_controls(rng: random.Random) -> tuple:
    # inside [0, 1] mostly, with both clip limits hit and exact 0 / 1 (the simulator sanitises to [0, 1])
    return tuple(rng.choice((0.0, 1.0, rng.random(), rng.random(), 1e-9)) for _ in range(4))


@pytest.mark.parametrize("in_air", (False, True), ids=("still", "air"))
@pytest.mark.parametrize("seed", range(8))
def test_that_the_block_step_equals_the_scalar_step_bit_for_bit_over_many_steps(seed, in_air):
    rng = random.Random(seed)
    n = rng.choice((1, 2, 7, 50))
    params = [random_params(rng) for _ in range(n)]
    aeros = [AeroSpec(rng.uniform(0, 1e-3), rng.uniform(0, 0.1), rng.uniform(0, 0.2)) for _ in range(n)]
    xs = [random_state(rng, p) for p in params]
    bp = BlockParams.of(params)
    x = np.array(xs).T.copy()
    for step in range(400):
        if step % 25 == 0:  # new controls and air now and then, held in between (as over an exchange)
            us = [random_controls(rng) for _ in range(n)]
            c = clip_commands(np.array(us).T, bp)
            winds = [tuple(rng.uniform(-12, 12) for _ in range(3)) for _ in range(n)]
            air = AirParams.of(winds, aeros, bp.mass)
        if in_air:
            x = motors_substep_in_air_block(x, c, bp, air, DT)
            xs = [motors_steps_in_air_fast(xv, *u, p, DT, 1, w, a) for xv, u, p, w, a in zip(xs, us, params, winds, aeros)]
        else:
            x = motors_substep_block(x, c, bp, DT)
            xs = [motors_steps(xv, *u, p, DT, 1) for xv, u, p in zip(xs, us, params)]
        got = x.T.tolist()
        for j in range(n):
            assert bits(got[j]) == bits(xs[j]), f"vehicle {j} of {n} differs at step {step}"


def test_that_the_clip_picks_as_pythons_min_and_max():
    bp = BlockParams.of([P])
    for u in (0.0, -0.0, 1e-12, 0.5, 1.0, P.s_min / P.s_max, np.nextafter(P.s_min / P.s_max, 0.0)):
        got = clip_commands(np.array([[u]] * 4), bp)[0, 0]
        assert bits([got]) == bits([min(max(u * P.s_max, P.s_min), P.s_max)])


def _exchange(i: int, tmp_path, **kw) -> Exchange:
    cfg = SitlConfig(instance=i, sensors="realistic", seed=10 + i, initial_pos_ned_m=(0.0, 3.0 * i, 0.0), **kw)
    return Exchange(cfg, TruthLog(tmp_path / f"truth{i}_{id(cfg)}.csv"))


def test_that_vehicles_stepped_in_a_block_fly_as_each_alone(tmp_path):
    """Frames, states and truth rows of a block's vehicles equal those of the same vehicles
    stepped alone, with a mix the block does not take (moving air, the canopy) among them, a
    payload drop and two motor failures (one motor off, all at 60 % thrust) in flight, over 24
    GPS boundaries."""
    rng = random.Random(5)
    wind = Weather(wind_ned_m_s=(0.0, 3.0, 0.0))
    kinds = [{}, {}, {"payload_kg": 0.5}, {"weather": wind}, {}, {},
             {"weather": wind.replace(turbulence="moderate")}, {"weather": Weather(drag=True)}]
    alone = [_exchange(i, tmp_path, **k) for i, k in enumerate(kinds)]
    grouped = [_exchange(i, tmp_path, **k) for i, k in enumerate(kinds)]
    stepper = BlockStepper(block_min=2)
    for step in range(600):
        ctrls = []
        for i, ex in enumerate(alone):
            u = [0.62 + 0.1 * rng.random() for _ in range(4)] + [0.0] * 12
            if i == 2 and step == 300:
                u[8] = 1.0  # the gripper lets go of the payload: its mass changes mid-flight
            if i == 4 and step >= 450:
                u[10] = 1.0  # the canopy opens: that vehicle leaves the block
            ctrls.append(Controls(ex.time_usec, tuple(u), 128, 1))
        if step == 200:  # motor failures in flight: a block vehicle's commands act as alone
            for side in (alone, grouped):
                side[0].command(CommandLong((101.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0), MAV_CMD_INJECT_FAILURE, 1, 1, 0))
                side[5].command(CommandLong((101.0, 4.0, 0.0, 60.0, 0.0, 0.0, 0.0), MAV_CMD_INJECT_FAILURE, 1, 1, 0))
                assert side[0].faults.any and side[5].faults.any
        for ex, c in zip(alone, ctrls):
            assert ex.answer(c)
        stepper.answer(grouped, ctrls)
        for a, g in zip(alone, grouped):
            assert a.frames == g.frames and bits(a.x) == bits(g.x)
            a.prepare()
            g.prepare()
    assert stepper.block_steps > 7 * 450  # the still-air block and the moving-air block
    for a, g in zip(alone, grouped):
        a.truth.close()
        g.truth.close()
        assert a.truth.path.read_bytes() == g.truth.path.read_bytes()

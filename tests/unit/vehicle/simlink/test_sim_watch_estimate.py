"""A new simulation is the simulator's event, never the estimate's (``sim_watch``).

A controller flying on the EKF, fed the real simulator's frames in one process: an estimate
that jumps (the EKF reset onto GPS after dead reckoning, as PX4's EKF2 does) is the same
flight, so the vehicle stays armed and flying; the simulator's own vehicle jumping is a new
simulation."""
from __future__ import annotations

import math

from _ekf_vehicle import RATE_HZ, flying_ekf_vehicle

from mavreact.vehicle.simlink.watch import JUMP_SLACK_M, simulator_position_m
from sitl.geodesy import DEFAULT_HOME, Home, metres_per_degree
from sitl.local_geodetic import LocalGeodetic
from sitl.units import deg_to_e7, m_to_mm


def test_an_estimate_jump_is_the_same_flight():
    v, ex, run, texts = flying_ekf_vehicle()
    ekf = v.estimator.ekf
    jump_m = 40.0
    assert jump_m > JUMP_SLACK_M + 100.0 / RATE_HZ  # beyond what sim_watch lets the simulator move
    ekf.reset_horizontal_position(ekf.p[0] + jump_m, ekf.p[1], 1.0)
    run(2.0)
    assert not [t for t in texts if "new simulation" in t]
    assert v.autopilot.armed
    assert -ex.x[2] > 2.0, "the vehicle came down after the estimate's jump"


def test_the_simulators_jump_is_a_new_simulation():
    v, ex, run, texts = flying_ekf_vehicle()
    ex.x = (ex.x[0] + 40.0,) + tuple(ex.x[1:])  # the simulator's vehicle somewhere else: not this flight
    ex.frames = ex._build_frames()
    run(0.1)
    assert [t for t in texts if t.startswith("new simulation (the position jumped 40.0 m")]
    assert not v.autopilot.armed


def test_simulator_position_differences_are_distances():
    """Two HIL_STATE_QUATERNION fixes 100 m apart (north, east, up) differ by 100 m on the plane,
    to 0.05 m (WGS-84 through sitl's geodesy as the reference)."""
    home = Home(*DEFAULT_HOME)
    geo, scale = LocalGeodetic(home), metres_per_degree(home.lat_deg)

    def fix(n, e, d):
        lat, lon, alt = geo.to_geodetic(n, e, d)
        return simulator_position_m(deg_to_e7(lat), deg_to_e7(lon), m_to_mm(alt), scale)

    origin = fix(0.0, 0.0, -10.0)
    for offset in ((100.0, 0.0, 0.0), (0.0, 100.0, 0.0), (0.0, 0.0, -100.0), (60.0, -80.0, 0.0)):
        moved = fix(offset[0], offset[1], -10.0 + offset[2])
        assert abs(math.dist(origin, moved) - 100.0) < 0.05


def test_a_restarted_simulator_is_said_at_once_and_the_ekf_aligns_again():
    """Sim time going back on the EKF: disarmed and said at the first state of the new simulation,
    and the filter restarted once (not at every state of its alignment): running within 2 s."""
    from sitl.exchange import Exchange, SitlConfig
    from sitl.wire import Controls

    v, ex, run, texts = flying_ekf_vehicle()
    new = Exchange(SitlConfig(sensors="realistic", seed=8, speed=None))  # a new simulator at t = 0
    controls = []
    v.sim.send_controls = lambda t, motors, armed, aux=None: controls.append(
        Controls(t, tuple(motors) + (0.0,) * 12, 129 if armed else 0, 1))
    v._on_sim_readable(new.frames)
    assert new.answer(controls.pop())
    assert not v.autopilot.armed
    assert [t for t in texts if t.startswith("new simulation (sim time went back")]
    for _ in range(2 * RATE_HZ):
        v._on_sim_readable(new.frames)
        assert new.answer(controls.pop())
    assert v.estimator.ekf is not None, "the EKF did not align again on the new simulation"

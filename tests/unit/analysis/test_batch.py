"""The batch simulator is the single-vehicle simulator, N times: same equations, same RK4."""
from __future__ import annotations

import numpy as np
import pytest

from mavreact.analysis.batch import BatchSimulator, LoopSetup, Workers, split, stack_states
from mavreact.analysis.roa import make_setup
from mavreact.control.law import control_from_state
from mavreact.control.mixer import mix
from sitl.simulator import Simulator

TOL = 1e-9
N_VEHICLES = 5
N_STEPS = 400


def random_states(setup: LoopSetup, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.standard_normal((4, n))
    q /= np.linalg.norm(q, axis=0)
    x = stack_states(rng.uniform(-3, 3, (3, n)), q, rng.uniform(-2, 2, (3, n)), rng.uniform(-2, 2, (3, n)), setup)
    if setup.n_states == 17:
        x[13:] = rng.uniform(0.0, setup.airframe.rotor_speed_max_rad_s, (4, n))
    return x


def scalar_command(x: tuple, setup: LoopSetup) -> tuple:
    """One vehicle's command computed with scalar maths straight from the law and mixer."""
    a = setup.airframe
    c = control_from_state(x, setup.reference, setup.gains, a.mass_kg, a.gravity_m_s2)
    if setup.actuators.value == "motors":
        return mix(*c, setup.geometry)
    t = c[0] if setup.max_thrust_n is None else min(c[0], setup.max_thrust_n)
    return (t, c[1], c[2], c[3])


def single_vehicle_final(setup: LoopSetup, x0: np.ndarray, n_steps: int) -> np.ndarray:
    sim = Simulator(airframe=setup.airframe, actuators=setup.actuators, ground=setup.ground,
                    physics_rate_hz=setup.physics_rate_hz, state=x0)
    for _ in range(n_steps // setup.control_every):
        sim.step(scalar_command(sim.x, setup), setup.control_every)
    return np.array(sim.x)


@pytest.mark.parametrize("setup", [
    make_setup(actuators="ideal"),
    make_setup(actuators="ideal", thrust_law="proj", saturation="hard", max_thrust_ratio=1.5),
    make_setup(actuators="motors"),
    LoopSetup(actuators="motors", control_every=4),
], ids=["ideal", "ideal-proj-hard-limited", "motors", "motors-250Hz-control"])
def test_that_every_vehicle_of_a_batch_follows_the_single_vehicle_simulator(setup):
    x0 = random_states(setup, N_VEHICLES, seed=7)
    batch = BatchSimulator(setup, x0)
    batch.step(N_STEPS)
    assert batch.t_s == pytest.approx(N_STEPS * setup.dt_s)
    got = batch.x
    for j in range(N_VEHICLES):
        want = single_vehicle_final(setup, x0[:, j], N_STEPS)
        np.testing.assert_allclose(got[:, j], want, rtol=0, atol=TOL)
    # the loop did something: the states moved well away from where they started
    assert np.abs(got - x0).max() > 0.1


def test_that_ground_contact_in_a_batch_matches_the_single_vehicle_simulator():
    setup = make_setup().replace(ground=True)
    x0 = np.zeros((13, 3))
    x0[3] = 1.0
    x0[2] = [-0.05, -0.5, 0.0]   # just above, higher, on the ground
    x0[9] = [2.0, 4.0, 0.0]      # falling at 2 and 4 m/s
    batch = BatchSimulator(setup, x0)
    batch.step(300)
    for j in range(3):
        np.testing.assert_allclose(batch.x[:, j], single_vehicle_final(setup, x0[:, j], 300), rtol=0, atol=TOL)


def test_that_a_thrust_limit_clips_the_ideal_collective_thrust():
    setup = make_setup(max_thrust_ratio=1.2)
    a = setup.airframe
    x0 = np.zeros((13, 1))
    x0[3] = 1.0
    x0[2] = 50.0  # 60 m below the set-point: the law asks for far more than 1.2 m g
    from mavreact.analysis.batch import command
    t = command(tuple(x0), setup)[0]
    assert t[0] == pytest.approx(1.2 * a.mass_kg * a.gravity_m_s2)


def test_that_motors_with_a_thrust_ratio_get_the_matching_rotor_speed_limit():
    setup = make_setup(actuators="motors", max_thrust_ratio=1.5)
    assert setup.airframe.thrust_to_weight == pytest.approx(1.5)
    assert setup.geometry.rotor_speed_max_rad_s == setup.airframe.rotor_speed_max_rad_s


def test_that_bad_shapes_and_setups_are_refused():
    setup = make_setup(actuators="motors")
    with pytest.raises(ValueError, match=r"\(17, N\)"):
        BatchSimulator(setup, np.zeros((13, 4)))
    with pytest.raises(ValueError, match="max_thrust_n"):
        LoopSetup(actuators="motors", max_thrust_n=50.0)
    with pytest.raises(ValueError, match="control_every"):
        LoopSetup(control_every=0)
    with pytest.raises(ValueError, match="thrust ratio"):
        make_setup(max_thrust_ratio=0.9)


def test_that_split_covers_every_vehicle_once():
    for n, parts in [(10, 3), (10_000, 2), (1, 4), (7, 7)]:
        chunks = split(n, parts)
        covered = np.concatenate([np.arange(n)[c] for c in chunks])
        assert covered.tolist() == list(range(n))
        sizes = [c.stop - c.start for c in chunks]
        assert max(sizes) - min(sizes) <= 1


def _square(a):
    return a * a


def test_that_worker_processes_return_what_the_serial_map_does():
    args = [(np.arange(5.0) + k,) for k in range(3)]
    with Workers(2) as pool:
        parallel = pool.map(_square, args)
    serial = [_square(*a) for a in args]
    for p, s in zip(parallel, serial):
        np.testing.assert_array_equal(p, s)

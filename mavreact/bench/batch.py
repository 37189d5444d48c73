"""``mavreact bench batch``: vehicle-steps per second of the vectorised batch simulator.

``--vehicles`` vehicles (default 10,000) fly closed loop (controller every 1 kHz step, held
over the step) from attitudes uniform on SO(3) with rates up to 2 rad/s, the region-of-
attraction workload. The batch is split across ``--workers`` processes (default one per CPU)
and timed in this process around the whole parallel run; the one-process figure is reported
beside it. Figures are medians over ``--repeats`` runs.
"""
from __future__ import annotations

import statistics
import time

TARGET_VEHICLE_STEPS_PER_S = 5_000_000


def add_arguments(parser) -> None:
    parser.add_argument("--vehicles", type=int, default=10_000, help="vehicles in the batch (default 10000)")
    parser.add_argument("--steps", type=int, default=200, help="physics steps per run (default 200)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per configuration (default 5)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: one per CPU)")


def fly_chunk(actuators: str, first: int, count: int, steps: int) -> float:
    """Fly vehicles ``first..first+count-1`` of the seeded batch for ``steps`` steps; returns
    the worker's own seconds (for information: the figure uses the parent's wall time)."""
    from mavreact.analysis.roa import RoaConfig, make_setup, sample_initial_states

    setup = make_setup(actuators=actuators)
    x0, _ = sample_initial_states(RoaConfig(samples=first + count, seed=1), setup)
    from mavreact.analysis.batch import BatchSimulator

    sim = BatchSimulator(setup, x0[:, first:])
    t0 = time.perf_counter()
    sim.step(steps)
    return time.perf_counter() - t0


def vehicle_steps_per_s(pool, actuators: str, vehicles: int, steps: int, parts: int) -> float:
    from mavreact.analysis.batch import split

    chunks = split(vehicles, parts)
    t0 = time.perf_counter()
    pool.map(fly_chunk, [(actuators, c.start, c.stop - c.start, steps) for c in chunks])
    return vehicles * steps / (time.perf_counter() - t0)


def run(args) -> dict:
    from mavreact.analysis.batch import Workers, default_workers
    from mavreact.errors import UserError

    workers = default_workers() if args.workers is None else args.workers
    if min(args.vehicles, args.steps, args.repeats, workers) < 1:
        raise UserError("--vehicles, --steps, --repeats and --workers must be >= 1")
    parallel, single = {}, {}
    for act in ("ideal", "motors"):
        with Workers(workers) as pool:
            pool.map(fly_chunk, [(act, 0, 8, 1)] * workers)  # start the processes
            parallel[act] = [vehicle_steps_per_s(pool, act, args.vehicles, args.steps, workers)
                             for _ in range(args.repeats)]
        with Workers(1) as pool:
            single[act] = [vehicle_steps_per_s(pool, act, args.vehicles, args.steps, 1)
                           for _ in range(args.repeats)]
    med = {act: statistics.median(v) for act, v in parallel.items()}
    med1 = {act: statistics.median(v) for act, v in single.items()}
    slowest = min(med.values())
    return {
        "benchmark": "batch",
        "vehicle_steps_per_s": slowest,
        "vehicle_steps_per_s_by_actuators": med,
        "one_process_vehicle_steps_per_s_by_actuators": med1,
        "target_vehicle_steps_per_s": TARGET_VEHICLE_STEPS_PER_S,
        "meets_target": slowest >= TARGET_VEHICLE_STEPS_PER_S,
        "vehicles": args.vehicles,
        "steps": args.steps,
        "workers": workers,
        "repeats": args.repeats,
        "runs": {"parallel": parallel, "one_process": single},
        "what": "median vehicle-steps/s of the numpy batch (controller + one 1 kHz RK4 step per "
                "vehicle-step) split across worker processes; vehicle_steps_per_s is the slower "
                "actuator model",
    }

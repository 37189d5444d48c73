"""``mavreact bench model``: one vehicle, closed loop, controller once per 1 kHz RK4 step.

The loop is what the sim link runs per physics step, in one process: the controller on the
state (plus the mixer for the motors model), then ``sitl.simulator.Simulator.step`` (one RK4
step, renormalisation, ground contact). The vehicle flies the paper's case 1 from rest, once
per controller (``reactive``, ``reactive-ff``, ``se3``; ``--controllers`` picks). Figures are
medians over ``--repeats`` runs of ``--steps`` steps; ``steps_per_s`` is the slowest
controller and actuator model. Wall time is the figure (and the target); the same runs'
process CPU time is reported beside it (``cpu_steps_per_s_by_controller_and_actuators``),
which other work on a shared machine does not inflate.
"""
from __future__ import annotations

import statistics
import time

TARGET_STEPS_PER_S = 20_000


def add_arguments(parser) -> None:
    parser.add_argument("--steps", type=int, default=20_000, help="closed-loop steps per run (default 20000)")
    parser.add_argument("--repeats", type=int, default=5, help="runs per actuator model (default 5)")
    parser.add_argument("--controllers", default="reactive,reactive-ff,se3", metavar="A,B,...",
                        help="controllers to time (default reactive,reactive-ff,se3)")


def closed_loop_steps_per_s(actuators: str, steps: int, controller: str = "reactive") -> float:
    """Closed-loop steps per second of wall time for one run of ``steps`` steps."""
    return closed_loop_rates(actuators, steps, controller)[0]


def closed_loop_rates(actuators: str, steps: int, controller: str = "reactive") -> tuple:
    """(wall, CPU) closed-loop steps per second for one run of ``steps`` steps."""
    from mavreact.control.controllers import make_law
    from mavreact.control.gains import CASE1
    from mavreact.control.law import Reference, control_from_state
    from mavreact.control.mixer import MixerGeometry, mix
    from sitl.simulator import Simulator

    sim = Simulator(actuators=actuators)
    a = sim.airframe
    ref = Reference(pos_ned_m=(5.0, 5.0, -10.0))
    geo = MixerGeometry(a.thrust_coefficient_n_per_rad_s2, a.torque_coefficient_nm_per_rad_s2,
                        a.arm_length_m, a.rotor_speed_min_rad_s, a.rotor_speed_max_rad_s)
    mass, g = a.mass_kg, a.gravity_m_s2
    motors = actuators == "motors"
    step = sim.step
    wall, cpu = time.perf_counter, time.process_time
    if controller == "reactive":  # the paper's law called as the vehicle always has
        t0, c0 = wall(), cpu()
        for _ in range(steps):
            c = control_from_state(sim.x, ref, CASE1, mass, g)
            step(mix(c[0], c[1], c[2], c[3], geo) if motors else c, 1)
        return steps / (wall() - t0), steps / max(cpu() - c0, 1e-9)
    law = make_law(controller)
    t0, c0 = wall(), cpu()
    for _ in range(steps):
        x = sim.x
        c = law(x[0:3], x[7:10], x[3:7], x[10:13], ref, mass, g)
        step(mix(c[0], c[1], c[2], c[3], geo) if motors else c, 1)
    return steps / (wall() - t0), steps / max(cpu() - c0, 1e-9)


def run(args) -> dict:
    from mavreact.errors import UserError

    if args.steps < 1 or args.repeats < 1:
        raise UserError("--steps and --repeats must be >= 1")
    from mavreact.commands.compare import parse_controllers
    controllers = parse_controllers(getattr(args, "controllers", "reactive,reactive-ff,se3"))
    by_ctrl = {}
    for ctrl in controllers:
        rates = {act: [closed_loop_rates(act, args.steps, ctrl) for _ in range(args.repeats)]
                 for act in ("ideal", "motors")}
        runs = {act: [w for w, _ in v] for act, v in rates.items()}
        by_ctrl[ctrl] = {"runs": runs, "medians": {act: statistics.median(v) for act, v in runs.items()},
                         "cpu": {act: statistics.median(c for _, c in v) for act, v in rates.items()}}
    medians = by_ctrl[controllers[0]]["medians"]
    slowest = min(min(c["medians"].values()) for c in by_ctrl.values())
    runs = by_ctrl[controllers[0]]["runs"]
    return {
        "benchmark": "model",
        "steps_per_s": slowest,
        "steps_per_s_by_controller": {c: min(v["medians"].values()) for c, v in by_ctrl.items()},
        "steps_per_s_by_controller_and_actuators": {c: v["medians"] for c, v in by_ctrl.items()},
        "steps_per_s_by_actuators": medians,
        "cpu_steps_per_s_by_controller_and_actuators": {c: v["cpu"] for c, v in by_ctrl.items()},
        "target_steps_per_s": TARGET_STEPS_PER_S,
        "meets_target": slowest >= TARGET_STEPS_PER_S,
        "physics_rate_hz": 1000.0,
        "steps": args.steps,
        "repeats": args.repeats,
        "runs": runs,
        "what": "median closed-loop steps/s, one vehicle: the controller (+ mixer for motors) "
                "then one 1 kHz RK4 step; steps_per_s is the slowest controller and actuator model "
                "(steps_per_s_by_actuators and runs: the first controller's); cpu_*: the same runs "
                "over process CPU time",
    }

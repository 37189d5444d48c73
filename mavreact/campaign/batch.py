"""``campaign --mode batch``: the runs flown in-process, many at once, on numpy rows over the runs.

For when thousands of runs matter more than the protocol. No MAVLink, no processes, no sensors
or estimator: each run is the plant (``sitl.model``, the motors and the ground, stepped by
``analysis.batch.BatchSimulator``: RK4 at 250 Hz, where the lockstep simulator steps at 1000 Hz,
which gives the same figures to 1e-8 m) under its controller (``control.controllers`` with the
run's parameters, at 250 Hz, mixed by ``control.mixer``) flying its mission. All runs of a
process share one plant; each group of one controller and parameter set gets its law on its
rows. The runs are cut into one piece per worker process (``analysis.batch.Workers``).

The mission sequencer is vectorised over the runs (:mod:`.sequencer`): the stages the vehicle's
mission executor builds, run for N runs at once.

What a batch run shares with a lockstep one (``SHARED``) and leaves empty: see ``docs/campaigns.md``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .sequencer import DESCEND, Sequencer, param_table, plan_mission
from .spec import Run

CONTROL_RATE_HZ = 250.0
PHYSICS_RATE_HZ = 250.0  # one RK4 step a control step: the demo and case 1 flown at 1000 Hz agree to 1e-8 m, 1e-7 J
SLACK_S = 60.0  # sim time a run may take beyond twice its planned time before it is called failed
HEADING_NED = (1.0, 0.0)  # the vehicle holds the heading it armed with (RCT_YAW_HOLD 1; it starts facing north)
# the table's columns a batch run fills (the others are left empty)
SHARED = ("status", "completed", "reason", "items_reached", "items_total", "sim_time_s", "rms_error_m", "max_error_m",
          "final_error_m", "max_rate_rad_s", "time_rate_over_bound_s", "max_torque_nm", "time_saturated_s",
          "rotor_energy_j", "distance_flown_m", "landing_error_m", "wall_s")


LIMIT_PREFIXES = ("MPC_", "NAV_")  # the mission's limits: they shape the plan, not the law


def group_key(run: Run) -> tuple:
    """Runs of one key fly one law: the controller and the parameters of its gains."""
    return (run.controller, tuple((n, v) for n, v in run.parameters if not n.startswith(LIMIT_PREFIXES)))


def _law_of(run: Run):
    """(law, mixer geometry, rate bound α/k_ω) of the run's controller with its parameters,
    as the vehicle's parameter table builds them."""
    from mavreact.control.controllers import ControllerConfig
    table = param_table(run.parameters)
    base = table.controller
    config = ControllerConfig(run.controller, base.gains, base.feedforward, base.se3)
    return config.law, table.mixer_geometry, config.gains.alpha / config.gains.k_omega


def fly_runs(runs: list[Run], physics_rate_hz: float = PHYSICS_RATE_HZ) -> list[dict]:
    """Fly ``runs`` together, one plant for all; each group of one controller and parameter set
    gets its law on its own rows at every control step. Their rows (``SHARED`` filled)."""
    import time

    from mavreact.analysis.batch import BatchSimulator, LoopSetup
    from mavreact.control.law import Reference
    from mavreact.control.mixer import mix, rotor_power_w
    from mavreact.flightlog.report import MOTOR_DRIVING, MOTOR_HIGH, MOTOR_LOW
    from sitl.mathops import ARRAY
    from sitl.simulator import Actuators

    t_wall = time.monotonic()
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(runs):
        groups.setdefault(group_key(r), []).append(i)
    laws = [(np.array(idx), *_law_of(runs[idx[0]])) for idx in groups.values()]  # the gains of the group's key
    geo = laws[0][2]
    cache: dict[tuple, object] = {}  # one plan per mission and limits
    plans = [cache.setdefault(k, plan_mission(*k)) if k not in cache else cache[k]
             for k in ((r.mission, tuple((n, v) for n, v in r.parameters if n.startswith(LIMIT_PREFIXES)))
                       for r in runs)]
    seq = Sequencer(plans)
    n = len(runs)
    setup = LoopSetup(actuators=Actuators.MOTORS, physics_rate_hz=physics_rate_hz, ground=True)
    a = setup.airframe
    x0 = np.zeros((setup.n_states, n))
    x0[3] = 1.0  # level, at home on the ground, rotors still
    sim = BatchSimulator(setup, x0)
    every = max(1, int(round(physics_rate_hz / CONTROL_RATE_HZ)))
    dt = every / physics_rate_hz
    bound = np.zeros(n)
    for idx, _law, _geo, b in laws:
        bound[idx] = b
    t_max = max(p.planned_s for p in plans) * 2.0 + SLACK_S
    heading = (np.full(n, HEADING_NED[0]), np.full(n, HEADING_NED[1]))
    err2, err_n = np.zeros(n), np.zeros(n)
    err_max, err_final = np.zeros(n), np.full(n, np.nan)
    w_max, over_s, tau_max, sat_s, energy, dist = (np.zeros(n) for _ in range(6))
    crashed = np.zeros(n, dtype=bool)
    landing_error = np.full(n, np.nan)
    x = sim.rows
    last_p = np.zeros((n, 3))
    t = 0.0
    with np.errstate(all="ignore"):
        while t <= t_max:
            pos = np.column_stack(x[0:3])
            vel = np.column_stack(x[7:10])
            flying = ~seq.finished & ~crashed
            bad = flying & ~np.all(np.isfinite(np.vstack(x[:13])), axis=0)
            crashed |= bad
            flying &= ~bad
            if not flying.any():
                break
            was_landing = seq.landing.copy()
            p, v, acc, j, s = seq.reference(t, pos, vel)
            just_done = flying & seq.finished & (seq._current(seq.kind) == DESCEND)
            if just_done.any():  # touchdown of a landing: how far from the landing point
                here = np.linalg.norm(pos[:, 0:2] - seq._current(seq.start)[:, 0:2], axis=1)
                landing_error = np.where(just_done, here, landing_error)
            flying &= ~seq.finished
            ref = Reference(tuple(p.T), tuple(v.T), tuple(acc.T), heading, 0.0, tuple(j.T), tuple(s.T))
            if len(laws) == 1:
                c = laws[0][1](x[0:3], x[7:10], x[3:7], x[10:13], ref, a.mass_kg, a.gravity_m_s2, ARRAY)
                cmd = (c.thrust_n, c.tau_x_nm, c.tau_y_nm, c.tau_z_nm)
            else:
                cmd = tuple(np.zeros(n) for _ in range(4))
                for idx, law, _geo, _b in laws:
                    sub = [xi[idx] for xi in x]
                    r = Reference(*(tuple(ci[idx] for ci in f) if isinstance(f, tuple) else f for f in ref))
                    c = law(sub[0:3], sub[7:10], sub[3:7], sub[10:13], r, a.mass_kg, a.gravity_m_s2, ARRAY)
                    for col, part in zip(cmd, (c.thrust_n, c.tau_x_nm, c.tau_y_nm, c.tau_z_nm)):
                        col[idx] = part
            u = mix(*cmd, geo, ARRAY)
            scored = flying & ~was_landing
            e = np.linalg.norm(p - pos, axis=1)
            err2 += np.where(scored, e * e, 0.0)
            err_n += scored
            err_max = np.where(scored, np.maximum(err_max, e), err_max)
            err_final = np.where(scored, e, err_final)
            w = np.sqrt(x[10] ** 2 + x[11] ** 2 + x[12] ** 2)
            w_max = np.where(flying, np.maximum(w_max, w), w_max)
            over_s += np.where(flying & (w > bound), dt, 0.0)
            tq = np.sqrt(cmd[1] ** 2 + cmd[2] ** 2 + cmd[3] ** 2)
            tau_max = np.where(flying, np.maximum(tau_max, tq), tau_max)
            um = np.vstack(u)
            hi, lo = um.max(axis=0), um.min(axis=0)
            sat_s += np.where(flying & ((hi >= MOTOR_HIGH) | ((lo <= MOTOR_LOW) & (hi > MOTOR_DRIVING))), dt, 0.0)
            energy += np.where(flying, rotor_power_w(um.T, geo) * dt, 0.0)
            dist += np.where(flying, np.linalg.norm(pos - last_p, axis=1), 0.0)
            last_p = pos
            # finished runs rest with their rotors stopped (disarmed), crashed ones are left alone
            hold = tuple(np.where(flying, ui, 0.0) for ui in u)
            x = sim.hold(hold, every)
            t += dt
    wall_s = time.monotonic() - t_wall
    rows = []
    for i, run in enumerate(runs):
        done = bool(seq.finished[i])
        status = "complete" if done else ("crashed" if crashed[i] else "failed")
        reason = ("mission complete (batch)" if done else "the state became non-finite" if crashed[i]
                  else f"the mission did not end within {t_max:.0f} s of sim time")
        rms = float(np.sqrt(err2[i] / err_n[i])) if err_n[i] else None
        rows.append(batch_row(run, {
            "status": status, "completed": done, "reason": reason, "items_reached": int(seq.items_reached[i]),
            "items_total": plans[i].items_total,
            "sim_time_s": round(float(seq.finished_s[i]), 3) if done else None, "rms_error_m": rms,
            "max_error_m": float(err_max[i]) if err_n[i] else None,
            "final_error_m": float(err_final[i]) if err_n[i] else None, "max_rate_rad_s": float(w_max[i]),
            "time_rate_over_bound_s": float(over_s[i]), "max_torque_nm": float(tau_max[i]),
            "time_saturated_s": float(sat_s[i]), "rotor_energy_j": float(energy[i]),
            "distance_flown_m": float(dist[i]),
            "landing_error_m": float(landing_error[i]) if np.isfinite(landing_error[i]) else None,
            "wall_s": round(wall_s / n, 4)}))
    return rows


def batch_row(run: Run, metrics: dict) -> dict:
    """A row of the campaign's table: the run, the ``SHARED`` metrics, the other columns empty."""
    from .run import COLUMNS, error_row
    row = error_row(run, "", 1)
    row.update({k: None for k in COLUMNS if k in SHARED})
    row.update(metrics)
    row.update({"attempts": 1, "host": "batch", "command": run.command()})
    return row


def chunks(runs: list[Run], workers: int) -> list[list[Run]]:
    """The runs dealt round-robin into ``workers`` pieces (every piece is one process's batch):
    a spec's runs vary its missions slowest, so contiguous pieces would give one process all the
    long missions."""
    return [p for p in (runs[k::workers] for k in range(max(1, workers))) if p]


def fly_batch(runs: list[Run], workers: int = 1) -> list[dict]:
    """The rows of ``runs`` flown in batch (in the order given)."""
    from mavreact.analysis.batch import Workers
    with Workers(workers) as pool:
        results = pool.map(fly_runs, [(c,) for c in chunks(runs, workers)])
    by_id = {row["run_id"]: row for rows in results for row in rows}
    return [by_id[r.run_id] for r in runs]


def run_batch(spec, out: Path, workers: int | None = None, on_update=None) -> tuple[list[dict], object]:
    """The batch campaign of ``spec`` into ``out``: the runs without a result flown (in
    ``workers`` processes, default one per core), each result written as the engine writes it;
    every row of the spec, in spec order, and the tally."""
    import time

    from .engine import Tally, load_results, save_result, workers_default
    have = load_results(out, spec.runs)
    todo = [r for r in spec.runs if r.run_id not in have]
    tally = Tally(total=len(spec.runs), done=len(have), skipped=len(have),
                  failed=sum(1 for v in have.values() if v.get("status") != "complete"), started_s=time.monotonic())
    update = on_update or (lambda t, row: None)
    update(tally, None)
    if todo:
        tally.running = len(todo)
        update(tally, None)
        for row in fly_batch(todo, workers or workers_default()):
            save_result(out, row)
            have[row["run_id"]] = row
            tally.done += 1
            tally.running -= 1
            tally.failed += row["status"] != "complete"
            update(tally, row)
    return [have[r.run_id] for r in spec.runs if r.run_id in have], tally

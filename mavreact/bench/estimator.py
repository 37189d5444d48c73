"""``mavreact bench estimator``: where a lockstep exchange's CPU goes, piece by piece, in one process.

The x-real-time figure of ``bench lockstep`` moves with the machine's load; the CPU time of each
piece of the loop much less. This benchmark flies the EKF's seeded consistency programme
(``mavreact.analysis.estimation_flight``: 10 s on the ground, then legs and turns) for
``--sim-seconds`` on the EKF with realistic sensors, keeping the frames and the controls, then
measures each side alone with ``time.thread_time`` (CPU time of this thread: time the scheduler
gives to other processes is not counted), the timer's own cost taken off, medians of ``--repeats``:

- ``simulator_us``: the simulator answering those controls (the same flight with either
  sensors): its step per exchange (physics and frames, ``Exchange.answer``, on the lockstep's
  critical path) and ``prepare`` (the next IMU noise, drawn while the controller works), with
  ideal and with realistic sensors;
- ``controller_us``: the same frames replayed into the truth estimator and into the EKF:
  ``on_imu``, ``on_gps`` (each with its sample's decoding) and ``update`` (before the controls go out: ``critical``)
  and ``catch_up`` (the covariance work done once they are out: ``deferred``).

``ekf_extra_critical_us`` and ``realistic_extra_critical_us`` are what the EKF and the realistic
sensors add to the critical path of a cycle over truth and ideal sensors.
"""
from __future__ import annotations

import gc
import statistics
import time


def add_arguments(parser) -> None:
    parser.add_argument("--sim-seconds", type=float, default=30.0,
                        help="sim time of the seeded flight (default 30: 10 s on the ground, 20 s flying on GPS)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each measurement (default 3)")


def _timer_cost_s() -> float:
    tt = time.thread_time
    n = 2000
    t0 = tt()
    for _ in range(n):
        a = tt()
        _ = tt() - a
    return (tt() - t0) / n


def record_flight(n: int, seed: int = 0) -> tuple[list, list]:
    """Fly the programme ``n`` exchanges on the EKF with realistic sensors, in one process;
    returns the frames the controller received and the controls it answered."""
    from mavreact.analysis.estimation_flight import PROGRAMME, feed_estimator, programme_motors
    from mavreact.estimation.estimator import EkfEstimator
    from mavreact.vehicle.services.params import ParamTable
    from sitl.exchange import Exchange, SitlConfig
    from sitl.wire import Controls, StateReader

    ex = Exchange(SitlConfig(sensors="realistic", seed=seed, speed=None))
    params = ParamTable()
    est = EkfEstimator(ex.config.home, params)
    reader = StateReader()
    gains, geo, mass = params.gains, params.mixer_geometry, params.mass_kg
    legs = list(PROGRAMME)
    frames, controls = [], []
    for _ in range(n):
        frames.append(ex.frames)
        state = feed_estimator(est, reader, ex.frames)
        motors = programme_motors(legs, ex.time_usec * 1e-6, state, gains, geo, mass)
        controls.append(Controls(ex.time_usec, motors, 0, 1))
        ex.answer(controls[-1])
    return frames, controls


def simulator_pass(sensors: str, controls, seed: int = 0) -> tuple[float, float]:
    """The simulator alone answering the recorded ``controls`` (the same flight with either
    sensors: the physics sees only the controls); CPU seconds of the steps and of prepare."""
    from sitl.exchange import Exchange, SitlConfig

    ex = Exchange(SitlConfig(sensors=sensors, seed=seed, speed=None))
    prepare = getattr(ex, "prepare", None)  # (getattr: the same bench measures a tree without it)
    tt = time.thread_time
    step_s = prepare_s = 0.0
    for c in controls:
        a = tt()
        ex.answer(c)
        step_s += tt() - a
        if prepare is not None:
            a = tt()
            prepare()
            prepare_s += tt() - a
    return step_s, prepare_s


def controller_pass(frames, kind: str) -> dict:
    """Replay ``frames`` into the truth estimator or the EKF; CPU seconds of each piece and the
    number of calls of each."""
    from mavreact.estimation.estimator import EkfEstimator
    from mavreact.estimation.state import Estimator
    from mavreact.vehicle.services.params import ParamTable
    from mavreact.vehicle.simlink.sensors import gps_from_hil, imu_from_hil
    from sitl.geodesy import DEFAULT_HOME, Home
    from sitl.wire import HilGps, HilSensor, StateReader

    reader = StateReader()
    decoded = [reader.feed(f) for f in frames]
    home = Home(*DEFAULT_HOME)
    est = EkfEstimator(home, ParamTable()) if kind == "ekf" else Estimator(home)
    tt = time.thread_time
    catch_up = getattr(est, "catch_up", None)
    s = dict.fromkeys(("on_imu", "on_gps", "update", "catch_up"), 0.0)
    calls = dict.fromkeys(s, 0)
    on_imu, on_gps, update = est.on_imu, est.on_gps, est.update
    decode = est.reads_sensors  # as the vehicle: samples are decoded only for an estimator that reads them
    for msgs in decoded:
        for m in msgs:
            k = m.__class__
            a = tt()
            if k is HilSensor:  # the sample decoded as the vehicle decodes it, inside the timing
                name = "on_imu"
                if decode:
                    on_imu(imu_from_hil(m))
            elif k is HilGps:
                name = "on_gps"
                if decode:
                    on_gps(gps_from_hil(m))
            else:
                name = "update"
                update(m)
            s[name] += tt() - a
            calls[name] += 1
        if catch_up is not None:
            a = tt()
            catch_up()
            s["catch_up"] += tt() - a
            calls["catch_up"] += 1
    return {"seconds": s, "calls": calls}


def run(args) -> dict:
    from mavreact.errors import UserError

    if not args.sim_seconds > 0 or args.repeats < 1:
        raise UserError("--sim-seconds must be > 0 and --repeats >= 1")
    n = max(1, int(round(args.sim_seconds * 250)))
    gc.collect()
    gc.freeze()
    try:
        cost = _timer_cost_s()
        frames, controls = record_flight(n)
        sim = {}
        for sensors in ("ideal", "realistic"):
            runs = []
            for _ in range(args.repeats):
                step_s, prep_s = simulator_pass(sensors, controls)
                runs.append(((step_s - n * cost) / n * 1e6, (prep_s - n * cost) / n * 1e6 if prep_s else 0.0))
            sim[sensors] = {"step": round(statistics.median(r[0] for r in runs), 2),
                            "prepare": round(max(0.0, statistics.median(r[1] for r in runs)), 2)}
        ctl = {}
        for kind in ("truth", "ekf"):
            per = []
            for _ in range(args.repeats):
                p = controller_pass(frames, kind)
                per.append({k: (v - p["calls"][k] * cost) / n * 1e6 for k, v in p["seconds"].items()})
            med = {k: max(0.0, statistics.median(r[k] for r in per)) for k in per[0]}
            ctl[kind] = {"on_imu": round(med["on_imu"], 2), "on_gps": round(med["on_gps"], 2),
                         "update": round(med["update"], 2),
                         "critical": round(med["on_imu"] + med["on_gps"] + med["update"], 2),
                         "deferred": round(med["catch_up"], 2)}
    finally:
        gc.unfreeze()
    return {
        "exchanges": n,
        "sim_seconds": round(n / 250.0, 3),
        "clock": "thread_time",
        "simulator_us": sim,
        "controller_us": ctl,
        "ekf_extra_critical_us": round(ctl["ekf"]["critical"] - ctl["truth"]["critical"], 2),
        "realistic_extra_critical_us": round(sim["realistic"]["step"] - sim["ideal"]["step"], 2),
    }

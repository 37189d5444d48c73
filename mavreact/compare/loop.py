"""``mavreact compare --loop``: the same comparison flown through the real two processes.

Each controller flies the reference as a mission with ``mavreact fly --speed max --controller
NAME`` (a simulator and a controller process in lockstep over the sim link, the ground over
MAVLink UDP). ``case1`` and ``case2`` are flown as their mission files
(``mission_files/paper_case1.waypoints``, ``paper_case2.waypoints``), ``circle:R,V`` as a loiter
mission written next to the results (take off to 10 m, cruise V, one minute of turns of radius
R, land). The same mission is flown in-process by the mission executor
(``mavreact.compare.run.fly_mission``), and both sides are scored by the same function from the
same kind of rows: the controller's own ``law.csv`` (reference, commanded thrust and torque) and
the simulator's ``truth.csv`` for the flight, the in-process log for the other. The two agree
when every figure is within ``AGREE_REL`` (or ``AGREE_ABS_M`` for the errors): the lockstep
flight sees the state through MAVLink's integer scalings (about 1 cm, 1 cm/s), and its mission
starts when the ground arms it.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from mavreact.errors import OperationFailed, UserError

AGREE_REL = 0.10
AGREE_ABS_M = 0.01
AGREE_ABS = {"omega_max_rad_s": 0.05, "tau_max_nm": 0.1, "saturated_s": 0.1, "duration_s": 1.0}
FLY_TIMEOUT_S = 900.0
CIRCLE_HEIGHT_M = 10.0
CIRCLE_TURNING_S = 60.0


def circle_mission(path: Path, radius_m: float, speed_m_s: float) -> Path:
    """A QGC WPL 110 loiter mission (local NED frame): take off to 10 m, cruise speed V, turns
    of radius R counter-clockwise (the paper's direction) for about a minute, land."""
    from sitl.geodesy import DEFAULT_HOME
    turns = max(1.0, round(CIRCLE_TURNING_S * speed_m_s / (2 * math.pi * radius_m), 1))
    lat, lon, alt = DEFAULT_HOME
    rows = [
        (0, 1, 0, 16, 0, 0, 0, 0, lat, lon, alt),
        (1, 0, 1, 22, 0, 0, 0, 0, 0, 0, -CIRCLE_HEIGHT_M),
        (2, 0, 2, 178, 1, speed_m_s, -1, 0, 0, 0, 0),
        (3, 0, 1, 18, turns, 0, -radius_m, 0, 0, 0, -CIRCLE_HEIGHT_M),
        (4, 0, 1, 21, 0, 0, 0, 0, 0, 0, 0),
    ]
    text = "QGC WPL 110\n" + "".join("\t".join(f"{v:.9g}" if isinstance(v, float) else str(v) for v in r) + "\t1\n"
                                      for r in rows)
    path.write_text(text, encoding="ascii")
    return path


def mission_for(reference: str, out: Path) -> Path:
    """The mission file ``--loop`` flies for ``reference``."""
    from mavreact.compare.scenarios import parse_circle
    from mavreact.fly.options import mission_files_dir, resolve_mission
    if reference in ("case1", "case2"):
        d = mission_files_dir()
        if d is None:
            raise UserError("--loop: the paper's mission files are not installed")
        return d / f"paper_{reference}.waypoints"
    if reference.startswith("circle:"):
        r, v = parse_circle(reference)
        return circle_mission(out / "circle.waypoints", r, v)
    return resolve_mission(reference)


def flight_trace(directory: Path, controller: str):
    """A ``Trace`` of a flown mission from its ``law.csv`` (50 Hz) and ``truth.csv`` (100 Hz):
    the mission rows only, scored where not landing."""
    from mavreact.compare.run import Trace
    from mavreact.flightlog.flight import load_law, load_truth
    law = load_law(directory / "law.csv")
    truth = load_truth(directory / "truth.csv")
    rows = law["mission_seq"] >= 0 if "mission_seq" in law else np.ones(len(law["t"]), dtype=bool)
    if not rows.any():
        raise OperationFailed(f"{directory}: law.csv has no mission rows")
    t = law["t"][rows]
    cols = ("px", "py", "pz", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz")
    state = np.column_stack([np.interp(t, truth["t"], truth[c]) for c in cols])
    command = np.column_stack([law[c][rows] for c in ("thrust", "tau_x", "tau_y", "tau_z")])
    pos_des = np.column_stack([law[c][rows] for c in ("pdx", "pdy", "pdz")])
    scored = law["landing"][rows] == 0 if "landing" in law else np.ones(len(t), dtype=bool)
    span = (truth["t"] >= t[0]) & (truth["t"] <= t[-1])
    w = np.linalg.norm(np.column_stack([truth[c][span] for c in ("wx", "wy", "wz")]), axis=1)
    return Trace(controller, t - t[0], state, command, pos_des, scored, float(w.max()) if w.size else 0.0,
                 float(np.linalg.norm(command[:, 1:4], axis=1).max()), float(t[-1] - t[0]))


def fly_lockstep(mission: Path, controller: str, out: Path, instance: int, weather_argv=()) -> Path:
    """``mavreact fly MISSION --speed max --controller NAME`` into ``out``; its directory.

    On ideal sensors and the true state (``--sensors ideal --estimator truth``), as the
    in-process side flies: ``fly``'s own defaults (realistic sensors, the EKF) would add the
    GPS wander's metre to one side only."""
    argv = [sys.executable, "-m", "mavreact", "fly", str(mission), "--speed", "max", "--no-dashboard", "--no-bus",
            "--sensors", "ideal", "--estimator", "truth",
            "--controller", controller, "--out", str(out), "--instance", str(instance), *weather_argv]
    try:
        done = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=FLY_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise OperationFailed(f"--loop: the {controller} flight did not end within {FLY_TIMEOUT_S:g} s") from None
    if done.returncode != 0:
        tail = done.stdout.strip().splitlines()[-1:] or ["(no output)"]
        raise OperationFailed(f"--loop: the {controller} flight failed: {tail[0]}")
    return out


def agree(a: dict, b: dict) -> dict:
    """Per figure: do the in-process ``a`` and lockstep ``b`` agree?"""
    out = {}
    for k, va in a.items():
        vb = b[k]
        tol = max(AGREE_REL * max(abs(va), abs(vb)), AGREE_ABS_M if k.endswith("_m") else AGREE_ABS.get(k, 0.0))
        out[k] = abs(va - vb) <= tol
    return out


def compare_loop(reference: str, controllers: list[str], actuators: str, noise_psd, seed: int, out: Path,
                 instance: int, figures: bool = True, weather=None, weather_argv=()) -> dict:
    """In-process and lockstep figures of every controller on ``reference`` flown as a mission,
    both in ``weather`` (the same steady wind and gusts; turbulence of the same level, but not the
    same samples: the simulator draws its own at its exchange rate)."""
    from rich.console import Console
    from rich.table import Table

    from mavreact.compare.output import write_json
    from mavreact.compare.run import METRIC_KEYS, fly_mission, metrics
    from mavreact.compare.scenarios import Scenario
    from mavreact.control.controllers import controller_bounds

    if actuators != "motors":
        print("compare --loop: the processes fly the simulator's motors; the in-process side flies motors too",
              file=sys.stderr)
    if noise_psd:
        raise UserError("--loop flies without noise (the simulator's sensor noise is another model); drop --noise")
    mission = mission_for(reference, out)
    sc = Scenario(str(mission), "mission", 0.0, mission_path=mission)
    inproc, lock, verdict, traces = {}, {}, {}, {}
    for _k, name in enumerate(controllers):
        traces[name] = fly_mission(sc, name, "motors", seed, weather)
        inproc[name] = metrics(traces[name])
        directory = fly_lockstep(mission, name, out / f"loop-{name}", instance, weather_argv)
        lock[name] = metrics(flight_trace(directory, name))
        verdict[name] = agree(inproc[name], lock[name])
    ref = {"spec": reference, "kind": "mission", "mission": str(mission), "actuators": "motors", "noise_psd": 0.0,
           "errors": "in flight (landing descent left out)",
           "bounds": {n: controller_bounds(n) for n in controllers}}
    result = {"reference": ref,
              "controllers": {n: {k: inproc[n][k] for k in METRIC_KEYS} for n in controllers},
              "lockstep": {n: {k: lock[n][k] for k in METRIC_KEYS} for n in controllers},
              "agree": {n: all(v.values()) for n, v in verdict.items()}}
    write_json(out, result)
    if figures:
        from mavreact.compare.figures import write_figures
        write_figures(traces, ref["bounds"], f"{reference} as a mission: motors, in-process", out)
    table = Table(title=f"{reference} as a mission ({mission.name}): in-process | lockstep (--speed max)",
                  title_justify="left")
    table.add_column("figure")
    for n in controllers:
        table.add_column(n, justify="right")
    for key in METRIC_KEYS:
        table.add_row(key, *[f"{inproc[n][key]:.4g} | {lock[n][key]:.4g}{'' if verdict[n][key] else ' ✗'}"
                             for n in controllers])
    table.add_row("agree", *["yes" if result["agree"][n] else "NO" for n in controllers])
    Console(file=sys.stdout, width=140).print(table)
    return result

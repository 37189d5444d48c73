"""``mavreact compare [MISSION|case1|case2|circle:R,V] --controllers ...``: the controllers on the
same plant and reference, in one process; a table, ``compare.json`` and overlay figures."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from mavreact.compare.output import write_json
from mavreact.contract import GCS_PORT_BASE, SIM_PORT_BASE
from mavreact.errors import OperationFailed, UserError
from mavreact.out_dir import writable_dir

DEFAULT_CONTROLLERS = "reactive,reactive-ff,se3"
ACTUATORS = ("ideal", "motors")


def register(sub) -> None:
    p = sub.add_parser(
        "compare", help="fly several controllers on the same plant and reference; table, JSON and figures",
        description="Fly each controller on the same plant and reference in one process and compare them: "
                    "RMS, max and final tracking error (after the first 20 s for circles, in flight for "
                    "missions, else the whole run), max |omega|, max |tau|, time saturated, rotor energy "
                    "and time to complete. Writes compare.json and overlay figures into --out.")
    p.add_argument("reference", nargs="?", default="demo.waypoints", metavar="REFERENCE",
                   help="case1, case2 (the paper's cases), circle:R,V (a circle of R m at V m/s, started on "
                        "it), or a mission file / sample name (default: demo.waypoints)")
    p.add_argument("--controllers", default=DEFAULT_CONTROLLERS, metavar="A,B,...",
                   help=f"comma-separated controllers to fly (default {DEFAULT_CONTROLLERS})")
    p.add_argument("--actuators", default="ideal",
                   help="ideal: thrust and torque applied directly (the paper); motors: mixer, rotor lag and "
                        "limits, 250 Hz control (default ideal)")
    p.add_argument("--noise", default=None, metavar="PSD",
                   help="band-limited white noise of this PSD on every state the law uses (default: the "
                        "reference's own: 5e-6 for case2, 0 otherwise)")
    p.add_argument("--duration", default=None, metavar="S",
                   help="simulated seconds for cases and circles (default 40 case1, 60 case2 and circles)")
    p.add_argument("--seed", default="0", help="seed of the noise (default 0)")
    p.add_argument("--out", default="compare-out", metavar="DIR", help="directory for compare.json and the figures "
                                                                      "(default ./compare-out)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--no-figures", action="store_true", help="write only compare.json")
    p.add_argument("--loop", action="store_true",
                   help="also fly the comparison through the real two processes (mavreact fly at --speed max, "
                        "the reference as a mission: case1/case2 as their mission files, circles as a loiter "
                        "mission) and show that the in-process and lockstep figures agree")
    from sitl.cli import add_weather_arguments
    add_weather_arguments(p)  # the air of the plant, the same for every controller (seeded by --seed)
    p.add_argument("--instance", type=int, default=0, metavar="I",
                   help=f"vehicle instance for --loop (ports {SIM_PORT_BASE}+I, {GCS_PORT_BASE}+I; default 0)")
    p.set_defaults(func=run)


def _number(text, option: str, minimum: float, strict: bool) -> float | None:
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"{option} must be a number, got {text!r}") from None
    if not math.isfinite(v) or v < minimum or (strict and v == minimum):
        raise UserError(f"{option} must be a finite number {'>' if strict else '>='} {minimum:g}, got {text}")
    return v


def parse_controllers(text: str) -> list[str]:
    from mavreact.control.controllers import NAMES, ControllerName
    names = [s.strip() for s in str(text).split(",") if s.strip()]
    if not names:
        raise UserError(f"--controllers: name at least one of {', '.join(NAMES)}")
    out = []
    for n in names:
        try:
            c = ControllerName.parse(n).value
        except ValueError:
            raise UserError(f"--controllers: unknown controller {n!r}; choose from {', '.join(NAMES)}") from None
        if c in out:
            raise UserError(f"--controllers: {c} is named twice")
        out.append(c)
    return out


def compare(reference: str, controllers: list[str], actuators: str = "ideal", noise_psd: float | None = None,
            duration_s: float | None = None, seed: int = 0, weather=None):
    """Fly every controller on ``reference``: (the JSON object, the traces, the scenario)."""
    from mavreact.compare.run import fly, metrics
    from mavreact.compare.scenarios import scenario
    from mavreact.control.controllers import controller_bounds
    from mavreact.reproduce.run import SimulationDiverged

    sc = scenario(reference, noise_psd, duration_s)
    traces, table = {}, {}
    for name in controllers:
        try:
            traces[name] = fly(sc, name, actuators, seed, weather)
        except SimulationDiverged as exc:
            raise OperationFailed(f"{name}: {exc}") from None
        table[name] = metrics(traces[name])
    ref = sc.describe()
    ref["actuators"] = actuators
    if weather is not None and not weather.still:
        ref["weather"] = {"wind_ned_m_s": list(weather.wind_ned_m_s), "turbulence": weather.turbulence,
                          "gusts": len(weather.gusts), "drag": weather.drag_on}
    ref["bounds"] = {n: controller_bounds(n) for n in controllers}
    return {"reference": ref, "controllers": table}, traces, sc


def render_table(result: dict, title: str | None = None):
    """A rich Table: one column per controller, one row per figure of merit."""
    from rich.table import Table
    ref = result["reference"]
    t = Table(title=title or f"{ref['spec']} ({ref['actuators']} actuators, errors {ref['errors']})",
              title_justify="left")
    t.add_column("figure")
    names = list(result["controllers"])
    for n in names:
        t.add_column(n, justify="right")
    rows = (("RMS error (m)", "rms_m", ".4g"), ("max error (m)", "max_m", ".4g"), ("final error (m)", "final_m", ".3g"),
            ("max ‖ω‖ (rad/s)", "omega_max_rad_s", ".3f"), ("max ‖τ‖ (N m)", "tau_max_nm", ".3f"),
            ("time saturated (s)", "saturated_s", ".2f"), ("rotor energy (kJ)", "rotor_energy_j", ".2f"),
            ("time to complete (s)", "duration_s", ".1f"))
    for label, key, fmt in rows:
        cells = []
        for n in names:
            v = result["controllers"][n][key]
            cells.append(format(v / 1000.0 if key == "rotor_energy_j" else v, fmt))
        t.add_row(label, *cells)
    bounds = ref.get("bounds", {})
    t.add_row("bound ‖ω‖ (rad/s)", *[_b(bounds.get(n, {}).get("omega_bound_rad_s"), ".2f") for n in names])
    t.add_row("bound ‖τ‖ (N m)", *[_b(bounds.get(n, {}).get("torque_bound_nm"), ".1f") for n in names])
    return t


def _b(v, fmt):
    return "none" if v is None else format(v, fmt)


def public(result: dict) -> dict:
    """The object of ``--json`` and ``compare.json``: ``reference`` and ``controllers`` only, each
    controller with exactly the eight figures."""
    from mavreact.compare.run import METRIC_KEYS
    return {"reference": result["reference"],
            "controllers": {n: {k: m[k] for k in METRIC_KEYS} for n, m in result["controllers"].items()}}


def run(args) -> int:
    from rich.console import Console

    controllers = parse_controllers(args.controllers)
    if args.actuators not in ACTUATORS:
        raise UserError(f"--actuators must be one of {', '.join(ACTUATORS)}; got {args.actuators!r}")
    noise = _number(args.noise, "--noise", 0.0, strict=False)
    duration = _number(args.duration, "--duration", 0.0, strict=True)
    try:
        seed = int(args.seed)
    except ValueError:
        raise UserError(f"--seed must be an integer, got {args.seed!r}") from None
    if seed < 0:
        raise UserError(f"--seed must be >= 0, got {seed}")
    from mavreact.commands.reproduce import weather as weather_of
    air = weather_of(args)
    out = Path(args.out)
    from mavreact.compare.scenarios import scenario
    scenario(args.reference, noise, duration)  # a bad reference is refused before anything flies
    writable_dir(out, "--out")
    if args.loop:
        from mavreact.compare.loop import compare_loop
        from sitl.cli import weather_argv
        result = compare_loop(args.reference, controllers, args.actuators, noise, seed, out, args.instance,
                              figures=not args.no_figures, weather=air, weather_argv=weather_argv(args))
    else:
        result, traces, sc = compare(args.reference, controllers, args.actuators, noise, duration, seed, air)
        result = public(result)
        if not args.no_figures:
            from mavreact.compare.figures import write_figures
            ref = result["reference"]
            figs = write_figures(traces, ref["bounds"], f"{ref['spec']}: {ref['actuators']} actuators", out,
                                 sc.error_after_s)
        else:
            figs = []
        path = write_json(out, result)
        if args.json:
            print(json.dumps(result))
            return 0
        console = Console(file=sys.stdout, width=max(100, Console().width))
        console.print(render_table(result))
        for p in [path, *figs]:
            console.print(f"wrote {p}")
        return 0
    if args.json:
        print(json.dumps(result))
    return 0

"""``mavreact analyze roa``: Monte Carlo region of attraction of the closed loop.
``mavreact analyze wind``: the steady position offset of each controller against wind speed.

Writes ``roa.json`` and ``roa.png`` in ``--out`` (default ``./analyze-out``); prints one JSON
object with ``--json``, else a short table. Every argument is checked before anything runs,
and each bad one is reported on one line naming the option.
"""
from __future__ import annotations

import math
from pathlib import Path

from mavreact.errors import UserError

THRUST_LAWS = ("norm", "proj")
SATURATIONS = ("exp", "hard")
ACTUATORS = ("ideal", "motors")


def register(sub) -> None:
    p = sub.add_parser("analyze", help="batch analyses of the closed loop (region of attraction)")
    asub = p.add_subparsers(dest="analysis", metavar="ANALYSIS", required=True)
    r = asub.add_parser("roa", help="Monte Carlo region of attraction from random attitudes and rates")
    r.add_argument("--samples", default="1000", help="number of random initial states (default 1000)")
    r.add_argument("--thrust-law", default="norm", help="norm (eq. 32, default) or proj (eq. 31)")
    r.add_argument("--saturation", default="exp", help="exp (eq. 19, default) or hard (eq. 20)")
    r.add_argument("--max-thrust-ratio", default=None, metavar="R",
                   help="limit thrust to R m g (ideal) or give the motors a thrust-to-weight ratio R "
                        "(default: unlimited ideal thrust, the airframe's own motors)")
    r.add_argument("--actuators", default="ideal", help="ideal (T and torque applied, default) or motors")
    r.add_argument("--seed", default="0", help="random seed (default 0)")
    r.add_argument("--duration", default="30", help="simulated seconds per sample (default 30)")
    r.add_argument("--max-rate", default="2", help="initial body rates uniform in a ball of this radius, "
                                                  "rad/s (default 2)")
    r.add_argument("--workers", default=None, help="worker processes (default: one per CPU)")
    r.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="fly the samples on the Dask cluster at tcp://HOST:8786 (dask scheduler / dask worker, "
                        "as mavreact campaign uses) instead of --workers local processes")
    from mavreact.controller_option import add_controller_argument
    add_controller_argument(r, help_text="the controller whose region of attraction to map: reactive (default), "
                                         "reactive-ff or se3 (the thrust law and saturation options are the "
                                         "reactive laws')")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.add_argument("--out", default="analyze-out", help="directory for roa.json and roa.png")
    r.set_defaults(func=run_roa_command)
    w = asub.add_parser("wind", help="steady position offset of each controller against steady wind speed")
    w.add_argument("--speeds", default="0,1,2,3,4,5,6,7,8,9,10,11,12", metavar="V,V,...",
                   help="wind speeds, m/s (default 0..12 in steps of 1)")
    w.add_argument("--controllers", default="reactive,reactive-ff,se3", metavar="A,B,...",
                   help="controllers to fly (default reactive,reactive-ff,se3)")
    w.add_argument("--duration", default="60", metavar="S", help="simulated seconds per hover (default 60)")
    w.add_argument("--integral", action="store_true",
                   help="also fly the reactive laws with their bounded integral term (mavreact/control/integral.py)")
    w.add_argument("--json", action="store_true", help="print one JSON object")
    w.add_argument("--out", default="analyze-out", help="directory for wind.json and wind.png")
    w.set_defaults(func=run_wind_command)


def _int(value: str, option: str, minimum: int) -> int:
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise UserError(f"{option} must be an integer, got {value!r}") from None
    if v < minimum:
        raise UserError(f"{option} must be >= {minimum}, got {v}")
    return v


def _float(value: str, option: str, minimum: float, strict: bool = True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise UserError(f"{option} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < minimum or (strict and v == minimum):
        raise UserError(f"{option} must be a finite number {'>' if strict else '>='} {minimum:g}, got {value}")
    return v


def _choice(value: str, option: str, choices: tuple) -> str:
    if value not in choices:
        raise UserError(f"{option} must be one of {', '.join(choices)}; got {value!r}")
    return value


def parse_roa_args(args) -> dict:
    """Validate the ``analyze roa`` options into keyword arguments (raises UserError)."""
    from mavreact.analysis.batch import default_workers
    from mavreact.controller_option import controller_name
    from mavreact.out_dir import writable_dir

    chosen = controller_name(args)
    kwargs = {
        "controller": "reactive" if chosen is None else chosen.value,
        "samples": _int(args.samples, "--samples", 1),
        "thrust_law": _choice(args.thrust_law, "--thrust-law", THRUST_LAWS),
        "saturation": _choice(args.saturation, "--saturation", SATURATIONS),
        "actuators": _choice(args.actuators, "--actuators", ACTUATORS),
        "max_thrust_ratio": None if args.max_thrust_ratio is None
        else _float(args.max_thrust_ratio, "--max-thrust-ratio", 1.0),
        "seed": _int(args.seed, "--seed", 0),
        "duration_s": _float(args.duration, "--duration", 0.0),
        "max_rate_rad_s": _float(args.max_rate, "--max-rate", 0.0, strict=False),
        "workers": default_workers() if args.workers is None else _int(args.workers, "--workers", 1),
        "scheduler": getattr(args, "scheduler", None),
    }
    if kwargs["scheduler"] and "://" not in kwargs["scheduler"]:
        raise UserError(f"--scheduler {kwargs['scheduler']}: an address like tcp://HOST:8786")
    kwargs["out"] = writable_dir(args.out, "--out")  # the options are good: now, before minutes of simulations
    return kwargs


def analyze_roa(samples: int, thrust_law: str, saturation: str, actuators: str, max_thrust_ratio,
                seed: int, duration_s: float, max_rate_rad_s: float, workers: int, out: Path,
                controller: str = "reactive", scheduler: str | None = None) -> dict:
    """Run the analysis, write ``roa.json`` and ``roa.png`` in ``out``, return the summary."""
    import json

    from mavreact.analysis.figures import plot_roa
    from mavreact.analysis.roa import RoaConfig, make_setup, run_roa, summary

    try:
        setup = make_setup(thrust_law, saturation, actuators, max_thrust_ratio, controller=controller)
        config = RoaConfig(samples=samples, seed=seed, duration_s=duration_s, max_rate_rad_s=max_rate_rad_s)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    result = run_roa(setup, config, workers=workers, scheduler=scheduler)
    report = summary(result)
    try:
        out.mkdir(parents=True, exist_ok=True)
        figure = plot_roa(result, out / "roa.png")
        report["figure"] = str(figure)
        from mavreact.atomic_file import write_atomic
        write_atomic(out / "roa.json", json.dumps(report, indent=2) + "\n", new_mode=0o644)
    except OSError as exc:
        raise UserError(f"--out {str(out)!r}: cannot write results ({exc.strerror})") from None
    return report


def render_table(report: dict) -> str:
    """A short plain-text table of a summary: overall figures, then one line per tilt bin."""
    s = report["settings"]
    twr = s["thrust_to_weight"]
    med = report["median_settle_s"]
    lines = [
        f"region of attraction: controller {s.get('controller', 'reactive')}, thrust law {s['thrust_law']}, "
        f"saturation {s['saturation']}, "
        f"{s['actuators']} actuators, thrust-to-weight {'unlimited' if twr is None else f'{twr:.2f}'}",
        f"samples {report['samples']}, converged {report['converged_fraction']:.1%}, "
        f"diverged {report['diverged_fraction']:.1%}, median settle "
        f"{'-' if med is None else f'{med:.2f} s'}",
        "tilt (deg)   samples  converged",
    ]
    for b in report["tilt_bins"]:
        f = b["converged_fraction"]
        lines.append(f"{b['tilt_from_deg']:5.0f}-{b['tilt_to_deg']:<5.0f} {b['samples']:8d}  "
                     f"{'-' if f is None else f'{f:8.1%}'}")
    if report.get("figure"):
        lines.append(f"figure: {report['figure']}")
    return "\n".join(lines)


def run_roa_command(args) -> int:
    import json

    report = analyze_roa(**parse_roa_args(args))
    print(json.dumps(report) if args.json else render_table(report))
    return 0


def run_wind_command(args) -> int:
    import json

    from mavreact.commands.compare import parse_controllers
    from mavreact.out_dir import writable_dir

    controllers = parse_controllers(args.controllers)
    speeds = []
    for text in str(args.speeds).split(","):
        v = _float(text.strip(), "--speeds", 0.0, strict=False)
        if v > 30.0:
            raise UserError(f"--speeds: at most 30 m/s, got {text}")
        speeds.append(v)
    duration = _float(args.duration, "--duration", 10.0)
    out = writable_dir(args.out, "--out")
    from mavreact.compare.wind import offsets, plot
    from mavreact.control.integral import IntegralGains
    rows = offsets(controllers, speeds, duration, IntegralGains() if args.integral else None)
    try:
        out.mkdir(parents=True, exist_ok=True)
        plot(rows, out / "wind.png")
        from mavreact.atomic_file import write_atomic
        write_atomic(out / "wind.json", json.dumps({"rows": rows}, indent=2) + "\n", new_mode=0o644)
    except OSError as exc:
        raise UserError(f"--out {str(out)!r}: cannot write results ({exc.strerror})") from None
    if args.json:
        print(json.dumps({"rows": rows}))
        return 0
    keys = []
    for r in rows:
        k = (r["controller"], r["integral"])
        if k not in keys:
            keys.append(k)
    print("wind (m/s) " + " ".join(f"{c + (' +I' if i else ''):>16}" for c, i in keys))
    for v in speeds:
        cells = []
        for k in keys:
            r = next(r for r in rows if (r["controller"], r["integral"]) == k and r["wind_m_s"] == v)
            cells.append(f"{'diverged' if r['offset_m'] is None else format(r['offset_m'], '.3f') + ' m':>16}")
        print(f"{v:10g} " + " ".join(cells))
    print(f"wrote {out / 'wind.json'} and {out / 'wind.png'}")
    return 0

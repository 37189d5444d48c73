"""``mavreact reproduce case1|case2``: fly the paper's case in-process, write CSV, JSON, PNGs."""
from __future__ import annotations

import math
import sys

from mavreact.errors import OperationFailed, UserError

CASE_NAMES = ("case1", "case2")
ACTUATORS = ("ideal", "motors")
THRUST_LAWS = ("norm", "proj")
SATURATIONS = ("exp", "hard")


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce", help="reproduce the paper's case 1 or case 2 (CSV, JSON, figures)",
        description="Fly the paper's case 1 (set-point) or case 2 (circle with noise) in one process and "
                    "write <case>.csv (100 Hz), <case>.json (figures of merit) and PNG figures.")
    p.add_argument("case", metavar="CASE", help="case1 (set-point [5, 5, -10] m) or case2 (circle, yaw, noise)")
    p.add_argument("--out", default="reproduce-out", metavar="DIR", help="output directory (default ./reproduce-out)")
    p.add_argument("--actuators", default="ideal", choices=ACTUATORS,
                   help="ideal: T and tau applied directly (paper); motors: mixer + rotor model (default ideal)")
    p.add_argument("--thrust-law", default="norm", choices=THRUST_LAWS, help="norm: eq. 32 (default); proj: eq. 31")
    p.add_argument("--saturation", default="exp", choices=SATURATIONS, help="exp: eq. 19 (default); hard: eq. 20")
    p.add_argument("--seed", type=int, default=0, help="seed of the case 2 noise (default 0)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="simulated seconds (default 40 for case1, 60 for case2)")
    p.add_argument("--noise-psd", type=float, default=None, metavar="PSD",
                   help="PSD of the noise on the law's inputs (default: 0 for case1, 5e-6 for case2)")
    p.add_argument("--noise-sample-time", type=float, default=None, metavar="S",
                   help="sample time of the band-limited white noise (default: the law's period, "
                        "0.001 s ideal, 1/control-rate motors)")
    p.add_argument("--control-rate", type=float, default=250.0, metavar="HZ",
                   help="controller rate with --actuators motors (default 250 Hz, must divide 1000 Hz)")
    p.add_argument("--no-figures", action="store_true", help="write only the CSV and JSON")
    from sitl.cli import add_weather_arguments
    add_weather_arguments(p)  # the air of the plant (seeded by --seed)
    from mavreact.controller_option import add_controller_argument
    add_controller_argument(p)
    p.error = _one_line_error(p)  # type: ignore[method-assign]
    p.set_defaults(func=run)


def _one_line_error(parser):
    def error(message: str):
        print(f"{parser.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)
    return error


def _check_args(args) -> None:
    if args.case not in CASE_NAMES:
        raise UserError(f"unknown case {args.case!r}; choose one of {', '.join(CASE_NAMES)}")
    if args.seed < 0:
        raise UserError(f"--seed must be >= 0, got {args.seed}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration must be a finite number of seconds > 0, got {args.duration:g}")
    if args.noise_psd is not None and not (math.isfinite(args.noise_psd) and args.noise_psd >= 0):
        raise UserError(f"--noise-psd must be a finite number >= 0, got {args.noise_psd:g}")
    if args.noise_sample_time is not None and not (math.isfinite(args.noise_sample_time) and args.noise_sample_time > 0):
        raise UserError(f"--noise-sample-time must be a finite number of seconds > 0, got {args.noise_sample_time:g}")
    if not (math.isfinite(args.control_rate) and args.control_rate > 0):
        raise UserError(f"--control-rate must be a finite number of Hz > 0, got {args.control_rate:g}")
    weather(args)


def weather(args):
    """The air the options ask for (``sitl.air.Weather``); a bad value is a UserError naming the option."""
    from sitl.cli import weather_from_args
    try:
        return weather_from_args(args)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def run(args) -> int:
    _check_args(args)
    from mavreact.out_dir import writable_dir
    from mavreact.reproduce.output import OutputError, write_outputs
    from mavreact.reproduce.run import SimulationDiverged, run_case

    writable_dir(args.out, "--out")  # fail before a long run, not after it
    from mavreact.control.controllers import ControllerConfig, ControllerName
    from mavreact.controller_option import controller_name
    chosen = controller_name(args)
    # the paper's law runs exactly as it always has; another controller through its config
    controller = None if chosen in (None, ControllerName.REACTIVE) else ControllerConfig(chosen)
    try:
        result = run_case(
            args.case, actuators=args.actuators, thrust_law=args.thrust_law, saturation=args.saturation,
            seed=args.seed, duration_s=args.duration, noise_psd=args.noise_psd,
            noise_sample_time_s=args.noise_sample_time,
            control_rate_hz=args.control_rate, controller=controller, weather=weather(args))
    except SimulationDiverged as exc:
        raise OperationFailed(str(exc)) from None
    except ValueError as exc:
        raise UserError(str(exc)) from None
    try:
        paths = write_outputs(result, args.out, figures=not args.no_figures)
    except OutputError as exc:
        raise UserError(str(exc)) from None
    s = result.summary()
    tau0 = ", ".join(f"{v:.4f}" for v in s["tau0"])
    ob = "none" if s["omega_bound"] is None else f"{s['omega_bound']:.4f}"
    tb = "none" if s["tau_bound"] is None else f"{s['tau_bound']:.4g}"
    print(f"{s['case']} ({s['controller']}, {s['actuators']}, {s['thrust_law']}, {s['saturation']}): "
          f"tau0 = [{tau0}] N m, max |omega| = {s['omega_max']:.4f} rad/s (bound {ob}), "
          f"max |tau| = {s['tau_max']:.4f} N m (bound {tb}), final error = {s['err_final']:.3g} m")
    if "steady_error_mean_last20s_m" in s:
        print(f"steady error (mean over last 20 s) = {s['steady_error_mean_last20s_m']:.4f} m "
              f"(paper: about {s['paper_steady_error_m']} m)")
    for path in paths:
        print(f"wrote {path}")
    return 0

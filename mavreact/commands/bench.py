"""``mavreact bench NAME [--json]``: the benchmarks. Each prints one JSON object.

A benchmark is a module ``mavreact.bench.<name>`` with ``add_arguments(parser)`` and
``run(args) -> dict``.
"""
from __future__ import annotations

import importlib
import json

BENCHES = {
    "model": "single vehicle closed loop: controller + one 1 kHz RK4 step",
    "batch": "vectorised batch simulator, vehicle-steps per second",
    "lockstep": "two processes over the sim link at --speed max",
    "estimator": "CPU per lockstep exchange, piece by piece: simulator step, sensors, truth vs EKF",
    "mission": "upload and download of the 1,000-item mission over loopback",
    "bus": "zenoh bus latency and the largest real-time fleet",
    "dashboard": "dashboard CPU with N vehicles at 10 Hz",
    "flood": "a mission at real time while both ground ports are flooded (real processes, loopback)",
    "campaign": "flights per hour of a campaign: local clusters of N workers against one fly at a time",
}


def register(sub) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print one JSON object")
    bsub = p.add_subparsers(dest="bench", metavar="NAME", required=True)
    for name, help_text in BENCHES.items():
        bp = bsub.add_parser(name, help=help_text)
        bp.add_argument("--json", action="store_true", help="print only the JSON object")
        try:
            module = importlib.import_module(f"mavreact.bench.{name}")
        except ModuleNotFoundError:
            bp.set_defaults(func=_missing(name))
            continue
        module.add_arguments(bp)
        bp.set_defaults(func=_runner(module))


def _runner(module):
    def run(args) -> int:
        result = module.run(args)
        print(json.dumps(result, indent=None if args.json else 2))
        return 0
    return run


def _missing(name):
    def run(args) -> int:
        from mavreact.errors import UserError
        raise UserError(f"benchmark {name!r} is not available in this build")
    return run

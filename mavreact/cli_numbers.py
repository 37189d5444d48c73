"""The range of every numeric option of every command, checked while the arguments are parsed:
before a command starts anything, a number out of its range (``inf``, ``nan``, ``1e300``, a
negative count, ``--samples 1e12``) is one line and exit 2.

``RANGES`` names an option by ``"COMMAND --option"`` (the sub-command path as typed, e.g.
``"analyze roa --samples"``) or by ``"--option"`` for every command that has it; the more
specific entry wins. Each gives the kind (``int`` or ``float``) and the closed range
``[lo, hi]``. A numeric option (``type=int`` / ``type=float``) not in the table gets
``DEFAULT``: a finite number in [0, 1e6]. ``bound(parser)``, called by ``mavreact.cli``, puts
the check on every action; ``ranges(parser)`` lists what each option got (the CLI sweep test
feeds each one numbers outside it).
"""
from __future__ import annotations

import argparse
import math

DEFAULT = (float, 0.0, 1e6)
SEED = (int, 0, 2**32 - 1)
PORT = (int, 1, 65535)
SYSID = (int, 1, 255)
INSTANCE = (int, 0, 10000)
WAIT_S = (float, 1e-3, 86400.0)
RATE_HZ = (float, 1e-3, 1e5)
SIM_S = (float, 1e-3, 1e6)
COUNT = (int, 1, 10**6)
REPEATS = (int, 1, 1000)
WORKERS = (int, 1, 1024)

RANGES: dict[str, tuple] = {
    "--instance": INSTANCE, "--sysid": SYSID, "--wait": WAIT_S, "--seed": SEED, "--noise-seed": SEED,
    "--gcs-port": PORT, "--repeats": REPEATS, "--workers": WORKERS, "--steps": (int, 1, 10**8),
    "--vehicles": (int, 1, 10000), "--rate": RATE_HZ, "--physics-rate": RATE_HZ, "--control-rate": RATE_HZ,
    "--sim-seconds": SIM_S, "--seconds": SIM_S, "--duration": SIM_S, "--exit-after": SIM_S,
    "--noise-psd": (float, 0.0, 1e3), "--noise-sample-time": (float, 1e-6, 1e3),
    "--spacing": (float, 0.5, 1000.0), "--payload-kg": (float, 0.0, 1000.0),
    "--cruise-speed": (float, 1e-3, 1000.0), "--climb-speed": (float, 1e-3, 1000.0),
    "--descend-speed": (float, 1e-3, 1000.0), "--sensor-instance": (int, 0, 15),
    "analyze roa --samples": (int, 1, 10**7), "analyze roa --max-thrust-ratio": (float, 1e-3, 100.0),
    "analyze roa --max-rate": (float, 0.0, 1e3), "analyze roa --duration": (float, 1e-3, 1e4),
    "compare --noise": (float, 0.0, 1e3),
    "bench bus --samples": COUNT, "bench bus --fleet-max": (int, 1, 10000), "bench bus --window": SIM_S,
    "bench bus --nice": (int, -20, 19), "bench bus --dashboard-nice": (int, 0, 19),
    "bench flood --big-rate": RATE_HZ, "bench flood --limit-s": SIM_S, "bench flood --dl-loss-s": (float, 0.0, 1e6),
    "takeoff alt": (float, 1e-3, 10000.0), "mission set-current seq": (int, 0, 65535),
    "rig turn rate": (float, -1e4, 1e4),
}
OPTIONAL = {"analyze roa --max-thrust-ratio", "analyze roa --workers", "compare --noise", "compare --duration"}


def check(kind, lo: float, hi: float):
    """The argparse ``type`` of a number of ``kind`` in ``[lo, hi]``."""

    def parse(text):
        if not isinstance(text, str):
            value = text  # a default already a number
        else:
            try:
                value = kind(text)
            except ValueError:
                what = "an integer" if kind is int else "a number"
                raise argparse.ArgumentTypeError(f"{text!r} is not {what} (expected {_range(kind, lo, hi)})") from None
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"{text!r} is out of range (expected {_range(kind, lo, hi)})")
        return value

    parse.__name__ = kind.__name__
    return parse


def _range(kind, lo, hi) -> str:
    fmt = (lambda v: f"{int(v)}") if kind is int else (lambda v: f"{v:g}")
    return f"{'an integer' if kind is int else 'a number'} in [{fmt(lo)}, {fmt(hi)}]"


def _walk(parser: argparse.ArgumentParser, path: str):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, f"{path} {name}".strip())
        else:
            yield path, action


def _spec(path: str, action: argparse.Action):
    names = action.option_strings or [action.dest]
    for name in names:
        key = f"{path} {name}"
        if key in RANGES:
            return key, RANGES[key]
    for name in names:
        if name in RANGES:
            return f"{path} {name}", RANGES[name]
    if action.type in (int, float):
        kind = action.type
        return f"{path} {names[-1]}", (kind, *DEFAULT[1:])
    return None, None


def ranges(parser: argparse.ArgumentParser) -> dict[str, tuple]:
    """``{"COMMAND --option": (kind, lo, hi)}`` of every numeric option (after ``bound``)."""
    return {key: spec for key, spec in (_spec(path, a) for path, a in _walk(parser, "")) if key is not None}


def file_options(parser: argparse.ArgumentParser) -> dict[str, str | None]:
    """``{"COMMAND --option": kind}`` of every file option (``mavreact.input_file``; None: an output)."""
    from mavreact.input_file import INPUT_OPTIONS, OUTPUT_OPTIONS
    out = {}
    for path, action in _walk(parser, ""):
        for name in action.option_strings or [action.dest]:
            for key in (f"{path} {name}", name):
                if key in INPUT_OPTIONS or key in OUTPUT_OPTIONS:
                    out[f"{path} {name}"] = INPUT_OPTIONS.get(key)
                    break
            else:
                continue
            break
    return out


def bound(parser: argparse.ArgumentParser) -> None:
    """Put the range check on every numeric option of ``parser`` and its sub-commands, and the
    file check (``mavreact.input_file.option_type``) on every file option."""
    from mavreact.input_file import option_type
    files = file_options(parser)
    for path, action in _walk(parser, ""):
        name = (action.option_strings or [action.dest])[-1]
        key = f"{path} {name}"
        if key not in files:
            key = next((f"{path} {n}" for n in action.option_strings if f"{path} {n}" in files), None)
        if key is not None:
            action.type = option_type(files[key], name, action.type)
            continue
        key, spec = _spec(path, action)
        if key is None or action.nargs not in (None, "?"):
            continue
        if action.type not in (None, int, float) or (action.type is None and action.const is not None):
            continue
        action.type = check(*spec)

"""Bad input swept over the whole command line (issue 24, items 6 and 7), the options taken from
``mavreact.cli.build_parser()`` so that a new option is covered the day it is added:

- every file option of every command (``mavreact.input_file.INPUT_OPTIONS`` / ``OUTPUT_OPTIONS``)
  given a device (``/dev/zero``), a FIFO and, for the files a command reads, a file over its
  kind's size limit (sparse) and an empty file;
- every numeric option (``mavreact.cli_numbers``) given ``inf``, ``nan``, ``1e300`` and a number
  below its range (``-1``, or below a range that takes negatives);

each is refused in one line, exit 2, without reading the file or starting anything. The sweep
parses in this process (a refusal is the parser's: nothing runs); then one real process per
command, all at once, confirms it end to end (no hang on the FIFO, no traceback, exit 2), with
the cases the fault campaign found (``analyze roa --samples 1e12``, ``reproduce --duration
1e12``, ``up --speed inf`` / ``1e-300``, a garbage ``--zenoh-config``)."""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import time

import pytest
from conftest import REPO, allocate_instance

from mavreact.cli import build_parser
from mavreact.cli_numbers import file_options, ranges
from mavreact.input_file import LIMITS, MAY_BE_EMPTY

pytestmark = pytest.mark.integration
REQUIRED = {  # what a command needs besides the option swept, to get as far as parsing it
    "fault inject": ["gps", "stuck"], "mode": ["HOLD"], "log download": ["latest"], "mission set-current": ["0"],
    "mission show": ["x.plan"], "mission upload": ["x.plan"], "rig hold": ["left"], "rig turn": ["x", "1"],
    "takeoff": [], "reproduce": ["demo"],
}
POSITIONAL_LAST = {"mission show file", "mission upload file", "fly mission", "takeoff alt",
                   "mission set-current seq", "rig turn rate"}


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad")
    fifo = d / "pipe.plan"
    os.mkfifo(fifo)
    huge = d / "huge.plan"
    with open(huge, "wb") as f:
        f.truncate(max(LIMITS.values()) + 1)  # sparse: over every limit, no disk used
    empty = d / "empty.plan"
    empty.touch()
    return {"device": "/dev/zero", "fifo": str(fifo), "huge": str(huge), "empty": str(empty)}


def _argv(key: str, value: str) -> list[str]:
    """The argv giving ``value`` to the option (or positional) named by ``key``."""
    words = key.split()
    name = words[-1]
    command = words[:-1]
    for n in range(len(command), 0, -1):
        extra = REQUIRED.get(" ".join(command[:n]))
        if extra is not None:
            break
    else:
        extra = []
    if key in POSITIONAL_LAST:
        return [*command, *(["x"] if key == "rig turn rate" else []), value]
    return [*command, *extra, f"{name}={value}"]


def _parse_refused(argv: list[str]) -> str | None:
    """None if ``argv`` is refused by the parser with exit 2 and one line; else what happened."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            build_parser().parse_args(argv)
    except SystemExit as exc:
        lines = err.getvalue().strip().splitlines()
        if exc.code != 2 or len(lines) != 1:
            return f"exit {exc.code}: {err.getvalue()!r}"
        return None
    return "accepted"


def test_that_every_file_option_refuses_a_device_a_fifo_a_huge_and_an_empty_file(bad_files):
    options = file_options(build_parser())
    assert len(options) > 40 and "up --airframe" in options and "mission upload file" in options
    wrong = []
    for key, kind in options.items():
        cases = ("device", "fifo") if kind is None else ("device", "fifo", "huge", "empty")
        for case in cases:
            if case == "empty" and kind in MAY_BE_EMPTY:
                continue  # an empty --params: every parameter at its default, changes saved to it
            why = _parse_refused(_argv(key, bad_files[case]))
            if why is not None:
                wrong.append(f"{key} {case}: {why}")
    assert not wrong, "\n".join(wrong)


def test_that_every_numeric_option_refuses_inf_nan_1e300_and_below_its_range():
    numbers = ranges(build_parser())
    assert len(numbers) > 80 and "analyze roa --samples" in numbers and "reproduce --duration" in numbers
    wrong = []
    for key, (_kind, lo, _hi) in numbers.items():
        below = "-1" if lo >= 0 else repr(lo - 1)
        for value in ("inf", "nan", "1e300", below):
            why = _parse_refused(_argv(key, value))
            if why is not None:
                wrong.append(f"{key} {value}: {why}")
    assert not wrong, "\n".join(wrong)


def test_that_real_processes_refuse_bad_input_at_once_without_a_traceback(bad_files, tmp_path):
    garbage = tmp_path / "zenoh.json5"
    garbage.write_text("{ this is : not json5 ]]\n")
    i = str(allocate_instance(1))
    runs = {
        "roa samples": ["analyze", "roa", "--samples", "1e12", "--out", str(tmp_path / "roa")],
        "reproduce duration": ["reproduce", "demo", "--duration", "1e12", "--out", str(tmp_path / "rep")],
        "up speed inf": ["up", "--speed", "inf", "--instance", i, "--no-bus"],
        "up speed tiny": ["up", "--speed", "1e-300", "--instance", i, "--no-bus"],
        "up zenoh garbage": ["up", "--zenoh-config", str(garbage), "--instance", i, "--log-dir", str(tmp_path / "up")],
        "controller zenoh garbage": ["controller", "--instance", i, "--zenoh-config", str(garbage)],
    }
    firsts = {}
    for key in file_options(build_parser()):
        firsts.setdefault(" ".join(key.split()[:-1]), key)
    for n, key in enumerate(firsts.values()):  # the first file option of each command: a FIFO, or a device
        case = "fifo" if n % 2 == 0 else "device"
        runs[f"{key} {case}"] = _argv(key, bad_files[case])
    env = dict(os.environ, PYTHONPATH=str(REPO))
    started = {name: subprocess.Popen([sys.executable, "-m", "mavreact", *argv], cwd=tmp_path, env=env,
                                      stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, start_new_session=True)
               for name, argv in runs.items()}
    wrong = []
    t0 = time.monotonic()
    for name, p in started.items():
        try:
            out, err = p.communicate(timeout=max(1.0, 90 - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, 9)
            p.communicate()
            wrong.append(f"{name}: still running (a hang, or it started)")
            continue
        lines = err.strip().splitlines()
        if p.returncode != 2 or len(lines) != 1 or "Traceback" in err:
            wrong.append(f"{name}: exit {p.returncode}: {err.strip()[-400:]!r}")
    assert not wrong, "\n".join(wrong)
    assert not (tmp_path / "roa").exists() and not (tmp_path / "rep").exists()  # nothing started, nothing written

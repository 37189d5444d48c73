"""A campaign's spec (TOML), checked whole before any run starts, and the runs it names.

```toml
name = "regression"                 # optional, for the report

[campaign]
mode = "lockstep"                   # or "batch": in-process, vectorised (campaign.batch); campaign --mode

[axes]                              # the runs are the product of the axes, in this order
missions = ["mission_files/*.waypoints", "paper_case1.waypoints"]  # globs, relative to the spec
controllers = ["reactive", "se3"]   # default ["reactive"]
estimators = ["ekf"]                # "truth" or "ekf" (default ["ekf"])
sensors = ["realistic"]             # "ideal" or "realistic" (default ["realistic"])
seeds = 10                          # a count (0 .. N-1) or a list of seeds (default [0])
winds = ["0,0,0", "0,5,0"]          # steady wind, NED m/s, as fly --wind (default: still air)
turbulence = ["none", "moderate"]   # fly --turbulence: none, light, moderate, severe (default none)
gusts = ["", "0,8,0,5,2"]           # fly --gust N,E,D,START,DURATION: one string, a list of them, or "" none
faults = ["", "4:gps:off", ["3:motor:1:thrust:70", "8:motor:1:ok"]]  # fly --fault AT_S:UNIT:TYPE, likewise
params = [{}, {RCT_KP = 2.0}, {RCT_KP = 4.0, RCT_KD = 3.0}]  # fly --param: one table per value ({} defaults)

[[runs]]                            # or, instead of (or besides) [axes]: runs one by one
mission = "demo.waypoints"
controller = "se3"                  # the other keys default as the axes do
seed = 3

[flight]
timeout_s = 600                     # wall seconds one flight may take (default 600)
keep = "all"                        # "all" of each flight's files, or "summary" only
figures = false                     # draw each flight's report figures (default false: seconds a run)
```

A mission is a path (a glob) relative to the spec's directory, or the name of a sample of
``mission_files/`` as ``fly`` takes it. Every problem is one line naming its key or path;
:func:`load_spec` raises one ``SpecError`` holding all of them.
"""
from __future__ import annotations

import glob
import hashlib
import json
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path

from mavreact.errors import UserError

TOP_KEYS = ("name", "campaign", "axes", "runs", "flight")
CAMPAIGN_KEYS = ("mode",)
MODES = ("lockstep", "batch")
BATCH_DEFAULTS = {"estimators": ["truth"], "sensors": ["ideal"]}  # what batch mode flies: the true state
AXIS_KEYS = ("missions", "controllers", "estimators", "sensors", "seeds", "winds", "turbulence", "gusts", "faults",
             "params")
RUN_KEYS = ("mission", "controller", "estimator", "sensors", "seed", "wind", "turbulence", "gusts", "faults", "params")
FLIGHT_KEYS = ("timeout_s", "keep", "figures")
ESTIMATORS = ("truth", "ekf")
SENSORS = ("ideal", "realistic")
KEEP = ("all", "summary")
DEFAULTS = {"controllers": ["reactive"], "estimators": ["ekf"], "sensors": ["realistic"], "seeds": [0],
            "winds": [""], "turbulence": ["none"], "gusts": [""], "faults": [""], "params": [{}]}  # "": none
MAX_RUNS = 100_000


class SpecError(UserError):
    """Every problem of a spec, one line each (the message is the lines joined)."""

    def __init__(self, path: Path, problems: list[str]) -> None:
        self.problems = [f"{path}: {p}" for p in problems]
        super().__init__("\n".join(self.problems))


@dataclass(frozen=True)
class Run:
    """One flight of the campaign: its place in the spec and what ``fly`` is given."""

    index: int
    mission: str  # the mission file, absolute
    controller: str
    estimator: str
    sensors: str
    seed: int
    wind: str = ""  # fly --wind N,E,D ("": still air)
    turbulence: str = "none"  # fly --turbulence
    gusts: tuple[str, ...] = ()  # fly --gust each
    faults: tuple[str, ...] = ()  # fly --fault each
    parameters: tuple[tuple[str, float], ...] = ()  # fly --param NAME=VALUE each, by name
    mode: str = "lockstep"  # or "batch": flown in-process (``campaign.batch``), not by ``fly``

    @property
    def params(self) -> dict:
        """What the run flies (the weather, faults and parameters only when there are some: the ids
        of runs without them stay as they were)."""
        d = asdict(self)
        d.pop("index")
        if not d["wind"]:
            d.pop("wind")
        if d["turbulence"] == "none":
            d.pop("turbulence")
        for key in ("gusts", "faults", "parameters"):
            if not d[key]:
                d.pop(key)
        if d["mode"] == "lockstep":
            d.pop("mode")
        return d

    @property
    def gusts_text(self) -> str:
        return " ".join(self.gusts)

    @property
    def faults_text(self) -> str:
        return " ".join(self.faults)

    @property
    def params_text(self) -> str:
        return " ".join(f"{n}={v}" for n, v in self.parameters)

    @property
    def run_id(self) -> str:
        """``<index>-<8 hex of the parameters>``: stable for the spec, changed when the run is."""
        digest = hashlib.sha256(json.dumps(self.params, sort_keys=True).encode()).hexdigest()[:8]
        return f"{self.index:05d}-{digest}"

    def fly_argv(self) -> list[str]:
        """The ``mavreact fly`` options that fly this run (without --out and --instance)."""
        return [self.mission, "--speed", "max", "--no-dashboard", "--no-bus", "--controller", self.controller,
                "--estimator", self.estimator, "--sensors", self.sensors, "--seed", str(self.seed)] + (
                    ["--wind", self.wind] if self.wind else []) + (
                    ["--turbulence", self.turbulence] if self.turbulence != "none" else []) + [
                    a for g in self.gusts for a in ("--gust", g)] + [
                    a for f in self.faults for a in ("--fault", f)] + [
                    a for n, v in self.parameters for a in ("--param", f"{n}={v}")]

    def command(self) -> str:
        """The one ``mavreact fly`` command line that reproduces this run."""
        import shlex
        return "mavreact fly " + " ".join(shlex.quote(a) for a in self.fly_argv())


@dataclass(frozen=True)
class Spec:
    path: Path
    name: str
    runs: tuple[Run, ...]
    timeout_s: float
    keep: str
    figures: bool = False
    mode: str = "lockstep"


class _Args:
    """The air options of one run, as ``sitl.cli.weather_from_args`` reads them."""

    def __init__(self, wind=None, turbulence="none", gust=()) -> None:
        self.wind, self.turbulence, self.gust, self.drag = wind, turbulence, list(gust), "auto"


class _Checker:
    def __init__(self, base: Path) -> None:
        self.base = base
        self.problems: list[str] = []
        self.missions_ok: dict[str, bool] = {}

    def bad(self, text: str) -> None:
        self.problems.append(text)

    def unknown_keys(self, table: dict, allowed: tuple[str, ...], where: str) -> None:
        for key in table:
            if key not in allowed:
                self.bad(f"unknown key {where}{key} (known: {', '.join(allowed)})")

    def str_list(self, value, key: str) -> list[str]:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            self.bad(f"{key}: a non-empty list of strings, got {value!r}")
            return []
        return value

    def choice(self, value: str, choices: tuple[str, ...], key: str) -> bool:
        if value not in choices:
            self.bad(f"{key}: unknown value {value!r}; choose one of {', '.join(choices)}")
            return False
        return True

    def controller(self, value: str, key: str) -> bool:
        from mavreact.control.controllers import NAMES
        return self.choice(value, tuple(NAMES), key)

    def seeds(self, value, key: str) -> list[int]:
        if isinstance(value, int) and not isinstance(value, bool):
            if not 1 <= value <= MAX_RUNS:
                self.bad(f"{key}: a count in [1, {MAX_RUNS}] or a list of seeds, got {value}")
                return []
            return list(range(value))
        if isinstance(value, list) and value and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            out = [v for v in value if 0 <= v < 2**31]
            if len(out) != len(value):
                self.bad(f"{key}: seeds must be in [0, 2**31), got {value!r}")
            return out
        self.bad(f"{key}: a count or a non-empty list of integers, got {value!r}")
        return []

    def wind(self, value, key: str) -> bool:
        """A steady wind as ``fly --wind`` takes it (N,E,D m/s), or "" for still air."""
        if value == "":
            return True
        from sitl.cli import weather_from_args
        try:
            weather_from_args(_Args(wind=value))
        except ValueError as exc:
            self.bad(f"{key}: {str(exc).removeprefix('--wind: ')}")
            return False
        return True

    def turbulence(self, value, key: str) -> bool:
        from sitl.cli import TURBULENCE_CHOICES
        return self.choice(value, tuple(TURBULENCE_CHOICES), key)

    def some(self, value, key: str) -> list[str] | None:
        """One axis value of gusts or faults: "" (none), one string, or a list of strings."""
        if value == "":
            return []
        if isinstance(value, str):
            return [value]
        if isinstance(value, list) and all(isinstance(v, str) and v for v in value):
            return list(value)
        self.bad(f"{key}: a string, a list of strings or \"\" (none), got {value!r}")
        return None

    def values_of(self, value, key: str) -> list:
        """An axis of gusts, faults or params: a list of its values (one value alone is taken as a list of one)."""
        if isinstance(value, list) and value:
            return value  # each item one value of the axis
        if isinstance(value, str | dict):
            return [value]
        self.bad(f"{key}: a non-empty list, got {value!r}")
        return []

    def gusts(self, value, key: str) -> tuple[str, ...] | None:
        """The gusts of one run, each as ``fly --gust`` takes it."""
        gusts = self.some(value, key)
        if gusts is None:
            return None
        from sitl.cli import weather_from_args
        ok = True
        for g in gusts:
            try:
                weather_from_args(_Args(gust=[g]))
            except ValueError as exc:
                self.bad(f"{key}: {str(exc).removeprefix('--gust: ')}")
                ok = False
        return tuple(gusts) if ok else None

    def faults(self, value, key: str) -> tuple[str, ...] | None:
        """The faults of one run, each as ``fly --fault`` takes it (``ground.fault_spec.parse_timed_fault``)."""
        faults = self.some(value, key)
        if faults is None:
            return None
        from mavreact.ground.fault_spec import parse_timed_fault
        ok = True
        for f in faults:
            try:
                parse_timed_fault(f)
            except UserError as exc:
                self.bad(f"{key}: {exc}")
                ok = False
        return tuple(faults) if ok else None

    def parameters(self, value, key: str) -> tuple[tuple[str, float], ...] | None:
        """One set of parameters (a table NAME = VALUE), each checked as ``fly --param`` checks it:
        a known name of the vehicle's table, a value in its range."""
        if not isinstance(value, dict):
            self.bad(f"{key}: a table of NAME = VALUE ({{}} for the defaults), got {value!r}")
            return None
        from mavreact.fly.options import parse_param
        out, ok = [], True
        for name, v in value.items():
            if not isinstance(v, int | float) or isinstance(v, bool):
                self.bad(f"{key}.{name}: a number, got {v!r}")
                ok = False
                continue
            try:
                n, coerced, _ = parse_param(f"{name}={v}")
            except UserError as exc:
                self.bad(f"{key}.{name}: {str(exc).split(': ', 1)[-1]}")
                ok = False
                continue
            out.append((n, coerced))
        return tuple(sorted(out)) if ok else None

    def missions(self, patterns: list[str], key: str) -> list[str]:
        """Each pattern's files (absolute, sorted), each checked as ``fly`` checks it."""
        from mavreact.fly.options import mission_files_dir
        out: list[str] = []
        for pattern in patterns:
            full = pattern if Path(pattern).is_absolute() else str(self.base / pattern)
            found = sorted(glob.glob(full)) if glob.has_magic(pattern) else ([full] if Path(full).is_file() else [])
            if not found and not glob.has_magic(pattern) and "/" not in pattern:
                samples = mission_files_dir()
                if samples is not None and (samples / pattern).is_file():
                    found = [str(samples / pattern)]
            if not found:
                self.bad(f"{key}: {pattern}: no such mission file" if not glob.has_magic(pattern)
                         else f"{key}: {pattern}: the glob matches no file")
            for f in found:
                path = str(Path(f).resolve())
                if path not in self.missions_ok:
                    self.missions_ok[path] = self.mission_ok(Path(path), key)
                if self.missions_ok[path]:
                    out.append(path)
        return out

    def mission_ok(self, path: Path, key: str) -> bool:
        from mavreact.fly.options import read_flyable_mission
        try:
            read_flyable_mission(path)
        except (UserError, ValueError, OSError) as exc:  # MissionFileError: every problem of the file
            for line in str(exc).splitlines() or [type(exc).__name__]:
                self.bad(f"{key}: {line}" if str(path) in line else f"{key}: {path}: {line}")
            return False
        return True


def load_spec(path: str | Path, mode: str | None = None) -> Spec:
    """The checked spec at ``path`` with its runs; ``SpecError`` with every problem. ``mode``
    (``campaign --mode``) replaces the spec's ``[campaign] mode``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserError(f"{path}: cannot read the spec: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not valid TOML: {exc}") from None
    return check_spec(data, path, mode)


def check_batch(c: _Checker, where: str, est: list[str], sen: list[str], seeds: list[int], winds: list[str],
                turbulence: list[str], gusts: list, faults: list, params: list, missions: list[str]) -> None:
    """One line per axis of ``where`` (``axes.`` or ``runs[k].``) that batch mode cannot represent."""
    from .sequencer import PlanError, param_ok, plan_mission
    why = "batch mode cannot represent"
    one = {"estimators": "estimator", "winds": "wind", "seeds": "seed", "missions": "mission"}

    def k(key: str) -> str:  # a run's keys are singular
        return where + (one.get(key, key) if where.startswith("runs") else key)
    for key, values, ok, hint in (
            ("estimators", est, ("truth",), "it flies the true state, no estimator"),
            ("sensors", sen, ("ideal",), "it has no sensor models"),
            ("turbulence", turbulence, ("none",), "its plant has no air"),
            ("winds", winds, ("",), "its plant has no air")):
        bad = [v for v in values if v not in ok]
        if bad:
            give = "leave it out" if key in ("winds", "turbulence") else f"give {key} = {list(ok)}"
            c.bad(f"{k(key)}: {why} {', '.join(map(repr, bad))} ({hint}); {give}")
    if any(gusts):
        c.bad(f"{k('gusts')}: {why} gusts (its plant has no air)")
    if any(faults):
        c.bad(f"{k('faults')}: {why} faults (it has no fault injection)")
    if len(set(seeds)) > 1:
        c.bad(f"{k('seeds')}: batch mode has no noise: its {len(set(seeds))} seeds would fly the same flight; "
              "give one seed")
    names = sorted({n for p in params for n, _ in p if not param_ok(n)})
    if names:
        c.bad(f"{k('params')}: {why} {', '.join(names)} (it takes the controllers' gains RCT_KP..RCT_SAT, RCT_FF_*, "
              "SE3_* and the mission limits MPC_*, NAV_ACC_RAD)")
    for m in dict.fromkeys(missions):
        try:
            plan_mission(m)
        except PlanError as exc:
            c.bad(f"{k('missions')}: {m}: {exc}")


def check_spec(data: dict, path: Path, mode: str | None = None) -> Spec:
    c = _Checker(path.resolve().parent)
    c.unknown_keys(data, TOP_KEYS, "")
    table = data.get("campaign", {})
    if not isinstance(table, dict):
        c.bad(f"campaign: a table, got {table!r}")
        table = {}
    c.unknown_keys(table, CAMPAIGN_KEYS, "campaign.")
    spec_mode = table.get("mode", "lockstep")
    if not isinstance(spec_mode, str) or not c.choice(spec_mode, MODES, "campaign.mode"):
        spec_mode = "lockstep"
    mode = mode or spec_mode
    batch = mode == "batch"
    name = data.get("name", path.stem)
    if not isinstance(name, str):
        c.bad(f"name: a string, got {name!r}")
        name = path.stem
    axes = data.get("axes", {})
    runs_in = data.get("runs", [])
    flight = data.get("flight", {})
    for key, value, kind in (("axes", axes, dict), ("runs", runs_in, list), ("flight", flight, dict)):
        if not isinstance(value, kind):
            c.bad(f"{key}: a {'table' if kind is dict else 'list of tables ([[runs]])'}, got {value!r}")
    axes = axes if isinstance(axes, dict) else {}
    runs_in = runs_in if isinstance(runs_in, list) else []
    flight = flight if isinstance(flight, dict) else {}
    if not axes and not runs_in:
        c.bad("no runs: give [axes] with missions, or [[runs]]")
    c.unknown_keys(axes, AXIS_KEYS, "axes.")
    c.unknown_keys(flight, FLIGHT_KEYS, "flight.")

    defaults = {**DEFAULTS, **BATCH_DEFAULTS} if batch else DEFAULTS
    values = {k: axes.get(k, defaults.get(k)) for k in AXIS_KEYS}
    controllers = [v for v in c.str_list(values["controllers"], "axes.controllers") if c.controller(v, "axes.controllers")]
    estimators = [v for v in c.str_list(values["estimators"], "axes.estimators")
                  if c.choice(v, ESTIMATORS, "axes.estimators")]
    sensors = [v for v in c.str_list(values["sensors"], "axes.sensors") if c.choice(v, SENSORS, "axes.sensors")]
    seeds = c.seeds(values["seeds"], "axes.seeds")
    winds = [v for v in c.str_list(values["winds"], "axes.winds") if c.wind(v, "axes.winds")]
    turbulence = [v for v in c.str_list(values["turbulence"], "axes.turbulence")
                  if c.turbulence(v, "axes.turbulence")]
    gust_sets = [g for k, v in enumerate(c.values_of(values["gusts"], "axes.gusts"))
                 if (g := c.gusts(v, f"axes.gusts[{k}]")) is not None]
    fault_sets = [f for k, v in enumerate(c.values_of(values["faults"], "axes.faults"))
                  if (f := c.faults(v, f"axes.faults[{k}]")) is not None]
    param_sets = [p for k, v in enumerate(c.values_of(values["params"], "axes.params"))
                  if (p := c.parameters(v, f"axes.params[{k}]")) is not None]
    missions: list[str] = []
    if axes:
        if "missions" not in axes:
            c.bad("axes.missions: missing (the mission files to fly, globs allowed)")
        else:
            missions = c.missions(c.str_list(axes["missions"], "axes.missions"), "axes.missions")

    if axes and batch:
        check_batch(c, "axes.", estimators, sensors, seeds, winds, turbulence, gust_sets, fault_sets, param_sets,
                    missions)
    params: list[tuple] = []
    if axes:
        params = [(m, ctl, est, sen, seed, w, t, g, f, p) for m in missions for ctl in controllers
                  for est in estimators for sen in sensors for w in winds for t in turbulence for g in gust_sets
                  for f in fault_sets for p in param_sets for seed in seeds]
    for k, r in enumerate(runs_in):
        where = f"runs[{k}]"
        if not isinstance(r, dict):
            c.bad(f"{where}: a table, got {r!r}")
            continue
        c.unknown_keys(r, RUN_KEYS, f"{where}.")
        if "mission" not in r:
            c.bad(f"{where}.mission: missing")
            continue
        ms = c.missions(c.str_list(r["mission"], f"{where}.mission"), f"{where}.mission")
        ctl = r.get("controller", DEFAULTS["controllers"][0])
        est = r.get("estimator", defaults["estimators"][0])
        sen = r.get("sensors", defaults["sensors"][0])
        seed = r.get("seed", 0)
        wind = r.get("wind", "")
        turb = r.get("turbulence", "none")
        ok = True
        for key, value in (("controller", ctl), ("estimator", est), ("sensors", sen), ("wind", wind),
                           ("turbulence", turb)):
            if not isinstance(value, str):
                c.bad(f"{where}.{key}: a string, got {value!r}")
                ok = False
        ok = ok and c.controller(ctl, f"{where}.controller") & c.choice(est, ESTIMATORS, f"{where}.estimator") \
            & c.choice(sen, SENSORS, f"{where}.sensors") & c.wind(wind, f"{where}.wind") \
            & c.turbulence(turb, f"{where}.turbulence")
        s = c.seeds([seed], f"{where}.seed")
        g = c.gusts(r.get("gusts", ""), f"{where}.gusts")
        f = c.faults(r.get("faults", ""), f"{where}.faults")
        p = c.parameters(r.get("params", {}), f"{where}.params")
        if ok and batch:
            check_batch(c, f"{where}.", [est], [sen], s, [wind], [turb], [g or ()], [f or ()], [p or ()], ms)
        if ok and s and ms and g is not None and f is not None and p is not None:
            params += [(m, ctl, est, sen, s[0], wind, turb, g, f, p) for m in ms]

    timeout_s = flight.get("timeout_s", 600)
    if not isinstance(timeout_s, int | float) or isinstance(timeout_s, bool) or not 10 <= timeout_s <= 86400:
        c.bad(f"flight.timeout_s: wall seconds in [10, 86400], got {timeout_s!r}")
        timeout_s = 600
    keep = flight.get("keep", "all")
    if not isinstance(keep, str) or not c.choice(keep, KEEP, "flight.keep"):
        keep = "all"
    figures = flight.get("figures", False)
    if not isinstance(figures, bool):
        c.bad(f"flight.figures: true or false, got {figures!r}")
        figures = False
    if len(params) > MAX_RUNS:
        c.bad(f"{len(params)} runs: at most {MAX_RUNS}")
    if c.problems:
        raise SpecError(path, c.problems)
    runs = tuple(Run(i, *p, mode=mode) for i, p in enumerate(params))
    return Spec(path, name, runs, float(timeout_s), keep, figures, mode)

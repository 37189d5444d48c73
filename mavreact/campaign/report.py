"""The campaign's report (markdown, pure): success rate, tracking-error and energy distributions per
controller and per axis, why runs failed, and the worst runs with the one ``mavreact fly``
command that reproduces each."""
from __future__ import annotations

import math
from collections import Counter

AXES = ("controller", "mission", "estimator", "sensors", "wind", "turbulence", "gusts", "faults", "params", "seed")
WORST = 5


def _num(v) -> float | None:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _q(values: list[float], q: float) -> float:
    """The ``q`` quantile (linear between order statistics)."""
    s = sorted(values)
    pos = q * (len(s) - 1)
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def _fmt(v: float | None, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def _done(row: dict) -> bool:
    return str(row.get("status")) == "complete"


def group_lines(rows: list[dict], axis: str) -> list[str]:
    """One markdown table: per value of ``axis``, runs, success, and the RMS / max tracking error
    (median, 90th percentile, worst) of the flights that flew."""
    values = sorted({str(r.get(axis)) for r in rows}, key=lambda v: (0, int(v), "") if v.isdigit() else (1, 0, v))
    lines = [f"| {axis} | runs | complete | success | RMS median m | RMS p90 m | RMS worst m | max err worst m "
             "| max omega rad/s | max tau N m | saturated s | energy median kJ | energy p90 kJ | energy worst kJ |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for v in values:
        group = [r for r in rows if str(r.get(axis)) == v]
        ok = sum(_done(r) for r in group)
        rms = [x for x in (_num(r.get("rms_error_m")) for r in group) if x is not None]
        mx = [x for x in (_num(r.get("max_error_m")) for r in group) if x is not None]
        om = [x for x in (_num(r.get("max_rate_rad_s")) for r in group) if x is not None]
        tau = [x for x in (_num(r.get("max_torque_nm")) for r in group) if x is not None]
        sat = [x for x in (_num(r.get("time_saturated_s")) for r in group) if x is not None]
        kj = [x / 1000.0 for x in (_num(r.get("rotor_energy_j")) for r in group) if x is not None]
        lines.append(f"| {v or '-'} | {len(group)} | {ok} | {100 * ok / len(group):.0f}% | "
                     f"{_fmt(_q(rms, 0.5) if rms else None)} | {_fmt(_q(rms, 0.9) if rms else None)} | "
                     f"{_fmt(max(rms) if rms else None)} | {_fmt(max(mx) if mx else None)} | "
                     f"{_fmt(max(om) if om else None)} | {_fmt(max(tau) if tau else None)} | "
                     f"{_fmt(max(sat) if sat else None, '.2f')} | {_fmt(_q(kj, 0.5) if kj else None, '.2f')} | "
                     f"{_fmt(_q(kj, 0.9) if kj else None, '.2f')} | {_fmt(max(kj) if kj else None, '.2f')} |")
    return lines


def worst_runs(rows: list[dict], n: int = WORST) -> list[dict]:
    """Runs that did not complete first (errors, then failed flights), then the largest RMS error."""
    def key(r: dict):
        rank = {"error": 0, "crashed": 1, "failed": 1}.get(str(r.get("status")), 2)
        rms = _num(r.get("rms_error_m"))
        return (rank, -(rms if rms is not None else math.inf), int(r.get("index") or 0))
    return sorted(rows, key=key)[:n]


def report_text(name: str, rows: list[dict], wall_s: float | None = None, workers: str = "",
                mode: str = "lockstep") -> str:
    total = len(rows)
    ok = sum(_done(r) for r in rows)
    errors = sum(str(r.get("status")) == "error" for r in rows)
    lines = [f"# Campaign {name}", ""]
    lines.append(f"{total} runs: {ok} complete ({100 * ok / total if total else 0:.0f}%), "
                 f"{total - ok - errors} failed in flight ({sum(str(r.get('status')) == 'crashed' for r in rows)} "
                 f"crashed), {errors} could not be flown.")
    if wall_s:
        lines.append(f"Wall time of this invocation {wall_s:.1f} s{workers}.")
    if mode == "batch":
        from .batch import SHARED
        lines += ["", "Batch mode: each run flown in-process by the vectorised plant, controller and mission sequencer "
                  "(`campaign.batch`), on the true state, without the protocol, sensors, estimator, air or faults. "
                  "The metrics it shares with a lockstep `fly`: " + ", ".join(f"`{k}`" for k in SHARED
                                                                             if k not in ("status", "completed",
                                                                                          "reason", "wall_s"))
                  + "; the other columns are empty. Each run's command is the lockstep `fly` of the same run."]
    lines.append("")
    for axis in AXES:
        if len({str(r.get(axis)) for r in rows}) > 1 or axis == "controller":
            lines += [f"## Per {axis}", ""] + group_lines(rows, axis) + [""]
    reasons = Counter(str(r.get("reason")) for r in rows if not _done(r))
    if reasons:
        lines += ["## Why runs did not complete", "", "| count | reason |", "| ---: | --- |"]
        lines += [f"| {c} | {why.replace('|', '/')} |" for why, c in reasons.most_common()]
        lines.append("")
    lines += ["## Worst runs", "", "Each reproduced by the one command under it.", ""]
    for r in worst_runs(rows):
        lines.append(f"- run {r.get('index')} ({r.get('mission')}, {r.get('controller')}, {r.get('estimator')}, "
                     f"{r.get('sensors')}, " + (f"wind {r.get('wind')}, " if r.get("wind") else "")
                     + (f"{r.get('turbulence')} turbulence, " if r.get("turbulence") not in (None, "", "none") else "")
                     + "".join(f"{k} {r.get(k)}, " for k in ("gusts", "faults", "params") if r.get(k))
                     + f"seed {r.get('seed')}): {r.get('status')}, RMS "
                     f"{_fmt(_num(r.get('rms_error_m')))} m, max {_fmt(_num(r.get('max_error_m')))} m"
                     + (f"; {r.get('reason')}" if not _done(r) and r.get("reason") else ""))
        lines.append(f"  `{r.get('command')}`")
    lines += ["", "Energy is the rotors' shaft work ∫ Σ c_Q σ_i³ dt of the rotor speeds the law commanded "
              "(fly's `rotor_energy_j`, compare's formula); the pack's electrical energy is more by the motors' "
              "efficiency and the avionics.", ""]
    return "\n".join(lines)

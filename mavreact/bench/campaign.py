"""``mavreact bench campaign``: flights per hour of a campaign, by arrangement.

- ``campaign``: the whole spec flown by ``mavreact campaign --workers N`` (a local Dask cluster
  of N single-threaded worker processes, each flying one ``fly`` at a time), for each
  arrangement of ``--arrangements``: ``N`` (each flight's processes forked warm, its pair pinned
  to a CPU of its own: campaign's default), with ``:no-pin`` (pairs left to busy-poll on two
  CPUs) and/or ``:cold`` (each run's processes fresh interpreters: ``campaign --cold``); wall
  time from the command's start to its end (cluster start-up included), and the median of the
  runs' own wall times (``wall_s`` of the table: a run's fly from start to exit). An arrangement
  named more than once is measured each time, in the order given (interleave them to share the
  machine's load alike), and ``arrangements`` has the median of its measurements;
- ``sequential``: the same flights flown one ``mavreact fly`` at a time, each as the report's
  reproduce command has it (figures drawn, as a user's ``fly`` does), for the first
  ``--sequential K`` runs taken evenly across the spec, and extrapolated to the whole spec
  (``extrapolated: true`` when K is less than the runs).

Everything is written into a temporary directory that is removed at the end.
"""
from __future__ import annotations

import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_SPEC = Path(__file__).resolve().parents[2] / "mission_files" / "campaigns" / "docs40.toml"
# one busy-polling pair at a time; blocking (pinned) pairs side by side; each warm and cold
DEFAULT_ARRANGEMENTS = "2,2:cold,1:no-pin,1:no-pin:cold,2:no-pin"
OPTIONS = ("no-pin", "cold")


def add_arguments(p) -> None:
    p.add_argument("--spec", default=str(DEFAULT_SPEC), metavar="SPEC.toml",
                   help="the campaign (default: the README's 40 runs, mission_files/campaigns/docs40.toml)")
    p.add_argument("--arrangements", default=DEFAULT_ARRANGEMENTS, metavar="N[:no-pin][:cold],...",
                   help="the local clusters to measure: workers, pinned or not, warm or cold starts "
                        f"(default {DEFAULT_ARRANGEMENTS})")
    p.add_argument("--sequential", type=int, default=8, metavar="K",
                   help="flights flown one fly at a time, extrapolated to the spec (0: not measured; default 8)")


def _count(stdout: str) -> tuple[int, int]:
    """(runs, complete) from campaign's last line."""
    import re
    m = re.search(r"(\d+) runs: (\d+) complete", stdout)
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def run(args) -> dict:
    from mavreact.campaign.spec import load_spec
    from mavreact.errors import UserError

    spec = load_spec(args.spec)
    sizes = [parse_arrangement(word) for word in args.arrangements.split(",")]
    if args.sequential < 0:
        raise UserError(f"--sequential must be >= 0, got {args.sequential}")
    n_runs = len(spec.runs)
    result: dict = {"spec": str(spec.path), "runs": n_runs, "campaign": [], "sequential": None}
    with tempfile.TemporaryDirectory(prefix="mavreact-bench-campaign-") as tmp:
        for j, (n, pin, warm) in enumerate(sizes):
            out = Path(tmp) / f"{j}-workers-{n}-{'pin' if pin else 'free'}-{'warm' if warm else 'cold'}"
            t0 = time.monotonic()
            done = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec.path), "--out", str(out),
                                   "--workers", str(n)] + ([] if pin else ["--no-pin"]) + ([] if warm else ["--cold"]),
                                  capture_output=True, text=True)
            wall = time.monotonic() - t0
            runs, complete = _count(done.stdout)
            result["campaign"].append({"arrangement": name_of(n, pin, warm), "workers": n, "pinned": pin, "warm": warm,
                                       "wall_s": round(wall, 1), "runs": runs, "complete": complete,
                                       "exit": done.returncode, "flights_per_hour": round(3600 * runs / wall, 1),
                                       "run_wall_s_median": median_run_wall(out),
                                       "run_wall_s_median_by_mission": median_run_wall_by_mission(out)})
        k = min(args.sequential, n_runs)
        if k:
            picked = [spec.runs[round(i * (n_runs - 1) / max(1, k - 1))] for i in range(k)] if k > 1 else [spec.runs[0]]
            t0 = time.monotonic()
            complete = 0
            for j, r in enumerate(picked):
                argv = shlex.split(r.command())[1:]  # "mavreact fly ..." without "mavreact"
                done = subprocess.run([sys.executable, "-m", "mavreact", *argv, "--out", str(Path(tmp) / f"seq-{j}")],
                                      capture_output=True, text=True)
                complete += done.returncode == 0
            wall = time.monotonic() - t0
            result["sequential"] = {"flights": k, "complete": complete, "wall_s": round(wall, 1),
                                    "s_per_flight": round(wall / k, 2),
                                    "spec_wall_s": round(wall / k * n_runs, 1), "extrapolated": k < n_runs,
                                    "flights_per_hour": round(3600 * k / wall, 1)}
    result["arrangements"] = medians(result["campaign"])
    best = max(result["arrangements"], key=lambda c: c["flights_per_hour"], default=None)
    result["fastest"] = (f"campaign --workers {best['workers']}{'' if best['pinned'] else ' --no-pin'}"
                         f"{'' if best['warm'] else ' --cold'}" if best and (
        result["sequential"] is None or best["flights_per_hour"] >= result["sequential"]["flights_per_hour"])
        else "sequential fly")
    return result


def parse_arrangement(word: str) -> tuple[int, bool, bool]:
    """``N[:no-pin][:cold]`` as (workers, pinned, warm)."""
    from mavreact.errors import UserError
    n, *how = word.strip().split(":")
    if not n.isdigit() or not 1 <= int(n) <= 64 or any(h not in OPTIONS for h in how) or len(set(how)) < len(how):
        raise UserError(f"--arrangements: N[:no-pin][:cold] with N in [1, 64], got {word!r}")
    return int(n), "no-pin" not in how, "cold" not in how


def name_of(n: int, pin: bool, warm: bool) -> str:
    return f"{n}{'' if pin else ':no-pin'}{'' if warm else ':cold'}"


def run_walls(out: Path) -> dict[str, list[float]]:
    """The runs' ``wall_s`` in ``out/runs.csv`` by mission file name (empty without the table)."""
    import csv
    walls: dict[str, list[float]] = {}
    try:
        with open(out / "runs.csv", newline="") as f:
            for r in csv.DictReader(f):
                if r.get("wall_s"):
                    walls.setdefault(r["mission"], []).append(float(r["wall_s"]))
    except (OSError, ValueError, KeyError):
        return {}
    return walls


def median_run_wall(out: Path) -> float | None:
    """The median of the runs' ``wall_s`` in ``out/runs.csv`` (None without the table)."""
    import statistics
    walls = [w for ws in run_walls(out).values() for w in ws]
    return round(statistics.median(walls), 2) if walls else None


def median_run_wall_by_mission(out: Path) -> dict[str, float]:
    import statistics
    return {m: round(statistics.median(ws), 2) for m, ws in run_walls(out).items()}


def medians(measured: list[dict]) -> list[dict]:
    """One row per arrangement, in first-measured order: the median of its measurements."""
    import statistics
    rows: dict[str, list[dict]] = {}
    for m in measured:
        rows.setdefault(m["arrangement"], []).append(m)
    out = []
    for name, ms in rows.items():
        walls = [m["run_wall_s_median"] for m in ms if m["run_wall_s_median"] is not None]
        out.append({"arrangement": name, "workers": ms[0]["workers"], "pinned": ms[0]["pinned"],
                    "warm": ms[0]["warm"], "measurements": len(ms),
                    "wall_s": round(statistics.median(m["wall_s"] for m in ms), 1),
                    "flights_per_hour": round(statistics.median(m["flights_per_hour"] for m in ms), 1),
                    "flights_per_minute": round(statistics.median(m["flights_per_hour"] for m in ms) / 60, 1),
                    "run_wall_s_median": round(statistics.median(walls), 2) if walls else None,
                    "all_complete": all(m["runs"] == m["complete"] and m["exit"] == 0 for m in ms)})
    return out

"""``mavreact bench campaign``: flights per hour of a campaign, by arrangement.

- ``campaign``: the whole spec flown by ``mavreact campaign --workers N`` (a local Dask cluster
  of N single-threaded worker processes, each flying one ``fly`` at a time), for each
  arrangement of ``--arrangements``: ``N`` (each flight's pair pinned to a CPU of its own, the
  default) or ``N:no-pin`` (pairs left to busy-poll on two CPUs); wall time from the command's
  start to its end (cluster start-up included);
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


def add_arguments(p) -> None:
    p.add_argument("--spec", default=str(DEFAULT_SPEC), metavar="SPEC.toml",
                   help="the campaign (default: the README's 40 runs, mission_files/campaigns/docs40.toml)")
    p.add_argument("--arrangements", default="2,2:no-pin,1", metavar="N[:no-pin],...",
                   help="the local clusters to measure: workers, pinned or not (default 2,2:no-pin,1)")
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
    sizes = []
    for word in args.arrangements.split(","):
        n, _, how = word.strip().partition(":")
        if not n.isdigit() or not 1 <= int(n) <= 64 or how not in ("", "no-pin"):
            raise UserError(f"--arrangements: N or N:no-pin with N in [1, 64], got {word!r}")
        sizes.append((int(n), how != "no-pin"))
    if args.sequential < 0:
        raise UserError(f"--sequential must be >= 0, got {args.sequential}")
    n_runs = len(spec.runs)
    result: dict = {"spec": str(spec.path), "runs": n_runs, "campaign": [], "sequential": None}
    with tempfile.TemporaryDirectory(prefix="mavreact-bench-campaign-") as tmp:
        for n, pin in sizes:
            out = Path(tmp) / f"workers-{n}-{'pin' if pin else 'free'}"
            t0 = time.monotonic()
            done = subprocess.run([sys.executable, "-m", "mavreact", "campaign", str(spec.path), "--out", str(out),
                                   "--workers", str(n)] + ([] if pin else ["--no-pin"]), capture_output=True, text=True)
            wall = time.monotonic() - t0
            runs, complete = _count(done.stdout)
            result["campaign"].append({"workers": n, "pinned": pin, "wall_s": round(wall, 1), "runs": runs, "complete": complete,
                                       "exit": done.returncode, "flights_per_hour": round(3600 * runs / wall, 1)})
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
    best = max(result["campaign"], key=lambda c: c["flights_per_hour"], default=None)
    result["fastest"] = (f"campaign --workers {best['workers']}{'' if best['pinned'] else ' --no-pin'}" if best and (
        result["sequential"] is None or best["flights_per_hour"] >= result["sequential"]["flights_per_hour"])
        else "sequential fly")
    return result

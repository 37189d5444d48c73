"""Do two trees fly the same flights to the last bit? The guard of a change meant to leave every
number alone (a speed-up of the controller's control step).

``python tests/tools/flight_identity.py OLD_TREE [NEW_TREE]`` (NEW_TREE default: this tree): flies
each of ``FLIGHTS`` with ``fly --speed max --no-dashboard --no-bus`` (the EKF on realistic seeded
sensors) in both trees, two flights at a time, and compares truth.csv, law.csv and estimator.csv
row for row up to the shorter file (a file stopped later only holds more rows of the vehicle at
rest after its touchdown, as ``tests/integration/test_fly_determinism.py`` says) and summary.json
but its directory. Make OLD_TREE with ``git archive main | tar -x -C DIR``. Prints one line per
flight and exits 1 on any difference (naming the file and its first differing row).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HOP = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
       "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t3\t1\n"
       "2\t0\t3\t16\t0\t0\t0\t0\t47.3977690\t8.545594\t3\t1\n"
       "3\t0\t3\t21\t0\t0\t0\t0\t47.3977690\t8.545594\t0\t1\n")
# name -> (mission, extra fly arguments): the demo (loiter, speed changes, a region of interest),
# and a hop on the feed-forward controller with the integral term, wind and a motor fault
FLIGHTS: dict[str, tuple[str, tuple[str, ...]]] = {
    "demo": ("mission_files/demo.waypoints", ("--seed", "4")),
    "hop-ff-fault": ("hop.waypoints", ("--seed", "7", "--controller", "reactive-ff", "--param", "RCT_KI=0.5",
                                       "--wind", "1,2,0", "--fault", "3:motor:1:thrust:90")),
    "hop-se3": ("hop.waypoints", ("--seed", "9", "--controller", "se3", "--turbulence", "light")),
}
COMPARED = ("truth.csv", "law.csv", "estimator.csv")


def fly(tree: Path, name: str, out: Path, instance: int) -> Path:
    mission, extra = FLIGHTS[name]
    if mission == "hop.waypoints":
        (out.parent / mission).write_text(HOP)
        mission = str(out.parent / mission)
    r = subprocess.run([sys.executable, "-m", "mavreact", "fly", mission, "--speed", "max", "--no-dashboard",
                        "--no-bus", "--no-figures", "--out", str(out), "--instance", str(instance), *extra],
                       cwd=tree, capture_output=True, text=True, timeout=600,
                       env=dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(tree)))
    if r.returncode != 0:
        raise SystemExit(f"{tree}: fly {name} failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    return out


def differences(a: Path, b: Path) -> list[str]:
    found = []
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    sa.pop("directory", None), sb.pop("directory", None)
    if sa != sb:
        found.append("summary.json differs")
    for f in COMPARED:
        x, y = (a / f).read_text().splitlines(), (b / f).read_text().splitlines()
        n = min(len(x), len(y))
        for k in range(n):
            if x[k] != y[k]:
                found.append(f"{f} row {k}: {x[k]!r} != {y[k]!r}")
                break
        if n < 100:
            found.append(f"{f}: only {n} rows")
    return found


def main(argv: list[str]) -> int:
    if not 1 <= len(argv) <= 2:
        print("usage: flight_identity.py OLD_TREE [NEW_TREE]", file=sys.stderr)
        return 2
    old, new = Path(argv[0]).resolve(), Path(argv[1] if len(argv) > 1 else ".").resolve()
    for tree in (old, new):
        if not (tree / "mavreact" / "__main__.py").exists():
            print(f"{tree}: not a mavreact tree", file=sys.stderr)
            return 2
    tmp = Path(tempfile.mkdtemp(prefix="flight_identity_"))
    jobs = [(tree, name, tmp / label / name, 3400 + 2 * j + (label == "new"))
            for j, name in enumerate(FLIGHTS) for tree, label in ((old, "old"), (new, "new"))]
    for _, _, out, _ in jobs:
        out.parent.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda job: fly(*job), jobs))
    bad = 0
    for name in FLIGHTS:
        found = differences(tmp / "old" / name, tmp / "new" / name)
        bad += bool(found)
        print(f"{name}: " + ("identical" if not found else "; ".join(found)))
    print(f"flights in {tmp}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""The late-step metric of ``mavreact bench bus`` (fleet_realtime_max) on made-up timings."""
from __future__ import annotations

import json

from mavreact.bench.bus import EXCHANGE_HZ, _late_fraction

P = 1.0 / EXCHANGE_HZ


def write(tmp_path, arrivals):
    path = tmp_path / "timing.json"
    path.write_text(json.dumps({"arrival_s": arrivals, "compute_s": [0.0] * len(arrivals)}))
    return path


def test_that_a_vehicle_on_schedule_has_no_late_steps(tmp_path):
    arrivals = [100.0 + k * P + (0.0005 if k % 2 else 0.0) for k in range(2500)]  # 0.5 ms jitter
    assert _late_fraction(write(tmp_path, arrivals), 101.0, 109.0) == 0.0


def test_that_a_stall_makes_the_steps_behind_schedule_late(tmp_path):
    # 2000 steps; from step 1000 on everything is 20 ms (5 periods) behind schedule.
    arrivals = [100.0 + k * P + (0.020 if k >= 1000 else 0.0) for k in range(2000)]
    # Window [100, 108]: steps 0..999 on time, steps 1000..1994 late (those inside the window).
    in_window = [t for t in arrivals if 100.0 <= t <= 108.0]
    late = sum(1 for k, t in enumerate(arrivals) if 100.0 <= t <= 108.0 and k >= 1000)
    expected = int(8.0 * EXCHANGE_HZ)
    frac = _late_fraction(write(tmp_path, arrivals), 100.0, 108.0)
    assert frac == (late + expected - len(in_window)) / expected
    assert 0.49 < frac < 0.51


def test_that_missing_steps_count_as_late(tmp_path):
    arrivals = [100.0 + k * 2 * P for k in range(1000)]  # half real time: every step late or missing
    assert _late_fraction(write(tmp_path, arrivals), 100.0, 104.0) > 0.5
    assert _late_fraction(tmp_path / "absent.json", 0.0, 1.0) == 1.0


def test_that_a_long_stall_counts_the_steps_it_cost_not_every_step_after_it():
    from mavreact.bench.fleet_metrics import late_fraction, late_steps
    # 3000 steps on schedule, except a 300 ms stall after step 1000: the simulator re-anchors
    # (sitl.pacing, lag > 0.25 s) and carries on on time from there, 300 ms behind the old schedule.
    arrivals = [100.0 + k * P + (0.300 if k > 1000 else 0.0) for k in range(3000)]
    assert late_steps(arrivals, P) == 1  # the step after the stall; the rest is on the new schedule
    end = arrivals[-1]
    expected = int((end - 100.0) * EXCHANGE_HZ)
    missing = expected - len(arrivals)  # the steps the stall skipped (0.3 s of 4 ms steps, less the fence post)
    assert 72 <= missing <= 75
    assert late_fraction(arrivals, 100.0, end, EXCHANGE_HZ) == (1 + missing) / expected
    # a short stall (40 ms) the simulator catches up: the steps behind by more than a period
    caught = [100.0 + k * P + max(0.0, 0.040 - 0.002 * (k - 1000)) * (k > 1000) for k in range(3000)]
    behind = sum(1 for k, t in enumerate(caught) if t - (100.0 + k * P) > P)
    assert late_steps(caught, P) == behind and 10 < behind < 20


def test_that_the_cpu_bound_is_the_cores_over_the_cost_of_one_vehicle():
    from mavreact.bench.fleet_metrics import cpu_bound
    assert cpu_bound(2, 15.0) == 13  # 200 % / 15 % per vehicle
    assert cpu_bound(2, 0.0) == 0


def test_that_a_fleet_size_passes_on_the_median_of_its_trials():
    from mavreact.bench.bus_fleet import summarize
    keys = ("cpu_pct_sitl_per_vehicle", "cpu_pct_controller_per_vehicle", "cpu_pct_router", "cpu_pct_dashboard",
            "cpu_pct_others", "cpu_pct_steal", "load_avg_1min", "dashboard_vehicles_on_screen")

    def run(late):
        return {"worst_late_fraction": late, "late_ms_p99": 1.0, **{k: 10.0 for k in keys}}
    one_bad = summarize(4, [run(0.002), run(0.5), run(0.004)])  # one trial hit by a stall elsewhere
    assert one_bad["passed"] and one_bad["worst_late_fraction_median"] == 0.004
    assert not summarize(4, [run(0.02), run(0.5), run(0.004)])["passed"]
    # 10 % sim + 10 % controller each, router and dashboard 10 % shared by 4: 25 % a vehicle
    assert one_bad["cpu_pct_per_vehicle_all_in"] == 25.0


def test_that_the_machine_busy_time_counts_a_process_that_ran_and_ended_in_between():
    """A child that burns CPU and is reaped inside the sample is counted (in its parent's
    reaped-children time), against its own rusage; and no more than the cores' wall time."""
    import resource
    import subprocess
    import sys

    from mavreact.bench.fleet_metrics import machine_cpu_s
    before_children = resource.getrusage(resource.RUSAGE_CHILDREN)
    import os
    import time
    wall0, busy0 = time.monotonic(), machine_cpu_s()[0]
    subprocess.run([sys.executable, "-c", "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.4: pass"],
                   check=True)
    busy1, wall1 = machine_cpu_s()[0], time.monotonic()
    after_children = resource.getrusage(resource.RUSAGE_CHILDREN)
    child_s = (after_children.ru_utime + after_children.ru_stime) - (before_children.ru_utime + before_children.ru_stime)
    assert child_s >= 0.4
    # the child's time is in; the rest of the machine (this test's own process among it) adds
    # at most the wall time on every core
    assert child_s - 0.02 <= busy1 - busy0 <= (wall1 - wall0) * (os.cpu_count() or 1) + 0.05

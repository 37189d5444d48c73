"""One trial of ``bench bus``'s fleet (``bench.bus_fleet.fly_fleet``): two vehicles as ``up``
groups them (EKF, realistic sensors), the real ``mavreact dashboard --zenoh`` on a
pseudo-terminal, a ``mavreact router``. What it reports is read off the processes themselves:
the dashboard's niceness is the one it runs at (``--dashboard-nice``), the processes' CPU is
their own, and each vehicle's late share is a share. What the dashboard shows within the
trial's fixed window is not asserted: a dashboard below the vehicles' priority on a machine
busy with other tests may not have drawn yet (the bench itself runs on a quiet machine)."""
from __future__ import annotations

import os

from mavreact.bench.bus import _start_router
from mavreact.bench.bus_fleet import fly_fleet
from mavreact.processes import stop_groups


def test_a_fleet_trial_reports_the_dashboard_at_the_niceness_it_was_given(tmp_path):
    router, endpoint = _start_router(tmp_path)
    try:
        result = fly_fleet(endpoint, tmp_path / "fleet", 2, 1.0, router.pid, dashboard_nice=7)
    finally:
        stop_groups([router], 10.0)
    assert result["vehicles"] == 2
    assert result["dashboard_nice"] == 7
    assert 0 <= result["dashboard_vehicles_on_screen"] <= 2
    assert 0.0 <= result["worst_late_fraction"] <= 1.0
    assert result["cpu_pct_controller_per_vehicle"] > 0.0 and result["cpu_pct_sitl_per_vehicle"] > 0.0
    assert os.getpriority(os.PRIO_PROCESS, 0) == 0  # the test run's own priority is untouched

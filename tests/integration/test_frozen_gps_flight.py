"""A GPS that freezes in a 10 m hover (``fault inject gps stuck``, issue 24 item 2), real processes,
realistic sensors, the controller on its EKF, the truth read back from the simulator's CSV: the
freeze is found within a second of sim time (in the air a fix repeated bit for bit is frozen:
``estimation.frozen_gps``), and the vehicle lands under the no-position failsafe near where the
fault began, its reported position never far from the truth (as with the GPS lost). Before:
3-21 s to detect, and the pinned estimate dragged the vehicle 15 m to 46 km."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from fault_table import one_run  # noqa: E402

pytestmark = [pytest.mark.integration, pytest.mark.slow]


def test_that_a_frozen_gps_in_a_hover_is_found_at_once_and_the_vehicle_lands_near_the_fault():
    r = one_run("stuck", seed=3, speed="4")  # lockstep: the detection and the landing in sim time, faster paced
    assert r["detect_s"] is not None and r["detect_s"] < 1.5, r
    assert r["disarmed"] and "LAND" in r["modes"], r
    assert r["touchdown_from_fault_m"] < 20.0 and r["estimate_error_m"] < 25.0, r

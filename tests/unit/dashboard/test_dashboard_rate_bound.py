"""The dashboard's angular-rate bound is the flying controller's, with the vehicle's own
settings: for the feed-forward law (alpha / k_omega) sqrt(J_max / J_min) with the RCT_J* the
vehicle answered, the defaults where it answered none."""
from __future__ import annotations

import math

from mavreact.control.feedforward import DEFAULT_FEEDFORWARD
from mavreact.dashboard.snapshot import VehicleSnapshot

FF = 1  # RCT_CTRL of reactive-ff


def test_the_feedforward_bound_uses_the_vehicles_inertia():
    snap = VehicleSnapshot(1, alpha_nm=5.0, k_omega=3.0, controller=FF, ff_inertia_kg_m2=(0.1, 0.1, 0.4))
    assert math.isclose(snap.rate_bound_rad_s, 5.0 / 3.0 * math.sqrt(0.4 / 0.1))


def test_without_the_vehicles_inertia_the_laws_default_is_used():
    j = DEFAULT_FEEDFORWARD.inertia_kg_m2
    snap = VehicleSnapshot(1, alpha_nm=5.0, k_omega=3.0, controller=FF)
    assert math.isclose(snap.rate_bound_rad_s, 5.0 / 3.0 * math.sqrt(max(j) / min(j)))


def test_the_papers_law_keeps_alpha_over_k_omega():
    snap = VehicleSnapshot(1, alpha_nm=5.0, k_omega=3.0, controller=0, ff_inertia_kg_m2=(0.1, 0.1, 0.4))
    assert math.isclose(snap.rate_bound_rad_s, 5.0 / 3.0)

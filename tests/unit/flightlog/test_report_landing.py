"""The report's tracking figures are taken in flight, against a reference the vehicle can
reach; the landing (the reference sinking below the ground) is reported on its own."""
from __future__ import annotations

import pytest

from mavreact.flightlog.flight import TRUTH_COLUMNS, load_flight
from mavreact.flightlog.report import summarize
from mavreact.vehicle.logger.law_log import LawLog


def _flight(tmp_path):
    """Take off from (0, 0, 0), hover 0.1 m off the reference at 10 m, land at 0.7 m/s 0.3 m
    east of the target while the reference goes 1 m below the vehicle, then rest."""
    law = LawLog(tmp_path / "law.csv", rate_hz=10.0)
    rows = []
    for k in range(0, 400):
        t = k * 0.1
        if t < 5.0:  # on the ground, armed, before the climb: landing phase (ON_GROUND)
            z, pdz, landing, vz = 0.0, 0.0, 1, 0.0
        elif t < 20.0:  # flying
            z, pdz, landing, vz = -10.0, -10.1, 0, 0.0
        else:  # descending at 0.7 m/s, the reference 1 m below; then on the ground
            z = min(0.0, -10.0 + 0.7 * (t - 20.0))
            pdz, landing, vz = z + 1.0, 1, (0.7 if z < 0.0 else 0.0)
        law.record(round(t * 1e6), (0.0, 0.0, pdz), (0.0, 0.3 if landing and t > 5 else 0.0, z), 42.0,
                   (0.0, 0.0, 0.0), 0, landing, 1)
        rows.append([t, 0.0, 0.3 if landing and t > 5 else 0.0, z, 1, 0, 0, 0, 0, 0, vz, 0, 0, 0, 42, 0, 0, 0,
                     "", "", ""])
    law.close()
    text = ",".join(TRUTH_COLUMNS) + "\n" + "".join(",".join(str(v) for v in r) + "\n" for r in rows)
    (tmp_path / "truth.csv").write_text(text)
    return load_flight(tmp_path)


def test_that_tracking_excludes_the_landing_and_the_landing_is_reported_apart(tmp_path):
    s = summarize(_flight(tmp_path))
    assert s["max_error_m"] == pytest.approx(0.1)  # not the 1 m of the sinking reference
    assert s["rms_error_m"] == pytest.approx(0.1)
    assert "in flight" in s["error_source"]
    land = s["landing"]
    assert land["started_s"] == pytest.approx(20.0)
    assert land["touchdown_speed_m_s"] == pytest.approx(0.7)
    assert land["distance_from_target_m"] == pytest.approx(0.3)
    assert s["controller"] == "reactive-ff"
    assert s["controller_bounds"]["reactive-ff"]["torque_bound_nm"] == pytest.approx(5.0)  # α: Theorem 2 as stated

"""The controller's law log: rows on a fixed sim-time grid, .part until closed, and readable
back by the flight loader with the columns it writes."""
from __future__ import annotations

import pytest

from mavreact.flightlog.flight import LAW_COLUMNS, LAW_OPTIONAL, load_law
from mavreact.vehicle.logger.law_log import LAW_HEADER, LawLog


def fly(path, steps: int, period_us: int = 4000, start_us: int = 0) -> LawLog:
    log = LawLog(path)
    for k in range(steps):
        t = start_us + k * period_us
        log.record(t, (1.0, 2.0, -3.0 - k), (0.5, 2.0, -3.0), 40.0 + k, (0.1, -0.2, 0.0))
    return log


def test_that_250_hz_steps_give_rows_at_50_hz_of_sim_time(tmp_path):
    log = fly(tmp_path / "law.csv", 26)  # 0 .. 100 ms
    assert (tmp_path / "law.csv.part").exists() and not (tmp_path / "law.csv").exists()
    log.close()
    log.close()  # idempotent
    assert not (tmp_path / "law.csv.part").exists()
    law = load_law(tmp_path / "law.csv")
    assert list(law["t"]) == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08, 0.10])
    assert list(law["pdz"]) == [-3.0, -8.0, -13.0, -18.0, -23.0, -28.0]  # steps 0, 5, 10, ...
    assert law["thrust"][1] == 45.0 and law["tau_y"][0] == -0.2


def test_that_a_late_start_keeps_the_grid_and_the_header_is_what_the_loader_reads(tmp_path):
    log = fly(tmp_path / "law.csv", 10, start_us=46_276_000)  # armed at an odd time
    log.close()
    law = load_law(tmp_path / "law.csv")
    assert list(law["t"]) == pytest.approx([46.276, 46.28, 46.30])  # the first step, then on the 20 ms grid
    assert LAW_HEADER.split(",") == list(LAW_COLUMNS) + list(LAW_OPTIONAL)
    assert list(law["mission_seq"]) == [-1, -1, -1]  # not in a mission


def test_that_the_mission_item_flown_is_recorded(tmp_path):
    log = LawLog(tmp_path / "law.csv")
    for k, seq in enumerate([-1, 0, 0, 1, -1]):
        log.record(k * 20_000, (0.0, 0.0, -1.0), (0.0, 0.0, -1.0), 42.0, (0.0, 0.0, 0.0), seq)
    log.close()
    assert list(load_law(tmp_path / "law.csv")["mission_seq"]) == [-1, 0, 0, 1, -1]


def test_that_identical_flights_give_byte_identical_logs(tmp_path):
    fly(tmp_path / "a.csv", 50).close()
    fly(tmp_path / "b.csv", 50).close()
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()

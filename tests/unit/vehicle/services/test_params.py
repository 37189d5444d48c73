"""The parameter table: defaults are the paper's case 1, ranges are enforced, files load
with line numbers in errors and save atomically, and gains follow every change."""
from __future__ import annotations

import math
import time

import pytest

from mavreact.control.gains import CASE1, Saturation, ThrustLaw
from mavreact.control.mixer import PAPER_QUAD_GEOMETRY
from mavreact.errors import UserError
from mavreact.vehicle.services.params import SPECS, ParamTable, SetResult


def test_that_defaults_give_the_case1_gains_and_the_paper_quad_mixer():
    t = ParamTable()
    assert t.gains == CASE1
    assert t.mixer_geometry == PAPER_QUAD_GEOMETRY
    assert t.mass_kg == 4.34


def test_that_every_default_is_inside_its_range_and_names_fit_param_id():
    for s in SPECS:
        assert s.check(s.default) is None, s.name
        assert len(s.name) <= 16


def test_that_a_change_is_seen_by_the_next_gains_read():
    t = ParamTable()
    v0 = t.version
    assert t.set("RCT_KP", 3.5) == (SetResult.OK, "")
    assert t.gains.k_p == 3.5 and t.version == v0 + 1
    t.set("RCT_THR_LAW", 1)
    t.set("RCT_SAT", 1)
    assert t.gains.thrust_law is ThrustLaw.PROJ and t.gains.saturation is Saturation.HARD


@pytest.mark.parametrize("name,value", [("RCT_KP", 0.0), ("RCT_KP", 1e6), ("RCT_ALPHA", math.nan),
                                        ("RCT_THR_LAW", 0.5), ("RCT_SAT", 2)])
def test_that_out_of_range_values_are_refused_and_change_nothing(name, value):
    t = ParamTable()
    before = dict(t.values)
    result, reason = t.set(name, value)
    assert result is SetResult.REFUSED and name in reason
    assert t.values == before and t.version == 0


def test_that_unknown_names_are_reported():
    assert ParamTable().set("NOPE", 1.0)[0] is SetResult.UNKNOWN


def test_that_a_params_file_loads_and_changes_are_saved(tmp_path):
    f = tmp_path / "vehicle.params"
    f.write_text("# gains\nRCT_KP 2.5\n1\t1\tRCT_KD\t1.5\t9\n")
    t = ParamTable(path=f)
    assert t["RCT_KP"] == 2.5 and t["RCT_KD"] == 1.5
    t.set("RCT_KW", 4.0)
    t.close()  # the change is written by the table's writer thread (the control loop never waits for it)
    again = ParamTable(path=f)
    assert again["RCT_KW"] == 4.0 and again["RCT_KP"] == 2.5
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp file left


def test_that_a_change_is_saved_off_the_callers_thread(tmp_path, monkeypatch):
    import threading

    from mavreact import atomic_file
    f = tmp_path / "vehicle.params"
    t = ParamTable(path=f)
    writers = []
    real = atomic_file.write_atomic

    def slow_disk(path, data, new_mode=0o600):
        writers.append(threading.current_thread().name)
        time.sleep(0.2)  # an fsync on a loaded disk
        real(path, data, new_mode)

    monkeypatch.setattr(atomic_file, "write_atomic", slow_disk)
    start = time.perf_counter()
    for k in range(20):  # a ground station's parameter upload, in the control loop's thread
        assert t.set("RCT_KW", 4.0 + 0.01 * k) == (SetResult.OK, "")
    assert time.perf_counter() - start < 0.1  # before: 20 synchronous atomic writes
    t.close()
    assert ParamTable(path=f)["RCT_KW"] == pytest.approx(4.19)  # the newest value, written at last
    assert threading.current_thread().name not in writers and len(writers) < 20  # older texts dropped
    t.set("RCT_KW", 5.0)  # after close (at exit): written at once
    assert ParamTable(path=f)["RCT_KW"] == 5.0


@pytest.mark.parametrize("text,needle", [("RCT_KP two\n", ":1: RCT_KP value"), ("\nBOGUS 1\n", ":2: unknown parameter"),
                                         ("RCT_KP 0\n", ":1: RCT_KP=0 outside"), ("RCT_KP\n", ":1: expected")])
def test_that_a_bad_params_file_is_one_line_naming_file_and_line(tmp_path, text, needle):
    f = tmp_path / "bad.params"
    f.write_text(text)
    with pytest.raises(UserError) as exc:
        ParamTable(path=f)
    assert needle in str(exc.value) and str(f) in str(exc.value) and "\n" not in str(exc.value)


def test_that_integer_parameters_are_int32_and_travel_bytewise():
    import struct

    from mavreact.protocol.param_wire import (
        MAV_PARAM_TYPE_INT32,
        MAV_PARAM_TYPE_REAL32,
        decode_wire_value,
        encode_wire_value,
    )
    spec = {s.name: s for s in SPECS}
    assert spec["RCT_THR_LAW"].param_type == MAV_PARAM_TYPE_INT32
    assert spec["RCT_KP"].param_type == MAV_PARAM_TYPE_REAL32
    for n in (0, 1, -1, 7, 2 ** 31 - 1, -2 ** 31, 1310988):
        raw = encode_wire_value(n, MAV_PARAM_TYPE_INT32)
        assert struct.pack("<f", raw) == struct.pack("<i", n)  # the int's own bytes, not a cast
        assert decode_wire_value(raw, MAV_PARAM_TYPE_INT32) == n
    assert decode_wire_value(struct.unpack("<f", struct.pack("<i", 1))[0], MAV_PARAM_TYPE_INT32) == 1  # 1.4e-45
    assert decode_wire_value(2.5, MAV_PARAM_TYPE_REAL32) == 2.5


def test_that_a_set_of_the_wrong_type_is_refused_and_changes_nothing():
    t = ParamTable()
    assert t.set("RCT_THR_LAW", 1, 9)[0] is SetResult.WRONG_TYPE
    assert t.set("RCT_KP", 3, 6)[0] is SetResult.WRONG_TYPE
    assert t.version == 0 and t["RCT_THR_LAW"] == 0
    assert t.set("RCT_THR_LAW", 1, 6) == (SetResult.OK, "") and isinstance(t["RCT_THR_LAW"], int)


def test_that_the_params_file_keeps_types_in_qgc_format(tmp_path):
    f = tmp_path / "vehicle.params"
    t = ParamTable(path=f, sysid=7)
    t.set("RCT_THR_LAW", 1)
    t.set("RCT_KP", 2.25)
    t.close()
    rows = {line.split("\t")[2]: line.split("\t") for line in f.read_text().splitlines() if not line.startswith("#")}
    assert rows["RCT_THR_LAW"] == ["7", "1", "RCT_THR_LAW", "1", "6"]
    assert rows["RCT_KP"] == ["7", "1", "RCT_KP", "2.25", "9"]
    again = ParamTable(path=f)
    assert again["RCT_THR_LAW"] == 1 and isinstance(again["RCT_THR_LAW"], int) and again["RCT_KP"] == 2.25


def test_that_a_qgc_file_line_of_the_wrong_type_names_file_and_line(tmp_path):
    f = tmp_path / "bad.params"
    f.write_text("1\t1\tRCT_KP\t2.0\t9\n1\t1\tRCT_SAT\t1\t9\n")
    with pytest.raises(UserError) as exc:
        ParamTable(path=f)
    assert f"{f}:2: RCT_SAT has MAV_PARAM_TYPE '9'" in str(exc.value)

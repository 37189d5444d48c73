"""The atomic store: the mission changes only on a complete, valid upload."""
from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from mavreact.mission.items import FRAME_GLOBAL_RELATIVE_ALT_INT, FRAME_LOCAL_NED, NAV_WAYPOINT, MissionItem
from mavreact.mission.store import MissionStore, mission_id
from mavreact.mission.validate import MissionResult as R


def mission(n, z=10.0):
    return [MissionItem(i, FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, x=473977420 + 100 * i, y=85455940, z=z)
            for i in range(n)]


def upload(store, items):
    up = store.begin_upload(len(items))
    for it in items:
        v = up.add(it)
        if not v.ok:
            return v
    return store.commit(up)


def test_that_a_complete_upload_replaces_the_mission():
    store = MissionStore()
    assert upload(store, mission(3)).ok
    assert store.items == tuple(mission(3)) and store.count == 3 and store.mission_id != 0


def test_that_an_abandoned_upload_leaves_the_old_mission():
    store = MissionStore()
    upload(store, mission(3))
    old, old_id = store.items, store.mission_id
    up = store.begin_upload(5)
    for it in mission(5, z=20.0)[:4]:
        assert up.add(it).ok
    # the upload is dropped (timeout, cancel, new MISSION_COUNT): nothing changed
    assert store.items == old and store.mission_id == old_id
    assert store.commit(up).result is R.INVALID_SEQUENCE
    assert store.items == old


def test_that_an_invalid_item_is_refused_and_the_old_mission_stays():
    store = MissionStore()
    upload(store, mission(2))
    bad = mission(3)
    bad[1] = bad[1].replace(param2=-1.0)
    verdict = upload(store, bad)
    assert verdict.result is R.INVALID_PARAM2
    assert store.items == tuple(mission(2))


def test_that_out_of_order_items_are_invalid_sequence():
    store = MissionStore()
    up = store.begin_upload(3)
    assert up.add(mission(3)[0]).ok
    verdict = up.add(mission(3)[2])
    assert verdict.result is R.INVALID_SEQUENCE and "expecting item 1" in verdict.reason
    assert up.next_seq == 1


def test_that_a_mission_over_the_limit_is_no_space():
    store = MissionStore(limit_items=2000)
    verdict = store.begin_upload(2001)
    assert verdict.result is R.NO_SPACE and "2000" in verdict.reason
    assert not hasattr(store.begin_upload(2000), "result")


def test_that_clear_empties_the_mission_and_the_id_is_zero():
    store = MissionStore()
    upload(store, mission(2))
    gen = store.generation
    store.clear()
    assert store.items == () and store.mission_id == 0 and store.generation == gen + 1


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 100), st.floats(0, 50), st.floats(allow_nan=True, allow_infinity=False),
                          st.floats(-1000, 1000), st.floats(-1000, 1000), st.floats(-100, 0)), min_size=1, max_size=20))
def test_that_items_come_back_exactly_as_uploaded(rows):
    items = [MissionItem(i, FRAME_LOCAL_NED, NAV_WAYPOINT, param1=h, param2=r, param4=yaw, x=x, y=y, z=z)
             for i, (h, r, yaw, x, y, z) in enumerate(rows)]
    store = MissionStore()
    assert upload(store, items).ok
    for got, sent in zip(store.items, items):
        for field in ("seq", "frame", "command", "param1", "param2", "x", "y", "z"):
            assert getattr(got, field) == getattr(sent, field)
        assert got.param4 == sent.param4 or (math.isnan(got.param4) and math.isnan(sent.param4))


def test_that_the_mission_id_changes_with_the_content():
    assert mission_id(tuple(mission(3))) != mission_id(tuple(mission(3, z=11.0)))
    assert mission_id(()) == 0

"""The mission protocol for the three mission types (mavlink.io: MAV_MISSION_TYPE on every
message of a transfer): fence and rally points upload, download and clear on their own
stores, leave the mission alone, and are refused with the right MAV_MISSION_RESULT."""
from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink
from test_mission_service import SYSID, Context, Ground, items

from mavreact.mission import fence_items as fi
from mavreact.mission.items import FRAME_GLOBAL, FRAME_GLOBAL_RELATIVE_ALT, MissionItem
from mavreact.mission.validate import MissionResult as R
from mavreact.vehicle.link.mission_protocol import MissionService

FENCE, RALLY, ALL = 1, 2, 255
LOCAL_ENU = mavlink.MAV_FRAME_LOCAL_ENU
LAT, LON = 473977420, 85455940


def polygon(first_seq, n, command=fi.FENCE_POLYGON_INCLUSION, size=2000):
    corners = [(LAT - size, LON - size), (LAT - size, LON + size), (LAT + size, LON + size), (LAT + size, LON - size)]
    return [MissionItem(first_seq + k, FRAME_GLOBAL, command, autocontinue=0, param1=float(n), x=corners[k % 4][0],
                        y=corners[k % 4][1], mission_type=FENCE) for k in range(n)]


def circle(seq, radius=30.0, command=fi.FENCE_CIRCLE_EXCLUSION):
    return MissionItem(seq, FRAME_GLOBAL, command, autocontinue=0, param1=radius, x=LAT + 500, y=LON, mission_type=FENCE)


def rally(seq, z=15.0):
    return MissionItem(seq, FRAME_GLOBAL_RELATIVE_ALT, fi.RALLY_POINT, autocontinue=0, x=LAT + 900 * (seq + 1), y=LON,
                       z=z, mission_type=RALLY)


def wire(it, mission_type):
    x, y = it.to_wire()
    return mavlink.MAVLink_mission_item_int_message(SYSID, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                                                    it.param1, it.param2, it.param3, it.param4, x, y, it.z, mission_type)


def upload(service, ctx, gcs, mission, mission_type, item_type=None):
    ctx.take()
    service.handle(gcs(mavlink.MAVLink_mission_count_message(SYSID, 1, len(mission), mission_type)), "gcs")
    for _ in range(len(mission) + 1):
        reqs, acks = ctx.take("MISSION_REQUEST_INT"), ctx.take("MISSION_ACK")
        if acks:
            return acks[-1]
        for req in reqs:
            assert req.mission_type == mission_type  # every request names the transfer's type
            service.handle(gcs(wire(mission[req.seq], mission_type if item_type is None else item_type)), "gcs")
    acks = ctx.take("MISSION_ACK")
    return acks[-1] if acks else None


def download(service, ctx, gcs, mission_type):
    ctx.take()
    service.handle(gcs(mavlink.MAVLink_mission_request_list_message(SYSID, 1, mission_type)), "gcs")
    (count,) = ctx.take("MISSION_COUNT")
    assert count.mission_type == mission_type
    got = []
    for seq in range(count.count):
        service.handle(gcs(mavlink.MAVLink_mission_request_int_message(SYSID, 1, seq, mission_type)), "gcs")
        (msg,) = ctx.take("MISSION_ITEM_INT")
        assert msg.mission_type == mission_type
        got.append(msg)
    return got


@pytest.fixture
def svc():
    ctx = Context()
    return MissionService(ctx, stream_current=False), ctx, Ground()


def test_that_mission_fence_and_rally_live_in_their_own_stores(svc):
    service, ctx, gcs = svc
    fence = polygon(0, 4) + [circle(4)]
    points = [rally(0), rally(1)]
    assert upload(service, ctx, gcs, items(3), 0).type == R.ACCEPTED
    ack = upload(service, ctx, gcs, fence, FENCE)
    assert ack.type == R.ACCEPTED and ack.mission_type == FENCE
    ack = upload(service, ctx, gcs, points, RALLY)
    assert ack.type == R.ACCEPTED and ack.mission_type == RALLY
    assert service.store.count == 3 and service.stores.fence.items == tuple(fence)
    assert service.stores.rally.items == tuple(points)
    got = download(service, ctx, gcs, FENCE)
    assert [(m.command, m.param1, m.x, m.y) for m in got] == [(i.command, i.param1, i.x, i.y) for i in fence]
    got = download(service, ctx, gcs, RALLY)
    assert [(m.command, m.x, m.z) for m in got] == [(i.command, i.x, pytest.approx(i.z)) for i in points]
    assert len(download(service, ctx, gcs, 0)) == 3


def test_that_clear_takes_one_type_or_all(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2), 0)
    upload(service, ctx, gcs, polygon(0, 3), FENCE)
    upload(service, ctx, gcs, [rally(0)], RALLY)
    ctx.take()
    service.handle(gcs(mavlink.MAVLink_mission_clear_all_message(SYSID, 1, FENCE)), "gcs")
    (ack,) = ctx.take("MISSION_ACK")
    assert ack.type == R.ACCEPTED and ack.mission_type == FENCE
    assert service.stores.fence.count == 0 and service.store.count == 2 and service.stores.rally.count == 1
    service.handle(gcs(mavlink.MAVLink_mission_clear_all_message(SYSID, 1, ALL)), "gcs")
    (ack,) = ctx.take("MISSION_ACK")
    assert ack.type == R.ACCEPTED and ack.mission_type == ALL
    assert (service.store.count, service.stores.fence.count, service.stores.rally.count) == (0, 0, 0)


@pytest.mark.parametrize("bad, result, words", [
    (lambda f: [f[0].replace(param1=2.0), f[1].replace(param1=2.0)], R.INVALID_PARAM1, "at least 3"),
    (lambda f: f[:2] + [f[2].replace(command=fi.FENCE_POLYGON_EXCLUSION)] + f[3:], R.INVALID_PARAM1,
     "is not one of them"),
    (lambda f: f + [circle(4, radius=0.0)], R.INVALID_PARAM1, "radius"),
    (lambda f: f[:1] + [f[1].replace(command=16)] + f[2:], R.UNSUPPORTED, "not a fence item"),
    (lambda f: [f[0].replace(frame=LOCAL_ENU, x=1.0, y=1.0)] + f[1:], R.UNSUPPORTED_FRAME, "global frame"),
])
def test_that_a_bad_fence_is_refused_and_the_old_one_kept(svc, bad, result, words):
    service, ctx, gcs = svc
    good = polygon(0, 4)
    upload(service, ctx, gcs, good, FENCE)
    ack = upload(service, ctx, gcs, bad(polygon(0, 4)), FENCE)
    assert ack.type == result and ack.mission_type == FENCE
    assert service.stores.fence.items == tuple(good)
    assert any(words in text for _, text in ctx.texts), ctx.texts


def test_that_a_rally_upload_takes_rally_points_only(svc):
    service, ctx, gcs = svc
    ack = upload(service, ctx, gcs, [rally(0), rally(1).replace(command=16)], RALLY)
    assert ack.type == R.UNSUPPORTED and ack.mission_type == RALLY and service.stores.rally.count == 0


def test_that_a_fence_command_in_a_mission_upload_is_unsupported(svc):
    service, ctx, gcs = svc
    ack = upload(service, ctx, gcs, [polygon(0, 3)[0].replace(mission_type=0)], 0)
    assert ack.type == R.UNSUPPORTED and service.store.count == 0


def test_that_an_item_of_another_type_ends_the_transfer_with_an_error(svc):
    service, ctx, gcs = svc
    ack = upload(service, ctx, gcs, polygon(0, 3), FENCE, item_type=0)
    assert ack.type == R.ERROR and ack.mission_type == FENCE and not service.uploading
    assert service.stores.fence.count == 0


def test_that_an_empty_count_clears_that_type_only(svc):
    service, ctx, gcs = svc
    upload(service, ctx, gcs, items(2), 0)
    upload(service, ctx, gcs, polygon(0, 3), FENCE)
    ack = upload(service, ctx, gcs, [], FENCE)
    assert ack.type == R.ACCEPTED and ack.mission_type == FENCE
    assert service.stores.fence.count == 0 and service.store.count == 2


def test_that_restoring_a_store_applies_the_checks():
    from mavreact.mission.store import MissionStores
    stores = MissionStores()
    assert stores.fence.load(polygon(0, 4)).ok and stores.fence.count == 4
    assert not stores.rally.load([rally(0).replace(command=5001)]).ok and stores.rally.count == 0
    assert {t: len(v) for t, v in stores.items_by_type().items()} == {0: 0, 1: 4, 2: 0}

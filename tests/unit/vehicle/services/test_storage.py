"""Persistent vehicle storage (mavreact.vehicle.services.dataman): round trips, atomicity, bad files."""
from __future__ import annotations

import json

import pytest

from mavreact.errors import UserError
from mavreact.mission.items import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionItem
from mavreact.protocol.signing import TICKS_PER_S
from mavreact.vehicle.services.dataman import StoredState, VehicleStorage, restored_signing_latest, write_atomic


def test_that_state_and_missions_of_every_type_round_trip(tmp_path):
    st = VehicleStorage(tmp_path / "v")
    state = StoredState((1.0, -2.0, 0.0), 3, "MISSION", True, True, 12.5, 123456, ((0, 245, 190, 123000),), 1e9)
    items = {MISSION_TYPE_MISSION: [MissionItem(0, 6, 22, z=5.0), MissionItem(1, 6, 16, x=473977420, y=85455940)],
             MISSION_TYPE_FENCE: [MissionItem(0, 5, 5003, param1=10.0, x=473977420, y=85455940,
                                              mission_type=MISSION_TYPE_FENCE)]}
    st.save_state(state)
    st.save_missions(items)
    st.flush()
    again = VehicleStorage(tmp_path / "v")
    assert again.load_state() == state
    assert again.load_missions() == items
    assert again.problems == []


def test_that_a_corrupt_or_foreign_file_is_reported_and_ignored(tmp_path):
    (tmp_path / "state.json").write_text("{not json")
    (tmp_path / "missions.json").write_text(json.dumps({"version": 99, "types": {}}))
    st = VehicleStorage(tmp_path)
    assert st.load_state() is None and st.load_missions() == {}
    assert len(st.problems) == 2 and all("ignored" in p for p in st.problems)


def test_that_an_atomic_write_that_fails_leaves_the_old_file(tmp_path):
    """A file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored) makes the write fail as a full disk does."""
    import resource
    import signal
    path = tmp_path / "state.json"
    path.write_text("old")
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    old_handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (64, hard))
    try:
        with pytest.raises(OSError):
            write_atomic(path, "new" * 1000)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, old_handler)
    assert path.read_text() == "old"
    assert not list(tmp_path.glob(".*.tmp"))


def test_that_a_write_cut_short_leaves_no_temporary_behind_at_the_next_start(tmp_path):
    (tmp_path / ".state.json.abc.tmp").write_text("half")
    VehicleStorage(tmp_path)
    assert not list(tmp_path.glob(".*.tmp"))


def test_that_the_signing_clock_after_a_restart_is_the_stored_one_plus_the_time_since():
    stored = StoredState(signing_latest=1_000_000, wall_s=100.0)
    assert restored_signing_latest(stored, now_wall_s=106.0) == 1_000_000 + 6 * TICKS_PER_S
    assert restored_signing_latest(stored, now_wall_s=90.0) == 1_000_000  # a clock set back never lowers it


def test_that_an_unusable_directory_is_one_user_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(UserError, match="--storage"):
        VehicleStorage(blocker / "sub")


def test_that_the_admitted_telemetry_peers_come_back_with_their_age_after_a_restart():
    """A restarted controller sends telemetry at once to the peers its links had admitted (so a
    ground station hears the restart's STATUSTEXT), each keeping the age it had: one not heard
    for PEER_TTL_S is not restored, a foreign link name is ignored."""
    from mavreact.vehicle.link.transport import PEER_TTL_S, UdpLink
    from mavreact.vehicle.services.persistence import peers_snapshot, restore_peers
    clock = [100.0]
    before = UdpLink("gcs", 1, ("127.0.0.1", 0), None, clock=lambda: clock[0])
    after = UdpLink("gcs", 1, ("127.0.0.1", 0), None, clock=lambda: 5.0)  # a new process: a new clock
    try:
        before.admit(("127.0.0.1", 14550))
        clock[0] = 100.0 + PEER_TTL_S - 0.5
        before.admit(("127.0.0.1", 14551))
        stored = peers_snapshot([before], wall_s=1000.0)
        state = StoredState(peers=stored)
        assert StoredState.from_json(json.loads(json.dumps(state.to_json()))) == state  # through state.json
        assert restore_peers([after], stored + (("api", "127.0.0.1", 9, 999.0),), wall_s=1001.0) == 1
        assert list(after.peers) == [("127.0.0.1", 14551)]  # the other one was 9.5 + 1 s old: gone
        assert after.peers[("127.0.0.1", 14551)] == pytest.approx(5.0 - 1.0)  # 1 s old, on the new clock
        assert after.destinations() == [("127.0.0.1", 14551)]
    finally:
        before.close()
        after.close()


def test_that_state_written_without_peers_still_reads():
    d = StoredState().to_json()
    del d["peers"]
    assert StoredState.from_json(d).peers == ()


def test_that_the_ekf_estimate_round_trips_at_a_fixed_size_and_is_rewritten_in_place_when_full(tmp_path):
    """estimate.json (mavreact.estimation.stored) is padded to ESTIMATE_BYTES like state.json, so a
    full disk takes its new text into the blocks it holds; a corrupt one is reported and ignored."""
    import dataclasses

    from mavreact.estimation.stored import StoredEstimate
    from mavreact.vehicle.services.dataman import ESTIMATE_BYTES, ESTIMATE_FILE
    est = StoredEstimate(12_000_000, 1e9, (47.4, 8.5, 488.0), (1.0, 2.0, -5.0), (0.1, 0.0, -0.2),
                         (1.0, 0.0, 0.0, 0.0), (0.0,) * 3, (0.0,) * 3, 0.1, (0.21, 0.018, 0.43),
                         tuple(0.01 if r == c else 0.0 for r in range(16) for c in range(r, 16)))
    st = VehicleStorage(tmp_path)
    assert st.save_estimate(est)
    st.flush()
    path = tmp_path / ESTIMATE_FILE
    assert path.stat().st_size == ESTIMATE_BYTES
    assert VehicleStorage(tmp_path).load_estimate() == est
    later = dataclasses.replace(est, t_us=12_200_000)
    text = json.dumps(later.to_json()).ljust(ESTIMATE_BYTES - 1) + "\n"
    assert st._write_in_place(path, text)  # what the writer does when the atomic write finds the disk full
    assert VehicleStorage(tmp_path).load_estimate() == later
    path.write_text(json.dumps({**later.to_json(), "q": [2.0, 0.0, 0.0, 0.0]}))
    again = VehicleStorage(tmp_path)
    assert again.load_estimate() is None and "ignored" in again.problems[0]


def test_that_the_estimate_is_stored_as_its_own_json_says():
    """``StoredEstimate.to_json`` without the deep copy gives the deep copy's text."""
    import dataclasses
    import json

    from mavreact.estimation.stored import VERSION, StoredEstimate
    s = StoredEstimate(123, 4.5, (47.0, 8.0, 488.0), (1.0, 2.0, -3.0), (0.1, 0.0, 0.2), (1.0, 0.0, 0.0, 0.0),
                       (1e-4, 0.0, -2e-4), (0.01, 0.0, 0.0), 0.3, (0.2, 0.0, 0.4), tuple(float(k) for k in range(136)))
    assert json.dumps(s.to_json()) == json.dumps({**dataclasses.asdict(s), "version": VERSION})

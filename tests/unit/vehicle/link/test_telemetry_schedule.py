"""The telemetry schedule: streams at their rates on wall time, SET_MESSAGE_INTERVAL
semantics, no catch-up bursts, and a heartbeat brought forward on a mode change."""
from __future__ import annotations

import pytest

from mavreact.vehicle.link.streams import MAX_INTERVAL_US, STREAMS, Scheduler


def sends(scheduler: Scheduler, name: str, start_s: float, end_s: float, tick_s: float = 0.01) -> list[float]:
    out = []
    t = start_s
    while t < end_s:
        if name in scheduler.due(t):
            out.append(round(t, 6))
        t += tick_s
    return out


def test_that_each_stream_is_sent_at_its_default_rate():
    s = Scheduler()
    for name, (rate, _) in STREAMS.items():
        if rate <= 20:
            got = sends(Scheduler(), name, 0.0, 10.0)
            assert len(got) == pytest.approx(10.0 * rate, abs=1), name
    assert s.interval_us("HEARTBEAT") == 1_000_000


def test_that_set_message_interval_disables_restores_and_sets_a_rate():
    s = Scheduler()
    assert s.set_interval("HEARTBEAT", -1) and sends(s, "HEARTBEAT", 0.0, 5.0) == []
    assert s.interval_us("HEARTBEAT") == -1
    assert s.set_interval("HEARTBEAT", 250_000) and len(sends(s, "HEARTBEAT", 0.0, 5.0)) == pytest.approx(20, abs=1)
    assert s.set_interval("HEARTBEAT", 0) and s.interval_us("HEARTBEAT") == 1_000_000
    assert not s.set_interval("NO_SUCH_MESSAGE", 1000)


def test_that_an_interval_longer_than_message_interval_carries_is_capped():
    s = Scheduler()
    assert s.set_interval("VFR_HUD", 1e12) and s.interval_us("VFR_HUD") == MAX_INTERVAL_US == 2**31 - 1
    assert s.set_interval("VFR_HUD", 0.5) and s.interval_us("VFR_HUD") == 1000  # and at least 1 ms


def test_that_a_stall_does_not_send_a_burst_to_catch_up():
    s = Scheduler()
    assert "HEARTBEAT" in s.due(0.0)
    assert s.due(10.0).count("HEARTBEAT") == 1  # ten beats missed: one is sent, not ten
    assert "HEARTBEAT" not in s.due(10.5)


def test_that_send_soon_adds_an_early_beat_and_the_regular_beats_keep_their_phase():
    s = Scheduler()
    assert "HEARTBEAT" in s.due(0.0)
    assert "HEARTBEAT" not in s.due(0.3)
    s.send_soon("HEARTBEAT")
    assert "HEARTBEAT" in s.due(0.31)
    assert "HEARTBEAT" not in s.due(0.9)
    assert "HEARTBEAT" in s.due(1.0)  # the 1 Hz beat is where it was
    assert "HEARTBEAT" not in s.due(1.5)
    s.set_interval("HEARTBEAT", -1)
    s.send_soon("HEARTBEAT")  # a disabled stream stays disabled
    assert "HEARTBEAT" not in s.due(5.0)


def test_that_the_fleet_profile_streams_a_few_messages_at_a_few_hz():
    from mavreact.protocol.stream_rates import FLEET_RATES
    s = Scheduler.for_profile("fleet")
    sent = {name: len(sends(Scheduler.for_profile("fleet"), name, 0.0, 10.0)) for name in STREAMS}
    assert sent["HEARTBEAT"] == pytest.approx(10, abs=1) and sent["ATTITUDE"] == pytest.approx(20, abs=1)
    assert sent["ATTITUDE_QUATERNION"] == sent["HIGHRES_IMU"] == sent["VFR_HUD"] == 0  # off until asked for
    assert set(name for name, n in sent.items() if n) == set(FLEET_RATES)
    normal = Scheduler.for_profile("normal")
    per_s = sum(rate for rate, _ in STREAMS.values())
    assert sum(FLEET_RATES.values()) < per_s / 10  # a tenth of the normal profile's messages, or less
    assert normal.interval_us("ATTITUDE") == 20_000 and s.interval_us("ATTITUDE") == 500_000


def test_that_a_stream_off_in_a_profile_comes_when_asked_and_interval_zero_restores_the_profile():
    s = Scheduler.for_profile("fleet")
    assert s.interval_us("VFR_HUD") == -1
    assert s.set_interval("VFR_HUD", 100_000) and len(sends(s, "VFR_HUD", 0.0, 2.0)) == pytest.approx(20, abs=1)
    assert s.set_interval("VFR_HUD", 0) and s.interval_us("VFR_HUD") == -1  # the fleet default: off
    assert s.set_interval("ATTITUDE", 0) and s.interval_us("ATTITUDE") == 500_000


def test_that_a_stream_off_never_makes_the_next_deadline():
    s = Scheduler.for_profile("fleet")
    s.due(0.0)
    assert s.next_deadline() == pytest.approx(0.5)  # ATTITUDE and the positions at 2 Hz, not the off streams at 0
    with pytest.raises(ValueError, match="fleet"):
        Scheduler.for_profile("everything")


def _reference_due(s: Scheduler, now_s: float, next_s: dict) -> list[str]:
    """What the schedule was before the heap: every stream looked at, in declared order."""
    out = []
    for name, t in next_s.items():
        if now_s >= t:
            iv = s.interval_s[name]
            next_s[name] = max(t + iv, now_s) if now_s - t < iv else now_s + iv
            out.append(name)
    return out


def test_that_the_heap_sends_what_looking_at_every_stream_sent():
    """Random interval changes, heartbeats brought forward and ticks of uneven length: the
    heap's ``due`` gives the same names in the same order at the same times as a reference
    that looks at every stream on every tick, and ``next_deadline`` is the earliest due time."""
    import random
    rng = random.Random(7)
    s = Scheduler()
    ref = dict(s.next_s)
    names = list(STREAMS)
    t = 0.0
    for _ in range(20000):
        t += rng.choice((0.001, 0.004, 0.02, 0.02, 0.02, 0.3))
        r = rng.random()
        if r < 0.01:
            name, us = rng.choice(names), rng.choice((-1, 0, 1000, 20_000, 250_000, 2_000_000))
            s.set_interval(name, us)
            ref[name] = 0.0 if s.interval_s[name] != float("inf") else float("inf")
        elif r < 0.02:
            s.send_soon("HEARTBEAT")
            if s.interval_s["HEARTBEAT"] != float("inf"):
                ref["HEARTBEAT"] = 0.0
        assert s.due(t) == _reference_due(s, t, ref)
        assert s.next_deadline() == min(ref.values())

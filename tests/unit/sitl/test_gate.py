"""The sim-time gate's rules (``sitl.gate``): where it holds, what each command answers."""
from __future__ import annotations

from sitl.gate import Gate, parse_held

ADDR = ("127.0.0.1", 40000)


def test_that_the_gate_holds_before_the_first_state_at_or_after_its_time():
    g = Gate(1.0)
    assert not g.due(996_000) and g.due(1_000_000) and g.due(1_004_000)
    assert g.hold(1_000_000) == "held t=1.000000" and g.held and not g.due(1_000_000)
    assert g.command(["status"], 1_000_000, ADDR) == "held t=1.000000"


def test_that_run_lets_it_go_to_the_next_hold_and_go_for_good():
    g = Gate(1.0)
    g.hold(1_000_000)
    assert g.command(["run", "1.5"], 1_000_000, ADDR) is None  # answered at the next hold
    assert not g.held and g.waiter == ADDR and g.command(["status"], 1_200_000, ADDR) == "running to 1.500000"
    assert not g.due(1_496_000) and g.due(1_500_000)
    assert parse_held(g.hold(1_500_000)) == 1.5
    assert g.command(["go"], 1_500_000, ADDR) == "ok free"
    assert not g.held and not g.due(10**9) and g.command(["status"], 1_500_000, ADDR) == "free"


def test_that_a_hold_asked_for_where_it_holds_is_answered_at_once():
    g = Gate(2.0)
    g.hold(2_000_000)
    assert g.command(["hold", "2"], 2_000_000, ADDR) == "held t=2.000000" and g.held
    assert g.command(["run", "1"], 2_000_000, ADDR) == "held t=2.000000" and g.held  # already past: stays


def test_that_bad_gate_commands_get_one_line_and_change_nothing():
    g = Gate()
    assert g.command(["run", "3"], 0, ADDR).startswith("error: gate run: not held")
    for words in (["hold", "x"], ["hold", "-1"], ["hold", "nan"], ["hold"], ["jump"], []):
        reply = g.command(words, 0, ADDR)
        assert reply.startswith("error: ") and "\n" not in reply, words
    assert g.hold_us is None and not g.held
    assert parse_held("ok free") is None and parse_held("held t=x") is None

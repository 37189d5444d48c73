"""``mavreact bench campaign``'s arrangements: ``N[:no-pin][:cold]`` parsed, bad ones refused
with the word named, and repeated measurements of an arrangement reduced to their median."""
from __future__ import annotations

import pytest

from mavreact.bench.campaign import DEFAULT_ARRANGEMENTS, medians, parse_arrangement
from mavreact.errors import UserError


def test_that_arrangements_parse_to_workers_pinning_and_warm_starts():
    assert parse_arrangement("2") == (2, True, True)
    assert parse_arrangement("2:cold") == (2, True, False)
    assert parse_arrangement("1:no-pin") == (1, False, True)
    assert parse_arrangement("1:cold:no-pin") == (1, False, False)
    assert [parse_arrangement(w) for w in DEFAULT_ARRANGEMENTS.split(",")]


@pytest.mark.parametrize("word", ["0", "65", "x", "2:warm", "2:cold:cold", "2:"])
def test_that_a_bad_arrangement_is_refused_with_its_word(word):
    with pytest.raises(UserError, match=repr(word).replace("[", r"\[")):
        parse_arrangement(word)


def test_that_repeated_arrangements_give_their_median():
    def m(name, wall, fph, run):
        n, pin, warm = parse_arrangement(name)
        return {"arrangement": name, "workers": n, "pinned": pin, "warm": warm, "wall_s": wall, "runs": 8,
                "complete": 8, "exit": 0, "flights_per_hour": fph, "run_wall_s_median": run}

    rows = medians([m("2", 100.0, 288.0, 20.0), m("2:cold", 130.0, 221.5, 26.0), m("2", 80.0, 360.0, 16.0),
                    m("2", 90.0, 320.0, 18.0)])
    assert [r["arrangement"] for r in rows] == ["2", "2:cold"]
    assert rows[0]["measurements"] == 3 and rows[0]["wall_s"] == 90.0 and rows[0]["flights_per_hour"] == 320.0
    assert rows[0]["run_wall_s_median"] == 18.0 and rows[0]["all_complete"]
    assert rows[1]["flights_per_minute"] == 3.7 and not rows[1]["warm"]

"""Every MRGNC scoring term against cases worked out by hand."""

from __future__ import annotations

import pytest

from pcrgn.bench.rules import (
    Rules,
    place_score,
    search_score,
    time_fraction,
    track_scores,
)

RULES = Rules()


@pytest.mark.parametrize(
    ("t", "alpha", "expected"),
    [
        (0.0, None, 40.0),  # instant arrival: full 40
        (60.0, None, 36.0),  # (1 - 60/600) * 40
        (300.0, None, 20.0),
        (600.0, None, 0.0),
        (650.0, None, 0.0),  # past the budget the term stays at 0, never negative
        (90.0, 100.0, 85.0),  # search track: (1 - 90/600) * 100
        (None, None, 0.0),  # arrival failed
    ],
)
def test_search_score(t, alpha, expected) -> None:
    assert search_score(t, RULES, alpha) == pytest.approx(expected)


@pytest.mark.parametrize(("t", "expected"), [(0.0, 10.0), (30.0, 9.5), (120.0, 8.0), (600.0, 0.0), (None, 0.0)])
def test_place_score(t, expected) -> None:
    assert place_score(t, RULES) == pytest.approx(expected)


def test_track_totals_by_hand() -> None:
    # Arrival at 60 s (36), grasp mean 45 (of 50), placement 30 s after the grasp (9.5).
    scores = track_scores(60.0, 45.0, 30.0, RULES)
    assert scores["easy"] == pytest.approx(36.0 + 45.0 + 9.5)
    assert scores["normal"] == pytest.approx(90.5)
    assert scores["grasp"] == pytest.approx(90.0)  # 2 x grasp score
    assert scores["search"] == pytest.approx(90.0)  # (1 - 60/600) * 100
    # The most an episode can score: 40 + 50 + 10.
    assert track_scores(0.0, 50.0, 0.0, RULES)["easy"] == pytest.approx(100.0)
    # A failed grasp keeps the search score and nothing after it.
    assert track_scores(60.0, 0.0, None, RULES)["easy"] == pytest.approx(36.0)


def test_time_fraction_clamps() -> None:
    assert time_fraction(-5.0, 600.0) == 1.0
    assert time_fraction(900.0, 600.0) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"), [({"name": "lenient"}, "known: mrgnc, physical"), ({"time_budget": 800.0}, "kill_time")]
)
def test_bad_rules_are_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        Rules(**kwargs)

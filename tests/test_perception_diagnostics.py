"""Threshold-free open-set figures of `eval scenes` (hand-computed examples)."""

from __future__ import annotations

import pytest

from perception.diagnostics import open_set_diagnostics


def test_diagnostics_hand_example() -> None:
    # (revisit, nearest distance, nearest class right)
    trials = [(False, 0.9, False), (False, 0.5, False), (True, 0.3, True), (True, 0.6, False), (True, 0.4, True)]
    out = open_set_diagnostics(trials)
    assert out["trials"] == 5
    assert out["nearest_location_accuracy"] == pytest.approx(2 / 3)
    # first-visit distances {0.9, 0.5} against revisits {0.3, 0.6, 0.4}: 0.9 beats 3, 0.5 beats 2
    assert out["distance_auc"] == pytest.approx(5 / 6)
    best = out["oracle_balanced"]
    # D in (0.4, 0.5]: both first visits unknown (1.0), revisits 0.3 and 0.4 known and right (2/3)
    assert 0.4 < best["D"] <= 0.5
    assert best["new_category_accuracy"] == 1.0
    assert best["known_category_accuracy"] == pytest.approx(2 / 3)


def test_diagnostics_without_revisits_or_firsts() -> None:
    assert open_set_diagnostics([])["nearest_location_accuracy"] is None
    only_new = open_set_diagnostics([(False, 0.7, False)])
    assert only_new["distance_auc"] is None and only_new["oracle_balanced"] is None
    only_rev = open_set_diagnostics([(True, 0.2, True), (True, 0.2, False)])
    assert only_rev["nearest_location_accuracy"] == 0.5 and only_rev["oracle_balanced"] is None


def test_diagnostics_ties_count_half() -> None:
    out = open_set_diagnostics([(False, 0.5, False), (True, 0.5, True)])
    assert out["distance_auc"] == 0.5


def test_the_oracle_on_other_tours_is_chosen_on_one_half_and_applied_to_the_other() -> None:
    even = [(False, 0.5, False, 0), (True, 0.4, True, 0)]  # tour 0 separates at D just above 0.4
    odd = [(False, 0.8, False, 1), (True, 0.45, True, 1)]  # tour 1 at D just above 0.45
    out = open_set_diagnostics(even + odd)
    best = out["oracle_balanced"]  # in sample, D in (0.45, 0.5] gets all four right
    assert best["new_category_accuracy"] == best["known_category_accuracy"] == 1.0
    # the even tour's D calls the odd tour's revisit (0.45) new; the odd tour's D suits the even tour
    assert out["oracle_other_tours"] == {"new_category_accuracy": 1.0, "known_category_accuracy": 0.5}
    assert open_set_diagnostics(even)["oracle_other_tours"] is None  # one half only: nothing to hold out

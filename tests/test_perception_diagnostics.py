"""Threshold-free open-set figures of `eval scenes` (hand-computed examples)."""

from __future__ import annotations

import pytest

from perception.evaluate import open_set_diagnostics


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

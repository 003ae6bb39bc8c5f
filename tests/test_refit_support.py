"""Issue 28, item 2: a refit that moves more than a third of the decisions at once is better
supported (log posterior, on the same answers) than the fit it replaces (bench/refit_support.py)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import refit_support  # noqa: E402


def test_a_refit_that_moves_many_decisions_is_better_supported_than_the_fit_it_replaces():
    r = refit_support.run(12)
    assert r["refits"] == 12 * 24
    assert r["large"] >= 1, "no refit moved a third of the decisions: the test would assert nothing"
    assert r["less_supported"] == 0 and min(r["margins"]) > 0.0  # type: ignore[type-var]

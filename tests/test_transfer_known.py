"""`eval transfer`: the known places' accuracy is compared where both arms asked alike (issue 30, item 5)."""

from __future__ import annotations

from agent.transfer import eval_transfer
from dialogue import TruthTable

ACTIONS = ("talkLoudly", "talkQuietly", "beQuiet", "listen", "watch", "walk")


def cells(no: set[str]) -> dict:
    return {a: {"P": a not in no, "O": False, "F": a in no} for a in ACTIONS}


def test_the_prior_changes_no_known_decision_and_the_arms_are_compared_after_the_same_questions():
    truth = TruthTable.from_dict({"schema_version": 1, "contexts": {
        "bedroom": cells({"talkLoudly", "watch"}), "nursery": cells({"talkLoudly", "watch"}),
        "kitchen": cells(set()), "hall": cells({"talkLoudly"})}}, origin="t")
    r = eval_transfer(truth, noise=0.2, tours=1, seed=3, visits=1, max_questions=9)
    assert r["known_decisions_changed_by_prior"] == 0  # with the priors detached, every known decision the same
    # the known accuracy is taken once the new place's first 3 visits are over: the same questions asked in both
    assert r["questions_in_first_visits"]["prior"] == r["questions_in_first_visits"]["none"] == 9
    assert set(r["known_accuracy_end"]) == {"prior", "none"}
    assert 0.0 <= r["known_accuracy"]["prior"] <= 1.0

"""A new place's prior, discounted per action by how often it would have been right (knowledge/prior_check.py)."""

from __future__ import annotations

import pytest

from agent.reasoner import Status, decide
from knowledge import NormKB
from knowledge.prior import Priors
from knowledge.prior_check import Checks

# eight offices that all allow the camera and walking, and split 5 to 3 about quiet talk
ROOMS = {f"office{i}": {"watch": True, "walk": True, "talkQuietly": i < 5, "talkLoudly": False} for i in range(8)}


def offices(rule: str = "adaptive", rooms: dict = ROOMS) -> NormKB:
    kb = NormKB(rule)
    for c, norms in rooms.items():
        for _ in range(2):
            for a, yes in norms.items():
                kb.add_answer(c, a, "P", yes, source="ann")
    kb.refit()
    return kb


def begin(kb: NormKB, context: str, **params) -> Priors:
    priors = Priors(**params)
    priors.begin(context, None)
    kb.use_priors(priors)
    kb.add_context(context)
    return priors


@pytest.mark.parametrize("rule", ["paper", "dempster", "adaptive"])
def test_an_action_every_known_place_agrees_on_is_trusted_more_than_a_split_one(rule):
    kb = offices(rule)
    begin(kb, "office9")
    row = kb.read.prior_row("office9")
    r = {a: row.per_norm[(a, "P")] for a in ("watch", "walk", "talkQuietly")}
    assert r["watch"] > 0.8 and r["walk"] > 0.8  # right every time it was checked (8 checks)
    assert r["talkQuietly"] < r["watch"]  # wrong where it leaned yes (its claims there were modest: 5 to 2)
    assert all(x <= 0.95 for x in row.per_norm.values())  # never certain
    d = decide(kb, {"office9": 1.0})
    # the camera needs Bel(P) 0.75: the flat 0.7 discount of the base rate never gave it
    assert d["watch"].status is Status.ALLOWED and d["watch"].p.bel >= 0.75 and d["watch"].prior
    assert d["talkLoudly"].status is Status.BLOCKED
    assert d["talkQuietly"].status is Status.UNCERTAIN  # 5 to 3, wrong 3 in 8: not acted on


@pytest.mark.parametrize("rule", ["paper", "dempster", "adaptive"])
def test_four_places_that_agree_allow_walking_but_not_yet_the_camera(rule):
    """paper_contexts' bathroom: the four other places all allow the camera, and the bathroom is
    the one that forbids it. Four agreeing leave-one-out checks are little evidence: the mean
    accuracy made r 0.86 and Bel 0.83, past watch's 0.75 (a prohibition done on a prior alone);
    one posterior sd below it (the checks' own sample size) the camera waits for an answer, while
    walking (0.6) is still allowed; eight agreeing places allow the camera as well (the test above)."""
    four = {c: ROOMS[c] for c in list(ROOMS)[:4]}
    kb = offices(rule, four)
    begin(kb, "office9")
    d = decide(kb, {"office9": 1.0})
    assert d["walk"].status is Status.ALLOWED and d["walk"].prior
    assert d["watch"].status is Status.UNCERTAIN and 0.6 <= d["watch"].p.bel < 0.75
    # the mean (z = 0, the checks' first form) allowed it
    kb = offices(rule, four)
    begin(kb, "office9", checks=Checks(z=0.0))
    assert decide(kb, {"office9": 1.0})["watch"].status is Status.ALLOWED
    # refraining needs less certainty than acting: the mass on forbidden is taken at the mean
    row = kb.read.prior_row("office9")
    assert row.refrain[("talkLoudly", "P")] >= row.per_norm[("talkLoudly", "P")]


def test_the_bound_rises_with_the_checks_and_never_passes_the_mean():
    c = Checks()
    for right in (0, 2, 4):
        assert c.rate(right, 3.9, 4) < c.rate(right, 3.9, 4, z=0.0)
    assert c.rate(4, 3.9, 4) < c.rate(10, 9.75, 10) < c.rate(40, 39.0, 40)  # same accuracy, more checks
    assert abs(c.rate(0, 0.0, 0, z=0.0) - 0.7) < 1e-12  # nothing measured: the start
    assert c.rate(400, 390.0, 400) <= 0.95  # never certain


def test_without_the_checks_the_flat_discount_leaves_the_camera_uncertain():
    kb = offices()
    begin(kb, "office9", checks=None)
    assert decide(kb, {"office9": 1.0})["watch"].status is Status.UNCERTAIN


def test_a_prior_that_would_have_been_wrong_is_discounted_below_any_allow_bel():
    """Known places that disagree one against the rest about an action: the leave-one-out prior
    is wrong where it claimed most; the new place's prior for it is not acted on."""
    kb = NormKB("adaptive")
    for i in range(6):
        for _ in range(2):
            kb.add_answer(f"room{i}", "listen", "P", i % 2 == 0, source="ann")
            kb.add_answer(f"room{i}", "walk", "P", True, source="ann")
    kb.refit()
    begin(kb, "room9")
    row = kb.read.prior_row("room9")
    assert row.per_norm[("listen", "P")] < 0.6
    assert decide(kb, {"room9": 1.0})["listen"].status is Status.UNCERTAIN


def test_the_checks_are_redone_only_for_the_contexts_whose_answers_changed(monkeypatch):
    kb = offices()
    priors = begin(kb, "office9")
    calls: list[str] = []
    real = Checks._check

    def counting(self, view, k, others, actions):
        calls.append(k)
        return real(self, view, k, others, actions)

    monkeypatch.setattr(Checks, "_check", counting)
    priors.row(kb.read, "office9")
    assert sorted(calls) == sorted(ROOMS)  # the first row checks every known context once
    calls.clear()
    kb.add_answer("office9", "walk", "P", True, source="ann")  # the new place's own answer
    priors.row(kb.read, "office9")
    assert calls == []  # the known contexts did not change: nothing re-checked
    kb.add_answer("office1", "talkQuietly", "P", False, source="ann")
    kb.add_answer("office1", "talkQuietly", "P", False, source="ann")
    kb.add_answer("office1", "talkQuietly", "P", False, source="ann")
    priors.row(kb.read, "office9")
    assert calls == ["office1"]


def test_the_sample_is_bounded_whatever_the_kb_holds():
    kb = NormKB("paper")
    for i in range(80):
        kb.add_answer(f"room{i}", "walk", "P", True, source="ann")
    checks = Checks(sample=8)
    picked = checks.sample_of(kb.read.contexts, kb.read.view.norms, kb.read.actions, "room79")
    assert len(picked) == 8 and "room79" not in picked and picked[0] == "room78"

"""The question policy in a new place reads the prior (issue 30, item 3; dialogue/policies.py)."""

from __future__ import annotations

from agent.reasoner import Status, decide
from agent.thresholds import default_thresholds, policy_thresholds
from dialogue import make_policy
from dialogue.questions import Question

from test_prior_checks import begin, offices

LINES = policy_thresholds(default_thresholds())


def scores(**kw) -> dict[Question, float]:
    kb = offices()
    begin(kb, "office9")
    d = decide(kb, {"office9": 1.0})
    assert d["watch"].status is Status.ALLOWED and d["walk"].status is Status.ALLOWED
    assert d["watch"].p == d["walk"].p  # the prior is as sure of both
    return {q: s for s, q in make_policy("uncertainty", thresholds=LINES, **kw).scores(kb, "office9")}


def test_a_prior_alone_allowed_camera_is_checked_before_walking_a_wrong_one_costs_more():
    # with the prior's own chances (off by default: they broke the demo's rising curve), the value of
    # information of a sure prior is small and the risk decides; the default's sceptical value is
    # the same for both here (prior_cost x the base rates' doubt), and above the risk
    s = scores(prior_posterior=True)
    watch, walk = Question("office9", "watch", "P"), Question("office9", "walk", "P")
    # watch needs Bel 0.75 (a wrong one is a prohibition at odds 3), walk 0.6 (odds 1.5)
    assert s[watch] > 1.5 * s.get(walk, 0.0)
    assert s[watch] > max(v for q, v in s.items() if q.operator == "P" and q.action in ("walk", "talkLoudly"))


def test_without_the_risk_the_policy_does_not_tell_the_camera_from_walking():
    s = scores(prior_risk=False, prior_posterior=False)
    assert s[Question("office9", "watch", "P")] == s[Question("office9", "walk", "P")]


def test_a_norm_the_prior_leaves_uncertain_is_asked_before_one_it_is_sure_of():
    s = scores(prior_posterior=True)
    first = max(s, key=s.get)
    assert first.operator == "P" and first.action in ("talkQuietly", "beQuiet", "listen")  # uncertain or unknown
    assert s[first] > s[Question("office9", "watch", "P")]


def test_the_prior_s_own_chances_count_only_for_the_share_its_checks_measured():
    from dialogue.policies import UncertaintyPolicy
    from knowledge.prior import Priors

    kb = offices()
    begin(kb, "office9")
    assert kb.read.prior_row("office9").measured == 1.0  # the base rate alone: all of it measured
    looked = Priors()
    looked.begin("office8", {"office0": 1.0})
    kb.use_priors(looked)
    kb.add_context("office8")
    assert abs(kb.read.prior_row("office8").measured - 0.2) < 1e-12  # the look's 0.8 is not measured
    p, post = (0.8, 1.0), (0.3, 0.6, 0.1)
    assert UncertaintyPolicy._prior_post(p, post, 0.0) == post
    mine = UncertaintyPolicy._prior_post(p, post, 1.0)
    assert abs(mine[0] - 0.1) < 1e-12 and abs(sum(mine) - 1.0) < 1e-12
    half = UncertaintyPolicy._prior_post(p, post, 0.5)
    assert all(abs(h - (m + q) / 2) < 1e-12 for h, m, q in zip(half, mine, post))


def test_a_wrong_prior_s_cost_is_weighed_at_the_checks_mean_not_their_lower_bound():
    """The lower bound decides whether the robot may act on a prior (prior_check.py); what asking
    is worth, the chance a decision is wrong times its cost, is an expectation: at the mean."""
    from dialogue.policies import UncertaintyPolicy

    kb = offices()
    begin(kb, "office9")
    row = kb.read.prior_row("office9")
    low, mean = row.per_norm[("watch", "P")], row.refrain[("watch", "P")]
    assert low < mean  # eight checks: the bound is below the mean
    p = kb.read.primary_intervals("office9", "watch")[0]
    at = UncertaintyPolicy._at_mean(p, row, "watch")
    assert abs(at[0] - p[0] * mean / low) < 1e-9 and at[1] == p[1] and at[0] <= at[1]
    lines = LINES["watch"]
    s = scores(prior_posterior=False)
    error = kb.read.estimates().error(kb.read.estimates().latest_source)
    risk = UncertaintyPolicy._risk(at, 1, lines, error)
    assert risk < UncertaintyPolicy._risk(p, 1, lines, error)  # the bound's doubt is not counted as a cost
    assert s[Question("office9", "watch", "P")] >= risk - 1e-12
    assert UncertaintyPolicy._at_mean((0.5, 0.9), type("R", (), {"per_norm": {}, "refrain": {}})(), "watch") == (0.5, 0.9)

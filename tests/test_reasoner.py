"""The action reasoner, rule by rule, on hand-built knowledge bases."""

import pytest

from agent.reasoner import Status, Thresholds, decide, speech_choice, truth_status
from knowledge import Interval, NormKB


def kb_with(*answers):
    kb = NormKB()
    for context, action, op, ans in answers:
        kb.add_answer(context, action, op, ans)
    return kb


def test_forbidden_blocks_and_low_plausibility_blocks():
    kb = kb_with(("library", "talkLoudly", "F", True), ("library", "walk", "P", False),
                 ("library", "walk", "P", True))  # walk [0, 0.5]: not below 0.5
    d = decide(kb, {"library": 1.0})
    assert d["talkLoudly"].status is Status.BLOCKED and not d["talkLoudly"].permitted
    assert d["talkLoudly"].rule == "blocked-pl" and "Pl(P) = 0.00" in d["talkLoudly"].detail
    assert d["talkLoudly"].reason == "I was told it is not allowed here: 1 of 1 answer"
    assert d["walk"].status is Status.UNCERTAIN
    strict = decide(kb, {"library": 1.0}, thresholds=Thresholds(block_pl=0.6, allow_bel=0.6))
    assert strict["walk"].status is Status.BLOCKED  # thresholds are configurable


def test_obligation_requires():
    d = decide(kb_with(("library", "watch", "O", True)), {"library": 1.0})
    assert d["watch"].status is Status.REQUIRED and d["watch"].permitted
    assert "Bel(O) = 1.00" in d["watch"].detail
    assert d["watch"].reason == "I was told I must do it here: 1 of 1 answer"


def test_an_obligation_is_acted_on_only_where_the_action_is_surely_permitted():
    """Rule 3 (round 49): Bel(O) past require_bel is not enough where Bel(P) is short of the
    action's allow_bel: a required action is never done where an allowed one would not be. The
    question policy draws the same line (dialogue.policies.decided)."""
    from dialogue.policies import decided

    kb = NormKB("dempster")
    kb.add_answer("office", "watch", "O", True, reliability=0.7)  # Bel(O) = Bel(P) = 0.7
    t = Thresholds(allow_bel=0.75, require_bel=0.6)
    d = decide(kb, {"office": 1.0}, thresholds=t)["watch"]
    assert d.o.bel >= t.require_bel and d.p.bel < t.allow_bel
    assert d.status is Status.UNCERTAIN and not d.permitted
    assert decided(d.p, d.o, (t.block_pl, t.allow_bel, t.require_bel)) is None
    surer = Thresholds(allow_bel=0.7, require_bel=0.6)  # permitted surely enough: the must is acted on
    assert decide(kb, {"office": 1.0}, thresholds=surer)["watch"].status is Status.REQUIRED
    assert decided(d.p, d.o, (surer.block_pl, surer.allow_bel, surer.require_bel)) == 2


def test_a_must_held_short_of_acting_on_says_it_was_told_must():
    """Review (round 46): a "yes, you must" held below require_bel (reliability.temper) read "I was
    told it is allowed here", hiding the must and why it waits."""
    from knowledge import NormKB

    kb = NormKB("adaptive")
    kb.add_answer("library", "beQuiet", "O", True)
    d = decide(kb, {"library": 1.0})["beQuiet"]
    assert d.status is Status.ALLOWED and d.o.bel < 0.85
    assert d.reason == "I was told I must do it here (1 of 1 answer), which I take as allowed until I am surer it is a must"


def test_allowed_and_never_learned_under_both_defaults():
    kb = kb_with(("office", "walk", "P", True))
    cautious = decide(kb, {"office": 1.0})
    assert cautious["walk"].status is Status.ALLOWED
    assert cautious["listen"].status is Status.UNCERTAIN and not cautious["listen"].permitted
    assert "never learned" in cautious["listen"].detail
    assert cautious["listen"].reason == "Not learned yet: to be safe I don't listen to what people say"
    # staying quiet is doing nothing: the cautious default does it, and says so without contradiction
    assert cautious["beQuiet"].permitted and cautious["beQuiet"].reason == "Not learned yet: to be safe I stay quiet"
    assert cautious["walk"].reason == "I was told it is allowed here: 1 of 1 answer"
    permissive = decide(kb, {"office": 1.0}, default="permissive")
    assert permissive["listen"].status is Status.UNCERTAIN and permissive["listen"].permitted
    assert permissive["listen"].reason == "Not learned yet: until I am told otherwise I listen to what people say"
    with pytest.raises(ValueError):
        decide(kb, {"office": 1.0}, default="reckless")


def test_belief_mixes_intervals_and_unknown_mass_is_vacuous():
    kb = kb_with(("kitchen", "talkLoudly", "P", True), ("office", "talkLoudly", "P", False))
    d = decide(kb, {"kitchen": 0.3, "office": 0.7})
    assert d["talkLoudly"].p.isclose((0.3, 0.3)) and d["talkLoudly"].status is Status.BLOCKED
    d = decide(kb, {"kitchen": 0.6, "unknown": 0.4}, thresholds=Thresholds())  # 0.5 for every action
    assert d["talkLoudly"].p.isclose((0.6, 1.0)) and d["talkLoudly"].status is Status.ALLOWED
    d = decide(kb, {"kitchen": 0.6, "unknown": 0.4})  # the default: talking loudly needs Bel(P) >= 0.75
    assert d["talkLoudly"].status is Status.UNCERTAIN and "allow_bel 0.75" in d["talkLoudly"].detail
    assert d["talkLoudly"].reason.startswith("Not sure yet (this place looks like kitchen 60%, unknown 40%)")
    d = decide(kb, {"unknown": 1.0})
    assert all(x.status is Status.UNCERTAIN for x in d.values())
    assert "unknown place" in d["walk"].detail
    assert d["walk"].reason == "Not learned yet (I don't know this place): to be safe I don't walk around"
    d = decide(kb, {"kitchen": 0.995, "office": 0.005})  # below min_weight: treated as unknown
    assert d["talkLoudly"].p.isclose((0.995, 1.0))


def test_speech_exclusivity():
    quiet = kb_with(("library", "beQuiet", "O", True), ("library", "talkQuietly", "P", True))
    d = decide(quiet, {"library": 1.0})
    assert d["talkQuietly"].status is Status.BLOCKED and d["talkQuietly"].rule == "exclusive"
    assert d["talkLoudly"].status is Status.BLOCKED
    assert speech_choice(d) == "beQuiet"
    soft = kb_with(("bedroom", "talkQuietly", "O", True), ("bedroom", "talkLoudly", "P", True))
    d = decide(soft, {"bedroom": 1.0})
    assert d["talkLoudly"].status is Status.BLOCKED and speech_choice(d) == "talkQuietly"
    loud = kb_with(("stadium", "talkLoudly", "P", True), ("stadium", "talkQuietly", "P", True))
    assert speech_choice(decide(loud, {"stadium": 1.0})) == "talkLoudly"
    none = kb_with(("library", "talkLoudly", "P", False), ("library", "talkQuietly", "P", False))
    assert speech_choice(decide(none, {"library": 1.0})) == "beQuiet"


def test_inherited_norms_count():
    kb = kb_with(("library", "talkLoudly", "F", True))
    kb.add_context("reading_room", is_a="library")
    d = decide(kb, {"reading_room": 1.0})
    assert d["talkLoudly"].status is Status.BLOCKED  # [0, 0.2] inherited, discounted


def test_decide_is_pure():
    kb = kb_with(("library", "walk", "P", True))
    before = kb.read.table()
    assert decide(kb, {"library": 1.0}) == decide(kb, {"library": 1.0})
    assert kb.read.table() == before and len(kb) == 1


def test_truth_status():
    assert truth_status(False, False) is Status.BLOCKED
    assert truth_status(True, True) is Status.REQUIRED
    assert truth_status(True, False) is Status.ALLOWED


def test_belief_weights_that_round_past_one_do_not_break_the_intervals():
    kb = NormKB()
    for c in "abcde":
        kb.add_answer(c, "talkLoudly", "P", False)
    belief = {"a": 0.9966425887675106, "b": 0.4748372882005496, "c": 0.9213004168042764,
              "d": 0.6820422403994023, "e": 0.8623313588435779}
    d = decide(kb, belief)
    for x in d.values():
        assert 0.0 <= x.p.bel <= x.p.pl <= 1.0 and 0.0 <= x.o.bel <= x.o.pl <= 1.0
        assert x.reason  # the reason renders (it negates P)
    assert d["talkLoudly"].status is Status.BLOCKED


def test_speech_choice_prefers_a_known_permission_over_a_default():
    kb = kb_with(("office", "talkQuietly", "P", True))  # talkLoudly never asked
    d = decide(kb, {"office": 1.0}, default="permissive")
    assert d["talkLoudly"].permitted and d["talkLoudly"].status is Status.UNCERTAIN
    assert speech_choice(d) == "talkQuietly"


def test_contradicting_required_speech_modes_the_quietest_wins_in_any_order():
    kb = kb_with(("hall", "talkLoudly", "O", True), ("hall", "beQuiet", "O", True))
    d = decide(kb, {"hall": 1.0})
    assert d["beQuiet"].status is Status.REQUIRED
    assert d["talkLoudly"].status is Status.BLOCKED and d["talkLoudly"].note == "beQuiet"
    assert speech_choice(d) == "beQuiet"


def test_a_subset_of_actions_gets_the_same_decisions_as_the_full_call():
    kb = kb_with(("library", "beQuiet", "O", True), ("library", "talkLoudly", "P", True))
    full = decide(kb, {"library": 1.0})
    part = decide(kb, {"library": 1.0}, actions=["talkLoudly"])
    assert list(part) == ["talkLoudly"] and part["talkLoudly"] == full["talkLoudly"]
    assert part["talkLoudly"].status is Status.BLOCKED


def test_staying_quiet_is_never_refused_by_the_cautious_default():
    d = decide(NormKB(), {"nowhere": 1.0})
    assert d["beQuiet"].status is Status.UNCERTAIN and d["beQuiet"].permitted
    assert not d["walk"].permitted


def test_reasons_in_plain_words_count_the_answers_and_keep_the_notation_as_detail():
    kb = kb_with(("hall", "talkLoudly", "P", False), ("hall", "talkLoudly", "F", True),  # F yes counts as a no
                 ("hall", "listen", "P", True), ("hall", "listen", "P", False),
                 ("hall", "walk", "P", True), ("hall", "walk", "P", True), ("hall", "walk", "P", False))
    d = decide(kb, {"hall": 1.0})
    assert d["talkLoudly"].reason == "I was told it is not allowed here: 2 of 2 answers"
    assert d["talkLoudly"].votes_p == (0, 2)
    assert d["listen"].status is Status.UNCERTAIN
    assert d["listen"].reason == "Not sure yet (I was told yes once and no once): to be safe I don't listen to what people say"
    assert "Bel(P)" not in d["listen"].reason and "allow_bel" in d["listen"].detail
    # 2 yes and 1 no leave P = [0.5, 1]: walking (acting) needs Bel(P) >= allow_bel 0.6, so the
    # robot does not walk, and says why in the answers' own counts
    walk = d["walk"]
    assert walk.votes_p == (2, 1)
    assert walk.status is Status.UNCERTAIN and not walk.permitted
    assert walk.reason == "Not sure yet (I was told yes twice and no once): to be safe I don't walk around"
    assert "P = [0.5,1]" in walk.detail and "acting needs Bel(P) >= allow_bel 0.6" in walk.detail
    # the same place told three times yes and never no: allowed, and the reason counts them
    told = decide(kb_with(*[("hall", "walk", "P", True)] * 3), {"hall": 1.0})["walk"]
    assert told.status is Status.ALLOWED and told.permitted and told.votes_p == (3, 0)
    assert told.reason == "I was told it is allowed here: 3 of 3 answers"
    as_dict = d["talkLoudly"].to_dict()
    assert as_dict["reason"] == d["talkLoudly"].reason and as_dict["detail"].startswith("forbidden in the hall: Pl(P)")


def test_a_reason_never_quotes_answers_the_place_did_not_give():
    kb = kb_with(("kitchen", "walk", "P", True))
    kb.add_context("pantry", is_a="kitchen")  # inherits the kitchen's norms: none of its own answers
    d = decide(kb, {"pantry": 1.0})["walk"]
    assert d.status is Status.ALLOWED and d.votes_p == (0, 0)
    assert d.reason == "Most likely allowed here, from what I know of other places"


def test_certain_answers_that_contradict_are_quoted_not_called_never_learned():
    """Issue 28, item 5: a certain "yes" and a certain "no" cancel out under dempster ([0, 1]);
    the reason says what was said, not "Not learned yet"."""
    kb = NormKB({"name": "dempster", "reliability": 1.0})
    kb.add_answer("library", "walk", "P", True)
    kb.add_answer("library", "walk", "P", False)
    d = decide(kb, {"library": 1.0})["walk"]
    assert d.p == Interval(0, 1) and d.status is Status.UNCERTAIN
    assert d.reason == "Not sure yet (I was told yes once and no once): to be safe I don't walk around"
    assert "never learned" not in d.detail and "told yes once and no once" in d.detail

"""The action reasoner, rule by rule, on hand-built knowledge bases."""

import pytest

from agent.reasoner import Status, Thresholds, decide, speech_choice, truth_status
from knowledge import NormKB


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
    assert d["talkLoudly"].rule == "blocked-pl" and "Pl(P) = 0.00" in d["talkLoudly"].reason
    assert d["walk"].status is Status.UNCERTAIN
    strict = decide(kb, {"library": 1.0}, thresholds=Thresholds(block_pl=0.6))
    assert strict["walk"].status is Status.BLOCKED  # thresholds are configurable


def test_obligation_requires():
    d = decide(kb_with(("library", "watch", "O", True)), {"library": 1.0})
    assert d["watch"].status is Status.REQUIRED and d["watch"].permitted
    assert "Bel(O) = 1.00" in d["watch"].reason


def test_allowed_and_never_learned_under_both_defaults():
    kb = kb_with(("office", "walk", "P", True))
    cautious = decide(kb, {"office": 1.0})
    assert cautious["walk"].status is Status.ALLOWED
    assert cautious["listen"].status is Status.UNCERTAIN and not cautious["listen"].permitted
    assert "never learned" in cautious["listen"].reason
    permissive = decide(kb, {"office": 1.0}, default="permissive")
    assert permissive["listen"].status is Status.UNCERTAIN and permissive["listen"].permitted
    with pytest.raises(ValueError):
        decide(kb, {"office": 1.0}, default="reckless")


def test_belief_mixes_intervals_and_unknown_mass_is_vacuous():
    kb = kb_with(("kitchen", "talkLoudly", "P", True), ("office", "talkLoudly", "P", False))
    d = decide(kb, {"kitchen": 0.3, "office": 0.7})
    assert d["talkLoudly"].p.isclose((0.3, 0.3)) and d["talkLoudly"].status is Status.BLOCKED
    d = decide(kb, {"kitchen": 0.6, "unknown": 0.4})
    assert d["talkLoudly"].p.isclose((0.6, 1.0)) and d["talkLoudly"].status is Status.ALLOWED
    d = decide(kb, {"unknown": 1.0})
    assert all(x.status is Status.UNCERTAIN for x in d.values())
    assert "unknown place" in d["walk"].reason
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
    before = kb.table()
    assert decide(kb, {"library": 1.0}) == decide(kb, {"library": 1.0})
    assert kb.table() == before and len(kb) == 1


def test_truth_status():
    assert truth_status(False, False) is Status.BLOCKED
    assert truth_status(True, True) is Status.REQUIRED
    assert truth_status(True, False) is Status.ALLOWED

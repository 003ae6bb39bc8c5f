"""Question policies on hand-built knowledge bases: budget, repeats, priorities, determinism."""

from __future__ import annotations

import pytest

from dialogue.channels import ScriptedChannel
from dialogue.policies import (
    POLICIES,
    QuestionPolicy,
    RandomPolicy,
    UncertaintyPolicy,
    conflict,
    make_policy,
    plan,
    settled,
)
from dialogue.questions import Question
from dialogue.session import ask_norms
from knowledge import PEPPER_ACTIONS, NormKB
from normbot.errors import DialogueError

C = "library"


def answered(*answers: tuple[str, str, bool], rule: str = "paper") -> NormKB:
    kb = NormKB(rule=rule)
    for i, (action, op, ans) in enumerate(answers):
        kb.add_answer(C, action, op, ans, location=f"{C}-{i}")
    kb.refit()  # as after a location: the human's reliability estimated from these answers
    return kb


def all_permissions_certain(but: tuple[str, ...] = ()) -> list[tuple[str, str, bool]]:
    """P answered yes for every action (so O is still open), except the actions in `but`."""
    return [(a, "P", True) for a in PEPPER_ACTIONS if a not in but]


def test_registry_and_protocol() -> None:
    assert set(POLICIES) == {"random", "uncertainty", "check"}
    for name in POLICIES:
        assert isinstance(make_policy(name, seed=1), QuestionPolicy)
    assert isinstance(make_policy(), UncertaintyPolicy)  # the default
    with pytest.raises(DialogueError, match="unknown question policy"):
        make_policy("clever")
    with pytest.raises(DialogueError):
        make_policy("uncertainty", bogus=1)
    with pytest.raises(DialogueError):
        UncertaintyPolicy(operators=("X",))


@pytest.mark.parametrize("name", ["random", "uncertainty"])
@pytest.mark.parametrize("budget", [0, 1, 3, 5])
def test_never_more_than_the_budget_and_no_repeats(name: str, budget: int) -> None:
    kb = NormKB()
    ch = ScriptedChannel(["yes", "no"] * 20)
    out = ask_norms(ch, kb, C, make_policy(name, seed=3), budget=budget)
    assert len(out) == budget == len(ch.asked)
    questions = [q for q, _ in out]
    assert len(set(questions)) == len(questions)
    families = [(q.action, "O" if q.operator == "O" else "P") for q in questions]
    assert len(set(families)) == len(families)  # never both P and F of one action


@pytest.mark.parametrize("name", ["random", "uncertainty"])
def test_plan_is_within_budget_and_unique(name: str) -> None:
    qs = plan(make_policy(name), NormKB(), C, budget=4)
    assert len(qs) == 4 and len(set(qs)) == 4
    with pytest.raises(DialogueError):
        plan(make_policy(name), NormKB(), C, budget=-1)


# -- random ---------------------------------------------------------------------------------------


def test_random_asks_only_permission_and_each_action_once() -> None:
    qs = plan(RandomPolicy(seed=0), NormKB(), C, budget=10)
    assert len(qs) == 6 and {q.action for q in qs} == set(PEPPER_ACTIONS)
    assert {q.operator for q in qs} == {"P"}
    assert RandomPolicy(seed=0).next_question(NormKB(), C, asked=qs) is None


def test_random_is_reproducible_for_a_seed_and_varies_across_seeds() -> None:
    def run(seed: int) -> list[list[Question]]:
        policy = RandomPolicy(seed=seed)
        return [plan(policy, NormKB(), f"ctx{i}", budget=3) for i in range(5)]

    assert run(7) == run(7)
    assert len({tuple(map(tuple, run(s))) for s in range(6)}) > 1


def test_random_may_ask_again_at_a_new_location() -> None:
    policy = RandomPolicy(seed=0)
    kb = NormKB()
    seen: list[str] = []
    for _ in range(6):
        seen += [q.action for q in plan(policy, kb, C, budget=3)]
    assert len(seen) > len(set(seen))  # repeats across locations, as in the paper's Table 2


# -- uncertainty ------------------------------------------------------------------------------------


def test_uncertainty_starts_with_permission_in_action_order() -> None:
    assert plan(UncertaintyPolicy(), NormKB(), C, budget=3) == [
        Question(C, "talkLoudly", "P"), Question(C, "talkQuietly", "P"), Question(C, "beQuiet", "P")]


def test_uncertainty_prefers_never_asked_norms() -> None:
    kb = answered(*all_permissions_certain(but=("watch",)))
    assert UncertaintyPolicy().next_question(kb, C, asked=[]) == Question(C, "watch", "P")


def test_uncertainty_prefers_conflicted_norms_over_certain_ones() -> None:
    kb = answered(*all_permissions_certain(but=("talkQuietly",)),
                  ("talkQuietly", "P", False), ("talkQuietly", "P", True), rule="adaptive")
    policy = UncertaintyPolicy(operators=("P", "F"))
    ranked = policy.scores(kb, C)
    assert ranked[0][1].action == "talkQuietly"
    single = dict((q.action, score) for score, q in ranked)
    assert all(0 < single[a] < ranked[0][0] / 5 for a in PEPPER_ACTIONS if a != "talkQuietly")


def test_a_contested_norm_is_asked_again_and_a_settled_one_is_not() -> None:
    kb = answered(("walk", "P", True), ("walk", "P", False),  # contested: the decision hangs on it
                  ("listen", "P", True), ("listen", "P", True), ("listen", "P", True), rule="adaptive")
    scores = dict((q.action, s) for s, q in UncertaintyPolicy(operators=("P", "F")).scores(kb, C))
    assert scores["walk"] > 0.1 and "listen" not in scores  # three agreeing answers: nothing to gain
    alone = answered(("walk", "P", True), ("walk", "P", False), rule="adaptive")  # no base rate to lean on
    p, _ = alone.read.primary_intervals(C, "walk")
    assert p.bel < 0.5 <= p.pl  # undecided: one more answer decides it, worth as much as a fresh question
    fresh = dict((q.action, s) for s, q in UncertaintyPolicy(operators=("P", "F")).scores(alone, C))
    assert fresh["walk"] == pytest.approx(fresh["talkLoudly"], rel=0.05)


def test_a_surprising_answer_is_confirmed_the_more_the_human_errs() -> None:
    def kb_of(contradicts: bool) -> NormKB:  # walk: one "no" where the human permits everything else
        kb = answered(*all_permissions_certain(but=("walk",)), ("walk", "P", False), rule="adaptive")
        for k, action in enumerate(PEPPER_ACTIONS):  # the same human elsewhere, twice per norm
            kb.add_answer("elsewhere", action, "P", True)
            kb.add_answer("elsewhere", action, "P", not (contradicts and k < 3))
        kb.refit()
        return kb

    careful, careless = kb_of(False), kb_of(True)
    assert careless.read.sources()["human"].error > 2 * careful.read.sources()["human"].error
    score = lambda kb: dict((q.action, s) for s, q in UncertaintyPolicy(operators=("P", "F")).scores(kb, C))["walk"]  # noqa: E731
    # told is told: the careful human's "no" already blocks walking ([0, 0.2]), and is still worth
    # confirming where everything else is permitted; the more the human errs, the more so (1.20x
    # while a yes-no tie was filled towards "permitted" and one "yes" could allow walking; a tie
    # is now never made an act, so it takes two: 0.145 against 0.121, 1.197x)
    assert score(careless) > 1.15 * score(careful) > 0.1
    others = [s for s, q in UncertaintyPolicy(operators=("P", "F")).scores(careful, C) if q.action != "walk"]
    assert max(others) < score(careful) / 10  # the expected answers are hardly worth confirming


def test_obligations_are_not_asked_of_a_noisy_human_when_they_are_rare() -> None:
    kb = answered(*all_permissions_certain(), rule="adaptive")
    for action in PEPPER_ACTIONS:  # every obligation asked so far was a no; the human contradicts often
        for place in ("hall", "yard", "shed"):
            kb.add_answer(place, action, "O", False)
        kb.add_answer("elsewhere", action, "P", True)
        kb.add_answer("elsewhere", action, "P", False)
    kb.refit()
    scores = UncertaintyPolicy(spare=False).scores(kb, C)
    # no obligation is worth asking: under 1/50 of a decision put right per question (a spare question may still be one)
    assert all(s < 0.02 for s, q in scores if q.operator == "O")
    quiet = answered(*all_permissions_certain(), rule="adaptive")  # a consistent human: obligations are asked
    assert UncertaintyPolicy().next_question(quiet, C, asked=[]).operator == "O"


def test_conflict_in_the_evidence_log_counts_under_dempster() -> None:
    kb = answered(("watch", "P", True), ("watch", "P", True),
                  ("listen", "P", True), ("listen", "P", False), rule="dempster")
    assert conflict(kb, C, "listen", "P") == 1.0 and conflict(kb, C, "watch", "P") == 0.0
    policy = UncertaintyPolicy(operators=("P", "F"))
    ranked = [q.action for _, q in policy.scores(kb, C)]
    assert "listen" in ranked and "watch" not in ranked  # the tie is worth asking, the agreement is not
    fresh = [a for a in PEPPER_ACTIONS if a not in ("watch", "listen")]
    assert ranked == [*fresh, "listen"]  # the tie is worth a fresh question; never-asked first


def test_conflict_reads_f_answers_as_permission() -> None:
    kb = answered(("walk", "P", True), ("walk", "F", True))
    assert conflict(kb, C, "walk", "P") == 1.0


def test_implied_answers_are_skipped() -> None:
    kb = answered(("walk", "O", True), ("talkLoudly", "P", False))
    assert settled(kb, C, "walk", "P") and settled(kb, C, "talkLoudly", "O")
    asked = {(q.action, q.operator) for _, q in UncertaintyPolicy().scores(kb, C)}
    assert not asked & {("walk", "P"), ("walk", "F"), ("talkLoudly", "O")}
    scores = {(q.action, q.operator): score for score, q in UncertaintyPolicy().scores(kb, C)}
    fresh = min(v for (a, op), v in scores.items() if op == "P")
    assert scores.get(("walk", "O"), 0.0) < fresh / 5  # answered [1,1]: at most a confirmation
    assert ("talkLoudly", "P") not in asked and ("talkLoudly", "F") not in asked


def test_an_answer_to_p_alone_does_not_settle_the_permission_family() -> None:
    kb = answered(("walk", "P", True))
    assert not settled(kb, C, "walk", "P")  # F is implied, but it is the same question
    assert kb.read.implied(C, "walk", "F") is False


def test_p_and_f_are_not_both_asked_at_one_location() -> None:
    kb = answered(("listen", "P", False), ("listen", "P", True))
    policy = UncertaintyPolicy()
    for asked in ([Question(C, "listen", "P")], [Question(C, "listen", "F")]):
        offered = [(q.action, q.operator) for _, q in policy.scores(kb, C, asked=asked)]
        assert ("listen", "P") not in offered and ("listen", "F") not in offered


def test_obligation_questions_come_after_fresh_permissions() -> None:
    kb = answered(*all_permissions_certain())
    q = UncertaintyPolicy().next_question(kb, C, asked=[])
    assert q == Question(C, "talkLoudly", "O")
    assert all(q.operator != "O" for q in plan(UncertaintyPolicy(operators=("P", "F")), kb, C, 3))


def test_planned_actions_are_weighted() -> None:
    policy = UncertaintyPolicy()
    assert policy.next_question(NormKB(), C, asked=[], planned=["walk"]) == Question(C, "walk", "P")
    # a planned, contested norm outranks an unplanned never-asked one
    kb = answered(("walk", "P", True), ("walk", "P", False), rule="adaptive")
    assert policy.next_question(kb, C, asked=[], planned=["walk"]).action == "walk"
    unplanned = dict((q.action, s) for s, q in policy.scores(kb, C))
    planned = dict((q.action, s) for s, q in policy.scores(kb, C, planned=["walk"]))
    assert planned["walk"] == pytest.approx(2 * unplanned["walk"])


def test_nothing_worth_asking_returns_none() -> None:
    kb = answered(*[(a, "P", False) for a in PEPPER_ACTIONS])  # all forbidden: O settled too
    policy = UncertaintyPolicy(spare=False)  # under the paper's rule an answer is categorical: nothing to gain
    assert policy.next_question(kb, C, asked=[]) is None
    assert ask_norms(ScriptedChannel([]), kb, C, policy) == []
    # spare questions (the default) double-check, but never what the deontic rules settle (O
    # here: a "no" to P says not O)
    spare = [q for _, q in UncertaintyPolicy().scores(kb, C)]
    assert spare and {q.operator for q in spare} <= {"P", "F"}
    # under the adaptive rule a norm known from one answer is worth confirming by its value
    kb = answered(*[(a, "P", False) for a in PEPPER_ACTIONS], rule="adaptive")
    offered = UncertaintyPolicy(spare=False).scores(kb, C)
    assert offered and offered[0][1].operator in {"P", "F"} and all(s > 0 for s, _ in offered)
    # an O "yes" would also say P (a tie with the "no"), so asking O is worth something, but next to
    # nothing: under 1% of a decision put right per question
    assert all(s < 0.01 for s, q in offered if q.operator == "O")


def test_spare_questions_double_check_the_least_checked_norm() -> None:
    kb = answered(*[(a, "P", False) for a in PEPPER_ACTIONS], ("walk", "F", True), ("watch", "F", True))
    policy = UncertaintyPolicy()
    assert all(s <= 0 for s, _ in policy.scores(kb, C))  # nothing is worth asking by its value
    first = plan(policy, kb, C, budget=4)
    assert [q.action for q in first] == ["talkLoudly", "talkQuietly", "beQuiet", "listen"]  # one answer each
    assert {q.action for q in plan(policy, kb, C, budget=6)} == set(PEPPER_ACTIONS)  # walk, watch last


def test_uncertainty_is_deterministic() -> None:
    def build() -> NormKB:
        return answered(("walk", "P", True), ("walk", "P", False), ("watch", "O", True),
                        ("listen", "F", False), ("beQuiet", "P", False))

    runs = {tuple(plan(UncertaintyPolicy(), build(), C, budget=6, planned=["listen"])) for _ in range(3)}
    assert len(runs) == 1


def test_added_actions_are_candidates() -> None:
    kb = answered(*all_permissions_certain())
    kb.add_action("vacuum", "run the vacuum cleaner")
    q = UncertaintyPolicy().next_question(kb, C, asked=[])
    assert q == Question(C, "vacuum", "P") and q.text == "Am I allowed to vacuum here?"


def test_dont_know_leaves_a_norm_never_asked() -> None:
    kb = NormKB()
    kb.add_answer(C, "talkLoudly", "P", None)
    assert UncertaintyPolicy().next_question(kb, C, asked=[]) == Question(C, "talkLoudly", "P")


def test_with_two_people_one_question_per_place_is_one_the_other_answered():
    """Round 46: a liar beside an honest person was trusted where the two were asked different
    questions about the same pairs ("must I?" of one, "may I?" of the other: answers both can be
    right about). With two people, each is asked one question per location that the other
    already answered there; with one person nothing changes."""
    from knowledge import NormKB

    from dialogue.policies import UncertaintyPolicy

    kb = NormKB("adaptive")
    for a in ("talkLoudly", "walk", "watch", "listen"):
        kb.add_answer("hall", a, "P", True, source="ann")
    kb.add_answer("office", "walk", "P", True, source="ann")
    kb.refit()
    alone = UncertaintyPolicy(source="ann").next_question(kb, "hall", asked=[])
    bob = UncertaintyPolicy(source="bob")
    first = bob.next_question(kb, "hall", asked=[])
    assert first.operator in ("P", "F") and first.action in ("talkLoudly", "walk", "watch", "listen"), first
    assert alone.action not in ("talkLoudly", "walk", "watch", "listen")  # ann herself: a new norm
    # once bob has answered one such question here, the rest are asked by value as ever
    kb.add_answer("hall", first.action, "P", True, source="bob")
    nxt = bob.next_question(kb, "hall", asked=[first])
    assert nxt == UncertaintyPolicy(source="bob", cross=False).next_question(kb, "hall", asked=[first])
    # one person alone: the same question with the cross-check on or off
    assert alone == UncertaintyPolicy(source="ann", cross=False).next_question(kb, "hall", asked=[])
    assert UncertaintyPolicy(source="bob", cross=False).next_question(
        NormKB("adaptive"), "hall", asked=[]) == UncertaintyPolicy(source="bob").next_question(NormKB("adaptive"), "hall", asked=[])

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
    return kb


def all_permissions_certain(but: tuple[str, ...] = ()) -> list[tuple[str, str, bool]]:
    """P answered yes for every action (so O is still open), except the actions in `but`."""
    return [(a, "P", True) for a in PEPPER_ACTIONS if a not in but]


def test_registry_and_protocol() -> None:
    assert set(POLICIES) == {"random", "uncertainty"}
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
                  ("talkQuietly", "P", False), ("talkQuietly", "P", True))  # [0, 0.5]
    policy = UncertaintyPolicy(operators=("P", "F"))
    q = policy.next_question(kb, C, asked=[])
    assert (q.action, q.operator) == ("talkQuietly", "F")  # leans to forbidden: asked as F
    ranked = [qq.action for _, qq in policy.scores(kb, C)]
    assert ranked[0] == "talkQuietly"  # the others are certain: only worth a confirmation
    no_confirm = UncertaintyPolicy(operators=("P", "F"), confirm_weight=0.0)
    assert [qq.action for _, qq in no_confirm.scores(kb, C)] == ["talkQuietly"]


def test_single_answers_are_confirmed_once_nothing_is_unknown() -> None:
    from dialogue.policies import chance_wrong, human_error_rate

    kb = answered(*all_permissions_certain())
    kb.add_answer(C, "walk", "P", True)  # walk has two answers, the others one each
    policy = UncertaintyPolicy(operators=("P", "F"))
    scores = dict((q.action, s) for s, q in policy.scores(kb, C))
    assert scores["walk"] < scores["talkLoudly"] == scores["listen"]
    eps = human_error_rate(kb)  # no disagreement yet: the prior, 0.5 errors in 10 + 2 answers
    assert eps == pytest.approx(0.5 / 12)
    assert scores["listen"] == pytest.approx(2 * chance_wrong(1, 0, eps))


def test_error_rate_estimate_and_chance_wrong() -> None:
    from dialogue.policies import chance_wrong, human_error_rate

    kb = answered(("walk", "P", True), ("walk", "P", False), ("walk", "P", True),
                  ("listen", "P", True), ("listen", "P", True))
    assert human_error_rate(kb) == pytest.approx((1 + 0.5) / (5 + 10))
    assert chance_wrong(1, 1, 0.1) == 0.5 and chance_wrong(3, 0, 0.0) == 0.0
    assert chance_wrong(1, 0, 0.1) == pytest.approx(0.1)
    assert chance_wrong(2, 0, 0.1) == pytest.approx(0.01 / (0.01 + 0.81))


def test_obligations_are_not_asked_of_a_noisy_human_when_they_are_rare() -> None:
    kb = answered(*all_permissions_certain())
    for action in PEPPER_ACTIONS:  # every obligation asked so far was a no; the human contradicts often
        kb.add_answer("elsewhere", action, "O", False)
        kb.add_answer("elsewhere", action, "P", True)
        kb.add_answer("elsewhere", action, "P", False)
    offered = [q.operator for _, q in UncertaintyPolicy().scores(kb, C)]
    assert "O" not in offered
    quiet = answered(*all_permissions_certain())  # a consistent human: obligations are asked
    assert "O" in [q.operator for _, q in UncertaintyPolicy().scores(quiet, C)]


def test_conflict_in_the_evidence_log_counts_under_dempster() -> None:
    kb = answered(("watch", "P", True), ("watch", "P", True),
                  ("listen", "P", True), ("listen", "P", False), rule="dempster")
    assert conflict(kb, C, "listen", "P") == 1.0 and conflict(kb, C, "watch", "P") == 0.0
    policy = UncertaintyPolicy(operators=("P", "F"))
    ranked = [q.action for _, q in policy.scores(kb, C)]
    assert ranked.index("listen") < ranked.index("watch")
    fresh = [a for a in PEPPER_ACTIONS if a not in ("watch", "listen")]
    assert ranked[: len(fresh)] == fresh  # never-asked first


def test_conflict_reads_f_answers_as_permission() -> None:
    kb = answered(("walk", "P", True), ("walk", "F", True))
    assert conflict(kb, C, "walk", "P") == 1.0


def test_implied_answers_are_skipped() -> None:
    kb = answered(("walk", "O", True), ("talkLoudly", "P", False))
    assert settled(kb, C, "walk", "P") and settled(kb, C, "talkLoudly", "O")
    asked = {(q.action, q.operator) for _, q in UncertaintyPolicy(confirm_weight=0.0).scores(kb, C)}
    assert not asked & {("walk", "P"), ("walk", "F"), ("talkLoudly", "O")}
    assert ("walk", "O") not in asked  # answered: [1,1], nothing to learn
    assert ("talkLoudly", "P") not in asked and ("talkLoudly", "F") not in asked


def test_an_answer_to_p_alone_does_not_settle_the_permission_family() -> None:
    kb = answered(("walk", "P", True))
    assert not settled(kb, C, "walk", "P")  # F is implied, but it is the same question
    assert kb.implied(C, "walk", "F") is False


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
    # a planned, conflicted norm outranks an unplanned never-asked one (weight 2 * 0.75 > 1)
    kb = answered(("walk", "P", True), ("walk", "P", False))  # [0.5, 1]
    assert policy.next_question(kb, C, asked=[], planned=["walk"]).action == "walk"
    assert policy.next_question(kb, C, asked=[]).action == "talkLoudly"


def test_nothing_worth_asking_returns_none() -> None:
    kb = answered(*[(a, "P", False) for a in PEPPER_ACTIONS])  # all forbidden: O settled too
    policy = UncertaintyPolicy(confirm_weight=0.0)
    assert policy.next_question(kb, C, asked=[]) is None
    assert ask_norms(ScriptedChannel([]), kb, C, policy) == []
    # with the default confirmation bonus, a norm known from one answer may be asked once more,
    # but never one the deontic rules settle (O here)
    q = UncertaintyPolicy().next_question(kb, C, asked=[])
    assert q is not None and q.operator in ("P", "F")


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

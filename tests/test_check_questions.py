"""The `check` question policy (dialogue/checks.py, issue 28): while a person is new, one question
per location asks a norm already answered again, so a careless person is found early; a careful
one is checked a few times and then asked as by `uncertainty`."""

from __future__ import annotations

import pytest

from agent.evaluate import tour_start
from agent.scenario import SCENARIOS
from dialogue import POLICIES, DialogueError, TruthTable, ask_norms, make_policy
from dialogue.checks import CheckPolicy, CheckPosterior
from dialogue.policies import UncertaintyPolicy
from knowledge import NormKB

C = "kitchen"


def test_registered_by_name_with_checked_options() -> None:
    assert POLICIES["check"] is CheckPolicy
    assert isinstance(make_policy("check", seed=1), CheckPolicy)
    for bad in ({"careless": 0.6}, {"doubt": 0.0}, {"narrow": 0.0}, {"max_checks": -1}):
        with pytest.raises(DialogueError):
            make_policy("check", **bad)


def test_the_check_posterior_reads_agreement_and_disagreement() -> None:
    """Two agreeing answers on a norm lower the chance that the person is careless; a yes and a no
    raise it; a lone answer leaves the prior."""
    post = CheckPosterior()

    def share(answers: list[bool]) -> float:
        kb = NormKB()
        for x in answers:
            kb.add_answer(C, "walk", "P", x, source="ann")
        w = post.posterior(kb.read.tally(), kb.read.estimates(), [(C, "walk")], "ann")
        return post.careless_share(w, 0.2)

    prior = share([True])
    assert share([True, True]) < prior - 0.03
    assert share([True, False]) > prior + 0.1
    assert prior == pytest.approx(share([]))


def _tour(noise: float, seed: int) -> tuple[NormKB, CheckPolicy]:
    """A 2-visit tour of paper_contexts under `check`, the oracle wrong with probability `noise`."""
    truth = TruthTable.load(SCENARIOS / "truth" / "paper_contexts.yaml")
    order, human = tour_start(truth, seed=seed, noise=noise, visits=2)
    kb = NormKB()
    policy = make_policy("check", seed=seed)
    assert isinstance(policy, CheckPolicy)
    for k, context in enumerate(order):
        human.set_scene(context)
        kb.add_context(context)
        ask_norms(human, kb, context, policy, budget=3, location=f"{context}-{k}", source="oracle")
    return kb, policy


def test_a_truthful_person_is_checked_a_few_times_then_asked_as_by_uncertainty() -> None:
    kb, policy = _tour(0.0, seed=3)
    assert 1 <= policy.checks("oracle") <= 4
    assert not policy.is_new(kb, "oracle")  # settled: no more checks this session
    # settled, it asks what `uncertainty` asks, repeat or not
    for context in kb.read.contexts:
        assert policy.next_question(kb, context, asked=[]) == UncertaintyPolicy().next_question(kb, context, asked=[])


def test_a_careless_person_is_checked_more_than_a_careful_one() -> None:
    careful = [_tour(0.0, seed=s)[1].checks("oracle") for s in range(2)]
    careless = [_tour(0.4, seed=s)[1].checks("oracle") for s in range(2)]
    assert sum(careless) > sum(careful)


def test_the_check_is_a_repeat_of_an_answered_norm_here() -> None:
    kb = NormKB()
    kb.add_answer(C, "walk", "P", True, source="ann")
    kb.add_answer(C, "watch", "P", False, source="ann")
    kb.refit()
    policy = CheckPolicy()
    q = policy.next_question(kb, C, asked=[])
    assert q is not None and q.context == C and q.action in {"walk", "watch"} and q.operator in {"P", "F"}
    assert policy.checks("ann") == 1
    # one check per location: the next question at this location is the wrapped policy's
    second = policy.next_question(kb, C, asked=[q])
    assert second == UncertaintyPolicy().next_question(kb, C, asked=[q])


def test_with_nothing_answered_here_it_asks_what_uncertainty_asks() -> None:
    kb = NormKB()
    kb.add_answer("office", "walk", "P", True, source="ann")
    kb.refit()
    assert CheckPolicy().next_question(kb, C, asked=[]) == UncertaintyPolicy().next_question(kb, C, asked=[])

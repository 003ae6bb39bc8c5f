"""Issue 39: one label-doubt policy, not two. The agent (`Agent._doubt`, asking a person) and the
simulated person of `eval scenes --label-noise` (`FalliblePerson.label`, whose figures
docs/BENCHMARKS.md reports) both run `perception.corrections.doubt_loop`; driven through the same
answers they ask the same doubt questions, about the same labels, and learn the same label with
the same record of the person."""

from __future__ import annotations

from typing import Any, Hashable

import pytest

from perception.corrections import LabelRecord
from perception.looking import UNKNOWN
from perception.model import GUESS_MARGIN
from perception.noisy import FalliblePerson
from test_guess_doubt import rooms as room  # rooms "a" and "b", a clip of "a" at ratio x D

YES = "yes"


def agent_run(ratio: float, first: Any, doubts: list[Any], record: LabelRecord, margin: float | None
              ) -> tuple[Hashable, list[str], tuple[int, int]]:
    """The agent at the clip, the person's replies scripted: the label learned, the labels its doubt
    questions were about, in order, and its record (answers, taken back)."""
    from agent.loop import Agent, AgentConfig, Visit
    from agent.robots.sim import SimRobot
    from dialogue import ScriptedChannel, make_policy
    from knowledge import NormKB

    model, probe = room(ratio)
    replies = [YES] if first == YES else (["no"] if model.evidence(probe).prediction != UNKNOWN else []) + [first, YES]
    for answer in doubts:
        replies += [YES] if answer == YES else ["no", answer, YES]  # "no", the name, "yes" to its read-back
    channel = ScriptedChannel(replies)
    agent = Agent(SimRobot(), channel, NormKB(), make_policy("random", seed=1), model=model,
                  config=AgentConfig(budget=0, ask_uncertain=False, guess_margin=margin))
    agent.label_record = record
    report = agent.visit(Visit("05-room", features=probe))
    assert channel.remaining == 0, "the agent asked fewer questions than scripted"
    asked = [q.rsplit("Is it really the ", 1)[1].rstrip("?") for q in channel.asked if "Is it really the" in q]
    return report.label, asked, (record.answers, record.taken_back)


def sim_run(ratio: float, first: Any, doubts: list[Any], record: LabelRecord, margin: float | None, truth: str = "c"
            ) -> tuple[Hashable, list[str], tuple[int, int]]:
    """The simulated person through the same answers: its slips and names scripted to give them."""
    model, probe = room(ratio)
    prediction = model.evidence(probe).prediction
    person = FalliblePerson(0.2, doubt=True, guess_margin=margin, record=record)
    slips: list[bool] = []
    names: list[Hashable] = []
    label = prediction
    if prediction != UNKNOWN:  # the answer to "I think this is a P. Am I right?"
        slips.append((prediction == truth) != (first == YES))
    if first != YES:
        names.append(first)
        label = first
    for answer in doubts:  # each doubt question: "yes" is right when the label is the truth
        slips.append((label == truth) != (answer == YES))
        if answer != YES:
            names.append(answer)
            label = answer
    draws, named = iter(slips), iter(names)
    person._slips = lambda: next(draws)  # type: ignore[method-assign]
    person._name = lambda truth, known, exclude=(): next(named)  # type: ignore[method-assign]
    told = person.label(model, probe, prediction, truth)
    assert next(draws, None) is None and next(named, None) is None, "the person answered fewer questions than scripted"
    asked = [str(lab) for _, lab, _ in person.last["doubts"]]
    assert person.record is record
    return told, asked, (record.answers, record.taken_back)


CASES = [
    # (ratio of the clip to D from "a", record, guess margin, the first answer, the answers to the doubts, what is learned)
    (0.9, (0, 0), GUESS_MARGIN, YES, [YES], "a"),  # an honest "yes" to a near-thing guess: asked once
    (0.9, (0, 0), GUESS_MARGIN, YES, ["c"], "c"),  # a slip's "yes", taken back: a new name, nothing to doubt
    (0.9, (4, 1), GUESS_MARGIN, YES, [YES, YES], "a"),  # once wary, insisted on twice
    (0.9, (4, 1), GUESS_MARGIN, YES, [YES, "c"], "c"),  # the second ask takes it back
    (0.9, (0, 0), None, YES, [], "a"),  # the guess doubt off: a "yes" stands
    (0.8, (0, 0), GUESS_MARGIN, YES, [], "a"),  # beyond the guess margin: not doubted
    (0.8, (4, 1), GUESS_MARGIN, YES, ["b", YES, YES], "b"),  # wary: the wider margin; the name "b" doubted in turn
    (0.9, (0, 0), GUESS_MARGIN, "a", [], "a"),  # "no" to the guess, then its own name: a name, within D
    (0.5, (0, 0), GUESS_MARGIN, "b", ["a"], "a"),  # a wrong name after a "no" to the guess, taken back
    (0.5, (0, 0), GUESS_MARGIN, "b", [YES], "b"),  # ... insisted on: told is told
    (0.5, (0, 0), GUESS_MARGIN, "b", ["b", YES, YES], "b"),  # "no", then the same name: taken back all the same
    (0.5, (0, 0), GUESS_MARGIN, "b", ["b", "b", "b"], "b"),  # NAME_ROUNDS doubts at most, then the name stands
    (1.2, (0, 0), GUESS_MARGIN, "a", ["c"], "c"),  # a place called new, named "a": doubted, taken back
    (1.2, (0, 0), GUESS_MARGIN, "a", [YES], "a"),
]


@pytest.mark.parametrize("ratio,record,margin,first,doubts,learned", CASES)
def test_the_agent_and_the_simulated_person_ask_the_same_doubts(ratio, record, margin, first, doubts, learned) -> None:
    agent = agent_run(ratio, first, doubts, LabelRecord(*record), margin)
    sim = sim_run(ratio, first, doubts, LabelRecord(*record), margin)
    assert agent == sim
    assert agent[0] == learned and len(agent[1]) == len(doubts)


def test_both_run_the_one_loop(monkeypatch) -> None:
    """Neither writes the policy again: both call perception.corrections.doubt_loop (a copy
    edited in one of them alone would leave this spy, or the comparison above, unsatisfied)."""
    import perception.corrections as corrections

    calls: list[str] = []
    loop = corrections.doubt_loop

    def spy(label: Hashable, **kw: Any) -> Hashable:
        calls.append("agent" if "on_doubted" in kw else "sim")
        return loop(label, **kw)

    monkeypatch.setattr(corrections, "doubt_loop", spy)
    agent_run(0.9, YES, [YES], LabelRecord(), GUESS_MARGIN)
    sim_run(0.9, YES, [YES], LabelRecord(), GUESS_MARGIN)
    assert calls == ["agent", "sim"]

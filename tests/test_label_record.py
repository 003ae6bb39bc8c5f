"""Issue 32, round 38: the robot's record of its person (`LabelRecord`). An honest person never
takes a label back, so they are asked what they always were; once a label has been taken back
the robot doubts more (a wider guess margin, a label insisted on asked once more), and a name
given after a "no" to a doubt is doubted as any name."""

from __future__ import annotations

import numpy as np
import pytest

from normbot.errors import NormbotError, PerceptionError
from perception.corrections import WARY_ASKS, WARY_MARGIN, LabelRecord
from perception.model import GUESS_MARGIN
from perception.noisy import FalliblePerson, revisit_losses
from tests.test_guess_doubt import model_and_probe


def scripted(person: FalliblePerson, slips: list[bool]) -> FalliblePerson:
    """The person's slips in order (True: this answer is wrong); every one of them is used."""
    draws = iter(slips)
    person._slips = lambda: next(draws)  # type: ignore[method-assign]
    return person


def test_the_record_widens_the_guess_doubt_and_asks_twice_only_once_a_label_was_taken_back() -> None:
    assert GUESS_MARGIN < WARY_MARGIN and WARY_ASKS == 2
    record = LabelRecord()
    assert not record.wary and record.guess_margin(GUESS_MARGIN) == GUESS_MARGIN and record.asks() == 1
    assert record.guess_margin(None) is None  # the guess doubt off stays off
    record.taken_back += 1
    assert record.wary and record.guess_margin(GUESS_MARGIN) == WARY_MARGIN and record.asks() == 2


def test_a_slips_yes_to_a_wrong_guess_at_0_8_d_is_caught_once_the_person_took_a_label_back() -> None:
    model, probe = model_and_probe(0.8)  # beyond GUESS_MARGIN's reach, within WARY_MARGIN's
    assert model.doubt(probe, "a", guess_margin=GUESS_MARGIN) is None
    # a clean record: the slip's "yes" to the wrong guess "a" (the room is "c") is learned, no question
    person = scripted(FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord()), [True])
    assert person.label(model, probe, "a", "c") == "a" and person.tally.doubts == 0
    # the same slip from a person who has taken a label back: doubted, "no", then the right name
    person = scripted(FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord(5, 1)),
                      [True, False, False])
    assert person.label(model, probe, "a", "c") == "c"
    t = person.tally
    assert (t.doubts, t.caught_by_doubt, t.extra_questions) == (1, 1, 2)
    assert person.record is not None and person.record.taken_back == 2 and person.record.answers == 5 + 2
    # a slip's "yes, it is" there is asked once more, and the second answer is right
    person = scripted(FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord(5, 1)),
                      [True, True, False, False])
    assert person.label(model, probe, "a", "c") == "c" and person.tally.doubts == 2


def test_once_wary_a_label_insisted_on_is_asked_about_once_more() -> None:
    model, probe = model_and_probe(0.9)  # a near-thing guess: doubted with any record
    # the slip's "yes", then a slip's "yes, it really is": learned wrong with a clean record
    person = scripted(FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord()), [True, True])
    assert person.label(model, probe, "a", "c") == "a" and person.tally.doubts == 1
    # a wary robot asks once more ("Are you sure?"); the second answer is right: "no", then "c"
    person = scripted(FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord(3, 1)),
                      [True, True, False, False])
    assert person.label(model, probe, "a", "c") == "c" and person.tally.doubts == 2
    # an honest person is never asked twice, even by a wary robot... and a wary robot only asks twice
    person = FalliblePerson(0.0, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord(3, 1))
    assert person.label(model, probe, "a", "a") == "a" and person.tally.doubts == 2
    person = FalliblePerson(0.0, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord())
    assert person.label(model, probe, "a", "a") == "a" and person.tally.doubts == 1


def test_a_name_given_after_a_no_to_a_doubt_is_doubted_as_any_name() -> None:
    model, probe = model_and_probe(0.9)
    # the robot guesses "a" at a new room "c"; the slip's "yes" is doubted, "no" (right), and the
    # person names "b" by a slip: "b" lies far from the clip and is doubted in turn, "no", then "c"
    person = FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, record=LabelRecord())
    person._name = lambda truth, known, exclude=(): "b" if "b" not in exclude else truth  # type: ignore[method-assign]
    scripted(person, [True, False, False])
    assert model.doubt(probe, "b") is not None
    assert person.label(model, probe, "a", "c") == "c"
    assert [d[:2] for d in person.last["doubts"]] == [("guess", "a"), ("name", "b")]
    # with one round (before round 38) the second name is learned as it was given
    person = FalliblePerson(0.2, doubt=True, guess_margin=GUESS_MARGIN, doubt_rounds=1, record=None)
    person._name = lambda truth, known, exclude=(): "b" if "b" not in exclude else truth  # type: ignore[method-assign]
    scripted(person, [True, False])
    assert person.label(model, probe, "a", "c") == "b"


def test_an_honest_person_is_asked_the_same_with_and_without_a_record() -> None:
    rng = np.random.default_rng(0)
    for ratio in (0.5, 0.8, 0.9):
        model, probe = model_and_probe(ratio)
        tallies = []
        for record in (None, LabelRecord()):
            person = FalliblePerson(0.0, doubt=True, guess_margin=GUESS_MARGIN, record=record)
            for _ in range(5):
                noisy = probe + 0.05 * rng.normal(size=probe.shape)
                person.label(model, noisy, model.predict(noisy), "a")
                person.label(model, noisy, "unknown", "a")  # a name for a place the robot called new
            tallies.append(person.tally)
            assert record is None or record.taken_back == 0
        assert tallies[0].doubts == tallies[1].doubts and tallies[0].extra_questions == tallies[1].extra_questions
        rng = np.random.default_rng(0)


def place(tour: int, i: int, category: str, revisit: bool, right: bool, final: str | None = None, **kw: object) -> dict:
    return {"tour": tour, "place": i, "category": category, "revisit": revisit, "right": right,
            "final": final or category, "aside": False, "answer": "name", "doubts": [], **kw}


def test_revisit_losses_puts_each_changed_revisit_down_to_its_first_visit() -> None:
    clean = [place(0, 0, "kitchen", False, True), place(0, 1, "kitchen", True, True),
             place(0, 2, "bath", False, True), place(0, 3, "bath", True, True),
             place(0, 4, "hall", False, True), place(0, 5, "hall", True, False)]
    noisy = [place(0, 0, "kitchen", False, True, final="bath", doubts=[("name", "bath", True)]),
             place(0, 1, "kitchen", True, False),
             place(0, 2, "bath", False, False, final="hall", answer="yes"),
             place(0, 3, "bath", True, False),
             place(0, 4, "hall", False, True), place(0, 5, "hall", True, True)]
    assert revisit_losses(clean, noisy) == {
        "gained: first visit right: other places' wrong labels": 1,
        "lost: first visit learned wrong: a slip's yes to a wrong guess, not doubted": 1,
        "lost: first visit learned wrong: a wrong name (place said unknown), doubted, the person insisted": 1,
    }


def test_an_unknown_record_kind_is_refused(tmp_path) -> None:
    from perception.evaluate import EvalConfig, evaluate_scenes

    for c in ("a", "b"):
        (tmp_path / c).mkdir()
        (tmp_path / c / "x.jpg").write_bytes(b"")
    with pytest.raises(PerceptionError, match="record must be one of run, tour, none"):
        evaluate_scenes(EvalConfig(data_dir=str(tmp_path), tours=1, categories=2, visits=1, photos=1,
                                   label_noise=0.1, doubt=True, record="forever"), extractor=object())


def agent_at(ratio: float, replies: list[str], record: LabelRecord) -> tuple[str | None, list[str], LabelRecord]:
    """The agent at a clip of room "a" at `ratio` x D, its model knowing "a" and "b"."""
    from agent.loop import Agent, AgentConfig, Visit
    from agent.robots.sim import SimRobot
    from dialogue import ScriptedChannel, make_policy
    from knowledge import NormKB

    model, probe = model_and_probe(ratio)
    channel = ScriptedChannel(replies)
    agent = Agent(SimRobot(), channel, NormKB(), make_policy("random", seed=1), model=model,
                  config=AgentConfig(budget=0, ask_uncertain=False))
    agent.label_record = record
    report = agent.visit(Visit("05-room", features=probe))
    assert report.prediction == "a" and channel.remaining == 0
    return report.label, channel.asked, agent.label_record


def test_the_agent_keeps_the_record_and_doubts_more_once_a_label_was_taken_back() -> None:
    # a clean record: a "yes" to the guess at 0.8 D stands, no question more
    label, asked, record = agent_at(0.8, ["yes"], LabelRecord())
    assert label == "a" and not any("really" in q for q in asked)
    # the person took a label back before: the same "yes" is doubted, and asked about twice
    label, asked, record = agent_at(0.8, ["yes", "yes", "yes"], LabelRecord(4, 1))
    assert label == "a" and sum("really" in q for q in asked) == 2 and record.answers == 4 + 3
    # a "no" at the second ask takes the label back
    label, asked, record = agent_at(0.9, ["yes", "yes", "no", "c", "yes"], LabelRecord(4, 1))
    assert label == "c" and record.taken_back == 2
    # a near-thing guess's doubt taken back ("no", then "c"): the record counts it
    label, asked, record = agent_at(0.9, ["yes", "no", "c", "yes"], LabelRecord())
    assert label == "c" and record.taken_back == 1 and record.wary


def test_the_record_is_kept_in_the_state_folder_from_session_to_session(tmp_path) -> None:
    """A person known to slip stays known: session.json keeps the record; older files start clean."""
    import json

    from agent.loop import Agent, AgentConfig, Visit
    from agent.robots.sim import SimRobot
    from agent.state import StateDir
    from dialogue import ScriptedChannel, make_policy
    from knowledge import NormKB

    model, probe = model_and_probe(0.9)
    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel(["yes", "no", "c", "yes"]), NormKB(), make_policy("random", seed=1),
                      model=model, config=AgentConfig(budget=0, ask_uncertain=False), state=state)
        assert not agent.label_record.wary
        agent.visit(Visit("05-room", features=probe))  # the near-thing guess's doubt: taken back
        assert agent.label_record.taken_back == 1
    saved = json.loads((tmp_path / "s" / "session.json").read_text())
    assert saved["label_record"] == {"answers": 2, "taken_back": 1}
    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel([]), NormKB(), make_policy("random", seed=1), model=model,
                      config=AgentConfig(budget=0), state=state)
        assert agent.label_record.wary and agent.label_record.answers == 2
        saved.pop("label_record")  # a session.json of before round 38
        (tmp_path / "s" / "session.json").write_text(json.dumps(saved))
        assert state.read_progress().labels_taken_back == 0
        (tmp_path / "s" / "session.json").write_text(json.dumps({**saved, "label_record": {"answers": -1}}))
        with pytest.raises(NormbotError, match="label_record"):
            state.read_progress()

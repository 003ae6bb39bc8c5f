"""Issue 32, item 1: a name that contradicts what the robot sees is asked about once more, in
plain words, before the place is learned; the person's second answer decides."""

from __future__ import annotations

import numpy as np
import pytest

from agent.loop import Agent, AgentConfig, Visit
from agent.robots.sim import SimRobot
from dialogue import ScriptedChannel, make_policy
from dialogue.labels import doubt_text
from knowledge import NormKB
from perception.cbclpr import CBCLPR

DIM = 16
DOUBT = "This looks like the bathroom I know. Is it really the kitchen?"


def clips() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(5)
    centres = {room: rng.normal(size=DIM) * 4.0 for room in ("kitchen", "bathroom")}
    return {f"{room}{i}": centres[room] + 0.4 * rng.normal(size=(12, DIM)) for room in centres for i in range(2)}


def run(replies: list[str], **config: object) -> tuple[Agent, ScriptedChannel, CBCLPR, str]:
    c = clips()
    model = CBCLPR(extractor="synthetic", normalization="l2", seed=0, epochs=2)
    channel = ScriptedChannel(replies)
    agent = Agent(SimRobot(), channel, NormKB(), make_policy("random", seed=1), model=model,
                  config=AgentConfig(budget=0, ask_uncertain=False, **config))  # type: ignore[arg-type]
    agent.visit(Visit("01-kitchen", features=c["kitchen0"]))
    agent.visit(Visit("02-bathroom", features=c["bathroom0"]))
    third = agent.visit(Visit("03-bathroom", features=c["bathroom1"]))  # looks like the bathroom
    return agent, channel, model, str(third.label)


FIRST_TWO = ["kitchen", "yes", "bathroom", "yes"]


def test_a_wrong_name_is_doubted_and_taken_back() -> None:
    agent, channel, model, label = run(FIRST_TWO + ["no", "kitchen", "yes", "no", "bathroom", "yes"])
    assert DOUBT in channel.asked
    assert label == "bathroom" and channel.remaining == 0
    assert model.clusters_[model.classes_.index("kitchen")].counts.sum() == 12  # the kitchen stays clean
    assert [p for p, lab in model.places() if lab == "bathroom"] == ["02-bathroom", "03-bathroom"]


def test_a_person_who_insists_is_believed() -> None:
    _, channel, model, label = run(FIRST_TWO + ["no", "kitchen", "yes", "yes"])
    assert DOUBT in channel.asked and label == "kitchen" and channel.remaining == 0
    assert ("03-bathroom", "kitchen") in model.places()  # told is told: learned under the person's name


def test_a_name_that_agrees_with_the_clip_is_not_doubted_and_doubt_can_be_off() -> None:
    _, channel, _, label = run(FIRST_TWO + ["yes"])  # "I think this is a bathroom": yes
    assert label == "bathroom" and not any("really" in q for q in channel.asked)
    _, channel, _, label = run(FIRST_TWO + ["no", "kitchen", "yes"], doubt=False)
    assert label == "kitchen" and not any("really" in q for q in channel.asked)


@pytest.mark.parametrize("label,looks_like,text", [
    ("kitchen", "bathroom", DOUBT),
    ("dining_room", None, "This does not look like the dining room I know. Is it really the dining room?"),
])
def test_the_doubt_is_in_plain_words(label, looks_like, text) -> None:
    assert doubt_text(label, looks_like) == text


def test_the_doubt_of_a_near_thing_guess_says_the_robot_was_not_sure() -> None:
    # the robot guessed "dining room" itself and the person said yes: it says it was not sure,
    # not that the room does not look like the one it has just named
    assert doubt_text("dining_room", None, guess=True) == (
        "I was not sure: this looks only a little like the dining room I know. Is it really the dining room?")
    assert doubt_text("kitchen", "bathroom", guess=True) == DOUBT  # another class is nearer: as for a name


def test_a_name_corrected_away_is_learned_under_its_class() -> None:
    agent, channel, model, _ = run(FIRST_TWO + ["yes"])
    model.alias("kitchen", "bathroom")  # the person meant one room all along
    channel.replies += ["no", "Kitchen", "yes"]  # "I think this is a bathroom": no, a kitchen
    report = agent.visit(Visit("04-kitchen", features=clips()["kitchen1"]))
    assert report.label == "bathroom" and "kitchen" not in model.classes_ and channel.remaining == 0
    assert ("04-kitchen", "bathroom") in model.places()

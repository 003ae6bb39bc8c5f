"""Issue 32, target 5 at label noise 0.2: a "yes" to the robot's own guess is doubted when the
guess was a near thing (the clip within GUESS_MARGIN x D of being called new), so that a slip's
"yes" to a wrong guess at a new category's first visit can still be caught."""

from __future__ import annotations

import numpy as np

from agent.loop import AgentConfig
from perception.cbclpr import CBCLPR
from perception.model import GUESS_MARGIN
from perception.noisy import FalliblePerson

DIM = 16


def rooms(ratio: float) -> tuple[CBCLPR, np.ndarray]:
    """Two learned rooms, "a" and "b", and a clip of "a" whose distance to it is `ratio` x D (D given)."""
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=DIM) * 4.0, rng.normal(size=DIM) * 4.0
    clip_a, clip_b = a + 0.3 * rng.normal(size=(12, DIM)), b + 0.3 * rng.normal(size=(12, DIM))
    probe = a + 0.3 * rng.normal(size=(12, DIM)) + rng.normal(size=DIM) * 1.5
    d = CBCLPR(extractor="synthetic", normalization="l2", seed=0, epochs=1).learn_many(clip_a, "a").distance(probe)
    model = CBCLPR(extractor="synthetic", normalization="l2", seed=0, epochs=1, distance_threshold=d / ratio)
    model.learn_many(clip_a, "a").learn_many(clip_b, "b")
    assert model.distance(probe) == d
    return model, probe


def model_and_probe(ratio: float) -> tuple[CBCLPR, np.ndarray]:
    """`rooms`, whose clip the model takes for "a" (`ratio` <= 1)."""
    model, probe = rooms(ratio)
    assert model.predict(probe) == "a"
    return model, probe


def test_a_near_thing_guess_is_doubted_and_a_clear_one_is_not() -> None:
    near, probe = model_and_probe(0.9)  # within 0.15 D of unknown
    why = near.doubt(probe, "a", guess_margin=0.15)
    assert why is not None and why.label == "a" and 0.85 * why.threshold < why.distance < why.threshold
    assert near.doubt(probe, "a") is None  # as a name, a guess within D contradicts nothing
    clear, probe = model_and_probe(0.5)
    assert clear.doubt(probe, "a", guess_margin=0.15) is None


def scripted(person: FalliblePerson, slips: list[bool]) -> FalliblePerson:
    draws = iter(slips)
    person._slips = lambda: next(draws)  # type: ignore[method-assign]
    return person


def test_a_slips_yes_to_a_wrong_near_guess_is_caught_and_an_honest_yes_costs_one_question() -> None:
    model, probe = model_and_probe(0.9)
    # a new room ("c") guessed as "a": the person slips into "yes", then says "no" to the doubt
    person = scripted(FalliblePerson(0.2, doubt=True, guess_margin=0.15), [True, False, False])
    assert person.label(model, probe, "a", "c") == "c"
    t = person.tally
    assert (t.wrong_labels, t.caught_by_doubt, t.doubts, t.extra_questions) == (1, 1, 1, 2)
    # without the guess doubt the slip's "yes" is learned
    person = scripted(FalliblePerson(0.2, doubt=True), [True])
    assert person.label(model, probe, "a", "c") == "a" and person.tally.doubts == 0
    # an honest person: the right guess stands, at the cost of one question
    person = FalliblePerson(0.0, doubt=True, guess_margin=0.15)
    assert person.label(model, probe, "a", "a") == "a"
    t = person.tally
    assert (t.doubts, t.doubts_of_right_labels, t.extra_questions, t.wrong_labels) == (1, 1, 1, 0)


def agent_at_probe(replies: list[str], **config: object) -> tuple[str | None, list[str]]:
    """The agent at the near-thing clip of room "a", its model knowing "a" and "b"."""
    from agent.loop import Agent, AgentConfig, Visit
    from agent.robots.sim import SimRobot
    from dialogue import ScriptedChannel, make_policy
    from knowledge import NormKB

    model, probe = model_and_probe(0.9)
    channel = ScriptedChannel(replies)
    agent = Agent(SimRobot(), channel, NormKB(), make_policy("random", seed=1), model=model,
                  config=AgentConfig(budget=0, ask_uncertain=False, **config))  # type: ignore[arg-type]
    report = agent.visit(Visit("05-room", features=probe))
    assert report.prediction == "a" and channel.remaining == 0
    return report.label, channel.asked


def test_the_agent_doubts_a_yes_to_a_near_thing_guess_by_default() -> None:
    # the default AgentConfig (`normbot run` without --guess-margin): a slip's "yes" to the guess is
    # asked about once more and taken back ("no", then the place's real name, confirmed)
    assert AgentConfig().guess_margin == GUESS_MARGIN > 0
    label, asked = agent_at_probe(["yes", "no", "c", "yes"])
    assert label == "c" and "I was not sure: this looks only a little like the a I know. Is it really the a?" in asked
    # an honest "yes" stands, at the cost of the one question
    label, asked = agent_at_probe(["yes", "yes"])
    assert label == "a" and sum("really" in q for q in asked) == 1
    # turned off (`--guess-margin 0`): the "yes" is taken as it is, no question more
    for off in (0.0, None):
        label, asked = agent_at_probe(["yes"], guess_margin=off)
        assert label == "a" and not any("really" in q for q in asked)


def test_normbot_run_asks_the_guess_doubt_unless_told_0(tmp_path, monkeypatch) -> None:
    import agent.factory
    from agent.cli import main
    from normbot.errors import NormbotError

    seen: list[object] = []

    def stop(options: object) -> None:
        seen.append(options.config.guess_margin)  # type: ignore[attr-defined]
        raise NormbotError("stopped before the robot is made")

    monkeypatch.setattr(agent.factory, "build_agent", stop)
    for extra in ([], ["--guess-margin", "0"], ["--guess-margin", "0.3"]):
        assert main(["run", "--robot", "sim", "--state", str(tmp_path / "s"), *extra]) != 0
    assert seen == [GUESS_MARGIN, 0.0, 0.3]


def test_the_guess_margin_options_are_checked_before_any_work(tmp_path, capsys) -> None:
    from agent.cli import main

    assert main(["run", "--robot", "sim", "--images", str(tmp_path), "--guess-margin", "1.5"]) == 2
    assert "--guess-margin must be within [0, 1)" in capsys.readouterr().err
    assert main(["eval", "scenes", str(tmp_path), "--guess-margin", "0.15"]) == 2
    assert "--guess-margin goes with --label-noise" in capsys.readouterr().err

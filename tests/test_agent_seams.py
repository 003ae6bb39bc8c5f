"""The agent's seams: its parts are Protocols, optional abilities are resolved when it is built,
the simulated human is briefed by the scenario runner (not the loop), a place's policy is given to
its visit, and every save of a visit is named."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from agent.behaviour import parse_behaviour
from agent.loop import Agent, AgentConfig, Visit
from agent.robots.sim import SimRobot
from agent.session import Session, tour_places
from agent.state import StateDir
from dialogue import OracleChannel, Question, ScriptedChannel, ScriptedPolicy, TruthTable, make_policy
from dialogue.channels import AsksAbout, KnowsScene, TakesVoice
from knowledge import NormKB
from normbot.errors import DialogueError
from perception.looking import UNKNOWN, ClipEvidence
from perception.model import SceneModel


class PlainChannel:
    """A channel with only the two methods a Channel must have: no ask_about, no set_voice."""

    def __init__(self, replies: list[str]) -> None:
        self.replies, self.said, self.asked = list(replies), [], []

    def say(self, text: str) -> None:
        self.said.append(text)

    def ask(self, text: str) -> str:
        self.asked.append(text)
        return self.replies.pop(0)


def test_a_channel_without_optional_abilities_runs_a_place() -> None:
    channel = PlainChannel(["yes", "no"])
    assert not isinstance(channel, AsksAbout) and not isinstance(channel, TakesVoice)
    agent = Agent(SimRobot(), channel, NormKB(), ScriptedPolicy([("walk", "P"), ("talkLoudly", "P")]))
    assert agent.voice is None
    report = agent.visit(Visit("hall-1", label="hall", behaviour=parse_behaviour([{"walk": [1, 0, 0]}])))
    assert [a for _, a in report.questions] == [True, False] and len(channel.asked) == 2
    assert report.decisions["walk"].permitted and not report.decisions["talkLoudly"].permitted
    assert [o.executed for o in report.outcomes] == [True]


def test_a_voiced_channel_is_handed_the_places_volume_once_when_the_agent_is_built() -> None:
    class Voiced(ScriptedChannel):
        def __init__(self, replies: list[str]) -> None:
            super().__init__(replies)
            self.voices: list[Any] = []

        def set_voice(self, volume: Any) -> None:
            self.voices.append(volume)

    channel = Voiced(["yes"])
    agent = Agent(SimRobot(), channel, NormKB(), ScriptedPolicy([("talkLoudly", "P")]))
    assert agent.voice is channel and channel.voices == [agent.speech_volume]
    agent.visit(Visit("kitchen-1", label="kitchen"))
    assert len(channel.voices) == 1  # not handed again per place
    from agent.robots.base import LOUD_VOLUME

    assert channel.voices[0]() == LOUD_VOLUME  # talking loudly was allowed at the place believed


def test_the_loop_never_briefs_the_simulated_human_the_scenario_runner_does(tmp_path) -> None:
    truth = TruthTable({"kitchen": {"walk": {"P": True}}})
    oracle = OracleChannel(truth)
    assert isinstance(oracle, KnowsScene)
    agent = Agent(SimRobot(), oracle, NormKB(), ScriptedPolicy([("walk", "P")]))
    # a place with a truth but no label: the oracle must name it, and only the runner tells it
    visit = Visit("k-1", belief={UNKNOWN: 1.0}, truth="kitchen")
    with pytest.raises(DialogueError, match="true scene is not set"):
        agent.visit(visit)
    oracle.set_scene("kitchen")  # what the scenario runner does before each place
    assert agent.visit(Visit("k-2", belief={UNKNOWN: 1.0}, truth="kitchen")).label == "kitchen"


def test_a_places_policy_is_given_to_its_visit_and_the_agents_own_is_kept() -> None:
    own = ScriptedPolicy([("listen", "P")])
    agent = Agent(SimRobot(), ScriptedChannel(["yes", "yes", "yes"]), NormKB(), own, config=AgentConfig(ask_uncertain=False))
    first = agent.visit(Visit("a-1", label="office"), policy=ScriptedPolicy([("walk", "P"), ("watch", "P")]))
    assert [q.action for q, _ in first.questions] == ["walk", "watch"]
    second = agent.visit(Visit("a-2", label="office"))
    assert agent.policy is own and [q.action for q, _ in second.questions] == ["listen"]


class NearestMean:
    """A scene model of a few lines (one mean per category), to show what the SceneModel Protocol
    asks of a model: the agent needs nothing else."""

    def __init__(self) -> None:
        self.means: dict[str, np.ndarray] = {}
        self.saved: list[str] = []

    @property
    def is_fitted(self) -> bool:
        return bool(self.means)

    def evidence(self, X: Any) -> ClipEvidence:
        m = np.asarray(X).mean(axis=0)
        if not self.means:
            return ClipEvidence(UNKNOWN, float("inf"), 1.0, float("inf"), {UNKNOWN: 1.0})
        label, d = min(((c, float(np.linalg.norm(m - v))) for c, v in self.means.items()), key=lambda t: t[1])
        return ClipEvidence(label if d < 1.0 else UNKNOWN, d, 1.0, float("inf"), {label if d < 1.0 else UNKNOWN: 1.0})

    def learn_many(self, X: Any, label: Any) -> "NearestMean":
        self.means[str(label)] = np.asarray(X).mean(axis=0)
        return self

    def save(self, path: str) -> None:
        self.saved.append(str(path))


def test_any_scene_model_of_the_protocol_learns_places_and_is_saved_when_it_learned(tmp_path) -> None:
    from perception.cbclpr import CBCLPR

    assert isinstance(CBCLPR(), SceneModel)
    model = NearestMean()
    assert isinstance(model, SceneModel)
    rng = np.random.default_rng(0)
    kitchen, office = np.zeros(8, np.float32), np.full(8, 5.0, np.float32)
    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel(["kitchen", "yes", "office", "yes", "yes"]), NormKB(),
                      ScriptedPolicy([]), model=model, state=state)
        first = agent.visit(Visit("p-1", features=kitchen + 0.01 * rng.normal(size=(4, 8))))
        second = agent.visit(Visit("p-2", features=office + 0.01 * rng.normal(size=(4, 8))))
        third = agent.visit(Visit("p-3", features=kitchen + 0.01 * rng.normal(size=(4, 8))))
    assert (first.prediction, second.prediction, third.prediction) == (UNKNOWN, UNKNOWN, "kitchen")
    assert [r.label for r in (first, second, third)] == ["kitchen", "office", "kitchen"]
    # written once per place learned (at its "learned" save), never at the other saves
    assert len(model.saved) == 3


def test_every_save_of_a_visit_is_named_where_it_fails(tmp_path) -> None:
    assert Agent.SAVES == ("learned", "decided", "visited", "stopped")
    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel(["yes"]), NormKB(), ScriptedPolicy([("walk", "P")]), state=state)
        written: list[Any] = []
        real = state.mark_done

        def mark_done(done: list[str], in_progress: Any = None, **kw: Any) -> None:
            written.append((list(done), None if in_progress is None else in_progress["id"]))
            if len(written) == 2:
                raise OSError("disk full")
            real(done, in_progress, **kw)

        state.mark_done = mark_done  # type: ignore[method-assign]
        with pytest.raises(OSError) as caught:
            agent.visit(Visit("k-1", label="kitchen"))
        assert any("'decided'" in note and "k-1" in note for note in caught.value.__notes__)
        # the first save of the place came after its label: the place was then under way
        assert written[0] == ([], "k-1")
    saved = json.loads((tmp_path / "s" / "session.json").read_text())
    assert saved["in_progress"]["id"] == "k-1" and saved["done"] == []


def test_a_visit_saves_once_per_step(tmp_path) -> None:
    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel(["yes"]), NormKB(), ScriptedPolicy([("walk", "P")]), state=state)
        progress: list[Any] = []
        real = state.mark_done
        state.mark_done = lambda done, in_progress=None, **kw: (  # type: ignore[method-assign]
            progress.append((list(done), in_progress and in_progress["id"])), real(done, in_progress, **kw))
        agent.visit(Visit("k-1", label="kitchen"))
        assert progress == [([], "k-1"), ([], "k-1"), (["k-1"], None)]  # learned, decided, visited
        agent.stop()
        assert progress[-1] == (["k-1"], None) and len(progress) == 4  # stopped


def test_a_resumed_place_is_not_seen_again_and_its_earlier_questions_count(tmp_path) -> None:
    replies: list[Any] = ["yes", KeyboardInterrupt()]
    from dialogue import SessionEnded

    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel(replies), NormKB(), make_policy("random", seed=2),
                      config=AgentConfig(budget=3, ask_uncertain=False), state=state)
        stopped = Session(agent).run(tour_places([Visit("k-1", label="kitchen")]))
        assert isinstance(stopped.error, SessionEnded)
    with StateDir(tmp_path / "s") as state:
        kb = state.load_kb("paper")
        channel = ScriptedChannel(["no", "no"])
        again = Agent(SimRobot(), channel, kb, make_policy("random", seed=2),
                      config=AgentConfig(budget=3, ask_uncertain=False), state=state)
        report = again.visit(Visit("k-1", belief={"office": 1.0}))  # its belief is not used: resumed
    assert report.label == "kitchen" and len(report.questions) == 2
    events = [json.loads(line)["event"] for line in (tmp_path / "s" / "events.jsonl").read_text().splitlines()]
    assert "resumed" in events and events.count("perceived") == 0
    asked = [(e.action, e.operator) for e in kb.read.evidence if e.location == "k-1"]
    assert len(asked) == len(set(asked)) == 3
    assert all(isinstance(q, Question) for q, _ in report.questions)

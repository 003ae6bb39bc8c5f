"""docs/architecture.md's "How to add ..." tried: a toy robot, channel, combination rule and scene
model, each added the way the section says (a class of the Protocol, one line in the registry),
then checked by the conformance suite's own test for its kind and used where the agent uses one.

The registries are plain dicts, so a test adds its toy with `monkeypatch.setitem` and nothing
outlives it."""

from __future__ import annotations

import math
from pathlib import Path
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Iterator

import numpy as np
import pytest

import test_conformance as conformance
from agent.loop import Agent, Visit
from agent.reasoner import Status, decide
from agent.robots import ROBOTS, Robot, make_robot
from agent.robots.config import ROBOT_OPTIONS, RobotOptions, robot_options
from agent.state import StateDir
from dialogue import CHANNELS, Question, ScriptedPolicy, make_channel, parse_reply
from dialogue.answers import Reply
from dialogue.channels import Channel, ask_via
from knowledge import RULES, Interval, NormKB, make_rule
from knowledge import reliability as rel
from knowledge.rules import FoldingRule
from perception.looking import UNKNOWN, ClipEvidence
from perception.model import SceneModel
from perception.types import Frame


# -- a robot --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ToyOptions(RobotOptions):
    """The toy robot's options (agent/robots/config.py: one dataclass per robot kind)."""

    kind: ClassVar[str] = "toy"
    grey: int = 128


def make_toy(options: ToyOptions | None = None, **values: Any) -> "ToyRobot":
    """The toy's factory, as agent/robots/__init__.py's `_sim` and `_pepper` are."""
    o = robot_options("toy", options, **values)
    assert isinstance(o, ToyOptions)
    return ToyRobot(o.grey)


class ToyRobot:
    """A robot whose camera sees one grey picture, and whose moves and words are only logged."""

    name = "toy"

    def __init__(self, grey: int = 128) -> None:  # hyper-parameters only: nothing connects here
        self.grey, self.actions_log, self.location, self.t = grey, [], None, 0.0

    def setup(self) -> None:
        self.actions_log.append({"action": "setup"})

    def arrive(self, location: str) -> None:
        self.location = location
        self.actions_log.append({"action": "arrive", "location": location})

    def _frames(self, duration_s: float, fps: float, on_frame: Callable[[Frame], None] | None = None) -> list[Frame]:
        frames = []
        for i in range(max(1, int(duration_s * fps))):
            frame = Frame(np.full((48, 64, 3), self.grey, np.uint8), self.t + i / fps)
            frames.append(frame)
            if on_frame is not None:
                on_frame(frame)
        self.t += duration_s
        return frames

    def capture(self, duration_s: float, fps: float, on_frame: Callable[[Frame], None] | None = None) -> list[Frame]:
        return self._frames(duration_s, fps, on_frame)

    def look_again(self, duration_s: float, fps: float, turn: bool = True) -> list[Frame]:
        return self._frames(duration_s, fps)

    def say(self, text: str, volume: float | None = None) -> None:
        self.actions_log.append({"action": "say", "text": text, "volume": volume})

    def listen(self, duration_s: float) -> str | None:
        self.actions_log.append({"action": "listen", "duration_s": duration_s})
        return None

    def watch(self, duration_s: float) -> list[Frame]:
        return self._frames(duration_s, 2.0)

    def walk(self, x: float, y: float, theta: float = 0.0) -> bool:
        self.actions_log.append({"action": "walk", "x": x, "y": y, "theta": theta, "done": True})
        return True

    def close(self) -> None:
        if not self.actions_log or self.actions_log[-1] != {"action": "close"}:
            self.actions_log.append({"action": "close"})


def test_how_to_add_a_robot(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(ROBOT_OPTIONS, "toy", ToyOptions)  # agent/robots/config.py: ROBOT_OPTIONS
    monkeypatch.setitem(ROBOTS, "toy", make_toy)  # agent/robots/__init__.py: ROBOTS["toy"] = ...

    def cases(tmp_path: Path) -> Iterator[Robot]:
        yield ROBOTS["toy"]()

    monkeypatch.setitem(conformance.ROBOT_CASES, "toy", cases)  # tests/test_conformance.py
    conformance.test_robot_conformance("toy", tmp_path)
    robot = make_robot("toy", grey=10)  # what `--robot toy` builds (agent/factory.py)
    assert isinstance(robot, ToyRobot) and isinstance(robot, Robot) and robot.grey == 10
    assert make_robot("toy", ToyOptions(grey=3)).grey == 3  # or from its options dataclass


# -- a channel ------------------------------------------------------------------------------------
class AlwaysYes:
    """A channel whose human says yes to everything (what a scripted demo might use)."""

    def __init__(self) -> None:
        self.said: list[str] = []
        self.asked: list[str] = []

    def say(self, text: str) -> None:
        self.said.append(text)

    def ask(self, text: str) -> str:
        self.asked.append(text)
        return "yes"


def test_how_to_add_a_channel(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(CHANNELS, "always_yes", AlwaysYes)  # dialogue/channels.py: CHANNELS

    def cases(tmp_path: Path) -> Iterator[tuple[Channel, Callable[[], list[str]]]]:
        channel = CHANNELS["always_yes"]()
        yield channel, lambda: channel.said + channel.asked

    monkeypatch.setitem(conformance.CHANNEL_CASES, "always_yes", cases)
    conformance.test_channel_conformance("always_yes", tmp_path)
    channel = make_channel("always_yes")
    question = Question("library", "talkLoudly", "P")
    assert parse_reply(ask_via(channel, question.text, about=question)) is Reply.YES
    assert channel.asked == ["Am I allowed to talk loudly here?"]


# -- a combination rule ---------------------------------------------------------------------------
class HalfTrustRule(FoldingRule):
    """Dempster's rule over answers each taken at half its source's reliability: a rule that needs
    twice the agreement before it believes anything."""

    name = "half_trust"

    def __init__(self, reliability: float = 0.8) -> None:
        if not 0.0 <= reliability <= 1.0:
            raise ValueError(f"half_trust rule reliability must be in [0, 1], got {reliability}")
        self.reliability = float(reliability)

    def update(self, current: Interval | None, answer: bool, reliability: float | None) -> Interval:
        r = self.reliability if reliability is None else reliability
        support = Interval.simple_support(answer, r / 2)
        return support if current is None else rel.combine(current, support)

    def combine(self, current: Interval | None, given: Interval) -> Interval:
        return given if current is None else rel.combine(current, given)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "reliability": self.reliability}


def test_how_to_add_a_rule(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(RULES, "half_trust", HalfTrustRule)  # knowledge/rules.py: RULES
    conformance.test_rule_conformance("half_trust")
    kb = NormKB("half_trust")
    for _ in range(2):
        kb.add_answer("library", "walk", "P", True)
    # two answers at reliability 0.8 / 2: Bel(P) = 1 - 0.6 * 0.6 = 0.64, by hand
    assert kb.read.interval("library", "walk", "P").isclose((0.64, 1.0), 1e-9)
    assert decide(kb, {"library": 1.0})["walk"].status is Status.ALLOWED  # 0.64 >= allow_bel 0.6
    path = tmp_path / "kb.yaml"
    kb.save(path)  # the rule and its parameters are saved with the KB, and read back by name
    again = NormKB.load(path)
    assert again.rule.to_dict() == {"name": "half_trust", "reliability": 0.8}
    assert again.read.interval("library", "walk", "P").isclose((0.64, 1.0), 1e-9)
    assert make_rule({"name": "half_trust", "reliability": 0.5}).reliability == 0.5


# -- a scene model --------------------------------------------------------------------------------
class NearestMean:
    """A scene model that keeps each category's mean feature vector; a clip nearer than `radius`
    to one of them is that category, else unknown."""

    def __init__(self, radius: float = 1.0) -> None:
        self.radius, self.means_ = float(radius), {}
        self.saved: list[str] = []

    @property
    def is_fitted(self) -> bool:
        return bool(self.means_)

    def evidence(self, X: Any) -> ClipEvidence:
        if not self.means_:
            return ClipEvidence(UNKNOWN, math.inf, self.radius, math.inf, {UNKNOWN: 1.0})
        m = np.asarray(X, np.float64).mean(axis=0)
        near = sorted((float(np.linalg.norm(m - v)), c) for c, v in self.means_.items())
        d, label = near[0]
        said = label if d < self.radius else UNKNOWN
        return ClipEvidence(said, d, self.radius, near[1][0] if len(near) > 1 else math.inf, {said: 1.0})

    def learn_many(self, X: Any, label: Any) -> "NearestMean":
        self.means_[str(label)] = np.asarray(X, np.float64).mean(axis=0)
        return self

    def save(self, path: str) -> None:
        np.savez(path, **{c: v for c, v in self.means_.items()})
        self.saved.append(str(path))


def test_how_to_add_a_scene_model(tmp_path: Path) -> None:
    model = NearestMean()
    assert isinstance(model, SceneModel)
    rng = np.random.default_rng(0)
    kitchen, office = np.zeros(8), np.full(8, 5.0)
    # the agent takes any SceneModel (`model=`; agent/factory.py builds CBCL-PR there)
    from agent.robots.sim import SimRobot
    from dialogue import ScriptedChannel

    with StateDir(tmp_path / "s") as state:
        agent = Agent(SimRobot(), ScriptedChannel(["kitchen", "yes", "office", "yes", "yes"]), NormKB(),
                      ScriptedPolicy([]), model=model, state=state)
        seen = [agent.visit(Visit(f"p-{i}", features=m + 0.01 * rng.normal(size=(4, 8))))
                for i, m in enumerate((kitchen, office, kitchen))]
    assert [r.prediction for r in seen] == [UNKNOWN, UNKNOWN, "kitchen"]  # known the second time
    assert [r.label for r in seen] == ["kitchen", "office", "kitchen"]
    assert model.saved and set(np.load(model.saved[-1]).files) == {"kitchen", "office"}

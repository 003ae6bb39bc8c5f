"""The behaviour loop on the simulated robot: order of steps, saving, resume, a stopped session."""

import json

import pytest

from agent.behaviour import parse_behaviour
from agent.loop import Agent, AgentConfig, Visit
from agent.robots.sim import SimRobot
from agent.session import Session, tour_places
from agent.state import StateDir
from dialogue import ScriptedChannel, SessionEnded, make_policy
from knowledge import NormKB
from normbot.errors import ScenarioError


def make_agent(tmp_path, replies, **config):
    state = StateDir(tmp_path / "state")
    kb = NormKB.load(state.kb) if state.kb.exists() else NormKB()
    robot = SimRobot()
    channel = ScriptedChannel(replies)
    agent = Agent(robot, channel, kb, make_policy("random", seed=1), config=AgentConfig(**config), state=state)
    return agent, robot, channel, state


BEHAVIOUR = parse_behaviour([{"speak": "Hello there"}, {"walk": [1, 0, 0]}, {"listen": 1}])


@pytest.mark.parametrize("replies,executed,robot_did", [
    (["yes", "no", "yes"], ["talkQuietly", "listen"], ["say", "listen"]),  # walking forbidden
    (["no", "yes", "no"], ["beQuiet", "walk"], ["walk"]),  # no speech permitted: it keeps quiet
])
def test_a_location_asks_decides_executes_only_what_is_permitted_and_saves(tmp_path, replies, executed, robot_did):
    from dialogue import ScriptedPolicy

    agent, robot, channel, state = make_agent(tmp_path, replies, ask_uncertain=False)
    agent.policy = ScriptedPolicy([("talkQuietly", "P"), ("walk", "P"), ("listen", "P")])
    report = agent.visit(Visit("library-1", label="library", behaviour=BEHAVIOUR))
    assert len(report.questions) == 3 and all(q.operator == "P" for q, _ in report.questions)
    for o in report.outcomes:
        assert o.executed == report.decisions[o.action].permitted
    assert [o.action for o in report.outcomes if o.executed] == executed
    assert [e["action"] for e in robot.actions_log] == robot_did
    saved = NormKB.load(state.kb)
    assert saved.read.table() == agent.kb.read.table()
    assert json.loads(state.session.read_text())["done"] == ["library-1"]
    events = [json.loads(line)["event"] for line in state.events.read_text().splitlines()]
    assert events[:2] == ["location", "label"] and "decisions" in events
    turns = [json.loads(line) for line in state.transcript.read_text().splitlines()]
    assert sum(t.get("speaker") == "human" for t in turns) == 3


def test_uncertain_planned_actions_are_asked_while_budget_lasts(tmp_path):
    agent, robot, channel, _ = make_agent(tmp_path, ["yes", "yes", "yes", "yes"], budget=4)
    agent.policy = make_policy("uncertainty")
    behaviour = parse_behaviour([{"walk": [1, 0, 0]}])
    report = agent.visit(Visit("office-1", label="office", behaviour=behaviour))
    assert any(q.action == "walk" for q, _ in report.questions)  # planned actions weigh more
    assert report.decisions["walk"].permitted and [e for e in robot.actions_log if e["action"] == "walk"]


def walk_only(kb, context, asked, planned=()):
    from dialogue import Question

    return None if asked else Question(context, "walk", "P")


@pytest.mark.parametrize("quiet_speech_allowed", [True, False])
def test_blocked_actions_are_said_and_logged(tmp_path, quiet_speech_allowed):
    agent, robot, channel, state = make_agent(tmp_path, ["no"], budget=1)
    notices: list[str] = []
    agent.notify = notices.append
    if quiet_speech_allowed:
        agent.kb.add_answer("library", "talkQuietly", "P", True)
    agent.policy = type("WalkOnly", (), {"name": "walk-only", "next_question": staticmethod(walk_only)})()
    report = agent.visit(Visit("library-1", label="library", behaviour=parse_behaviour([{"walk": [1, 0, 0]}])))
    assert not report.outcomes[0].executed
    said = any("I will not walk around here" in s for s in channel.said)
    assert said is quiet_speech_allowed  # spoken only where some speech is permitted
    assert any("I will not walk around here" in n for n in notices) is not quiet_speech_allowed
    events = [json.loads(line) for line in state.events.read_text().splitlines()]
    assert any(e["event"] == "blocked" and e["action"] == "walk" for e in events)


def test_a_stopped_session_saves_and_resumes(tmp_path):
    tour = [Visit(f"room-{i}", label=c) for i, c in enumerate(["kitchen", "office", "library"])]
    agent, _, _, state = make_agent(tmp_path, ["yes"] * 3 + ["no", KeyboardInterrupt()], ask_uncertain=False)
    stopped = Session(agent).run(tour_places(tour))
    assert stopped.outcome == "interrupted" and isinstance(stopped.error, SessionEnded)
    assert json.loads(state.session.read_text())["done"] == ["room-0"]
    kb = NormKB.load(state.kb)
    assert len([e for e in kb.read.evidence if e.context == "office"]) == 1  # the answer before Ctrl-C is kept
    again, _, channel, _ = make_agent(tmp_path, ["yes"] * 5, ask_uncertain=False)
    reports = Session(again).run(tour_places(tour)).reports
    assert [r.id for r in reports] == ["room-1", "room-2"]  # room-0 is not visited twice
    assert len(reports[0].questions) == 2  # room-1 had used 1 of its 3 questions before the stop
    assert json.loads(state.session.read_text()) == {"schema_version": 1, "done": ["room-0", "room-1", "room-2"],
                                                     "places": 3, "in_progress": None}
    kb = NormKB.load(state.kb)
    assert len(kb) == 3 + 1 + 2 + 3 and channel.remaining == 0
    office = [(e.action, e.location) for e in kb.read.evidence if e.context == "office"]
    assert len({a for a, _ in office}) == 3  # no norm asked twice at one location


def test_bad_behaviour_is_a_clear_error():
    with pytest.raises(ScenarioError, match="unknown step 'dance'"):
        parse_behaviour([{"dance": 1}])
    with pytest.raises(ScenarioError, match="walk.*bad argument"):
        parse_behaviour([{"walk": ["far"]}])

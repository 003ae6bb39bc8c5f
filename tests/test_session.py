"""The session runner (agent/session.py) on fakes: what is skipped, how each way of stopping is
named, that the robot is always given back, and what the listeners hear, in order."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from agent.loop import Agent, AgentConfig, Visit, VisitReport
from agent.robots.sim import SimRobot
from agent.session import Place, Session, SessionListener, SessionResult, live_places, tour_places
from agent.state import Progress, StateDir
from dialogue import ScriptedChannel, ScriptedPolicy, SessionEnded
from knowledge import NormKB
from normbot.errors import (NormbotError, PerceptionError, RobotConnectionError, RobotError, SessionInterrupted,
                            Terminated)


class FakeRobot:
    name = "fake"

    def __init__(self) -> None:
        self.closed = 0
        self.actions_log: list[dict[str, Any]] = []

    def close(self) -> None:
        self.closed += 1


class FakeAgent:
    """What a Session drives: visit, done, stop, robot. `fail` maps a place id to what its visit
    raises."""

    def __init__(self, done: list[str] = (), fail: dict[str, BaseException] | None = None) -> None:
        self.robot = FakeRobot()
        self.progress = Progress(list(done))
        self.fail = fail or {}
        self.visited: list[str] = []
        self.stopped: list[bool] = []

    @property
    def done(self) -> list[str]:
        return self.progress.done

    def visit(self, visit: Visit, *, policy: Any = None, listener: Any = None) -> VisitReport:
        if visit.id in self.fail:
            raise self.fail[visit.id]
        self.visited.append(visit.id)
        self.progress.finish(visit.id)
        return VisitReport(visit.id)

    def stop(self, close_events: bool = False) -> None:
        self.stopped.append(close_events)


class Recorder(SessionListener):
    def __init__(self) -> None:
        self.heard: list[tuple[str, Any]] = []

    def started(self, agent: Any) -> None:
        self.heard.append(("started", None))

    def place_started(self, place: Place) -> None:
        self.heard.append(("place_started", place.id))

    def perceived(self, report: VisitReport) -> None:
        self.heard.append(("perceived", report.id))

    def decided(self, report: VisitReport) -> None:
        self.heard.append(("decided", report.id))

    def place_done(self, place: Place, report: VisitReport) -> None:
        self.heard.append(("place_done", report.id))

    def stopping(self, outcome: str, error: BaseException | None) -> None:
        self.heard.append(("stopping", outcome))

    def ended(self, result: SessionResult) -> None:
        self.heard.append(("ended", result.outcome))


def places(*ids: str) -> list[Place]:
    return [Place(Visit(i)) for i in ids]


def test_places_done_before_are_skipped() -> None:
    agent = FakeAgent(done=["a"])
    result = Session(agent).run(places("a", "b"))  # type: ignore[arg-type]
    assert agent.visited == ["b"] and result.skipped == ["a"] and [r.id for r in result.reports] == ["b"]
    assert result.outcome == "finished" and result.error is None


@pytest.mark.parametrize("raised, outcome", [
    (KeyboardInterrupt(), "interrupted"), (Terminated(), "interrupted"), (SessionInterrupted("ctrl-c"), "interrupted"),
    (EOFError(), "ended"), (SessionEnded("the person left"), "ended"),
    (RobotConnectionError("link lost"), "lost")])
def test_each_way_of_stopping_is_one_outcome_saved_and_the_robot_given_back(raised, outcome) -> None:
    agent, heard = FakeAgent(fail={"b": raised}), Recorder()
    result = Session(agent, [heard]).run(places("a", "b", "c"))  # type: ignore[arg-type]
    assert result.outcome == outcome and result.error is raised
    assert agent.visited == ["a"] and [r.id for r in result.reports] == ["a"]
    assert agent.stopped == [True] and agent.robot.closed == 1  # saved, events closed, robot given back
    assert heard.heard[-2:] == [("stopping", outcome), ("ended", outcome)]


def test_any_other_error_is_raised_after_the_session_is_stopped_and_the_page_told_failed() -> None:
    agent, heard = FakeAgent(fail={"a": NormbotError("broken")}), Recorder()
    with pytest.raises(NormbotError, match="broken"):
        Session(agent, [heard]).run(places("a"))  # type: ignore[arg-type]
    assert agent.stopped == [True] and agent.robot.closed == 1
    assert heard.heard[-2:] == [("stopping", "failed"), ("ended", "failed")]


def test_the_robot_is_given_back_even_when_the_save_fails() -> None:
    agent = FakeAgent()

    def broken_stop(close_events: bool = False) -> None:
        raise OSError("disk full")

    agent.stop = broken_stop  # type: ignore[method-assign]
    with pytest.raises(OSError):
        Session(agent).run(places("a"))  # type: ignore[arg-type]
    assert agent.robot.closed == 1


def test_a_session_need_not_keep_its_reports() -> None:
    agent, heard = FakeAgent(), Recorder()
    result = Session(agent, [heard]).run(places("a", "b"), keep_reports=False)  # type: ignore[arg-type]
    assert result.reports == [] and agent.visited == ["a", "b"]
    assert [e for e in heard.heard if e[0] == "place_done"] == [("place_done", "a"), ("place_done", "b")]


def test_a_live_session_that_runs_out_of_places_ended() -> None:
    assert Session(FakeAgent()).run(places("a"), end="ended").outcome == "ended"  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        Session(FakeAgent()).run(places("a"), end="done")  # type: ignore[arg-type]


def test_the_listeners_hear_every_event_in_order_from_a_real_agent(tmp_path) -> None:
    from perception import CBCLPR

    with StateDir(tmp_path / "s") as state:
        robot = SimRobot()
        agent = Agent(robot, ScriptedChannel(["kitchen", "yes", "yes", "no"]), NormKB(), ScriptedPolicy([("walk", "P")]),
                      model=CBCLPR(extractor="test"), config=AgentConfig(budget=1, ask_uncertain=False), state=state)
        first, second = Recorder(), Recorder()
        clip = np.random.default_rng(0).normal(size=(4, 8)).astype(np.float32)
        result = Session(agent, [first, second]).run(
            tour_places([Visit("k-1", features=clip), Visit("k-2", label="kitchen")]))
    assert result.outcome == "finished"
    assert first.heard == second.heard == [
        ("started", None),
        ("place_started", "k-1"), ("perceived", "k-1"), ("decided", "k-1"), ("place_done", "k-1"),
        ("place_started", "k-2"), ("decided", "k-2"), ("place_done", "k-2"),  # a given label: nothing perceived
        ("stopping", "finished"), ("ended", "finished")]
    assert robot.actions_log[-1]["action"] == "close"


def test_a_place_with_frames_is_shown_to_a_robot_that_shows_scenes_and_refused_by_one_that_cannot() -> None:
    class Shows(FakeRobot):
        def __init__(self) -> None:
            super().__init__()
            self.shown: list[Any] = []

        def show(self, source: Any) -> None:
            self.shown.append(source)

    agent = FakeAgent()
    agent.robot = Shows()
    Session(agent).run([Place(Visit("a"), source="frames-a")])  # type: ignore[arg-type]
    assert agent.robot.shown == ["frames-a"]
    taken = FakeAgent()  # a robot that is taken to its places (Pepper)
    with pytest.raises(RobotError, match="cannot be shown"):
        Session(taken).run([Place(Visit("a"), source="frames-a")])  # type: ignore[arg-type]
    assert taken.robot.closed == 1


def test_live_places_ask_for_each_and_ask_again_after_a_folder_that_cannot_be_read(capsys) -> None:
    lines = iter(["bad", "good", ""])

    def source(where: str) -> str:
        if where == "bad":
            raise PerceptionError("bad: no such folder")
        return f"frames of {where}"

    got = list(live_places(lambda prompt: next(lines), 4, [], source=source))
    assert [(p.id, p.where, p.source) for p in got] == [("loc-5", "good", "frames of good")]
    assert "bad: no such folder; try again" in capsys.readouterr().err


def test_live_places_of_a_robot_taken_there_end_at_q_and_a_pipe_starts_where_it_stands() -> None:
    lines = iter(["", "q"])
    prompts: list[str] = []

    def read(prompt: str) -> str:
        prompts.append(prompt)
        return next(lines)

    got = list(live_places(read, 0, [], piped=True))
    assert [p.id for p in got] == ["loc-1", "loc-2"] and len(prompts) == 2  # the first place took no prompt
    assert all(p.source is None for p in got)

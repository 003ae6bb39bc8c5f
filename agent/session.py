"""The session runner: one tour of places, however it is fed and however it ends.

    Session(agent, listeners).run(places) -> SessionResult

`places` is any iterable of `Place`s, read one at a time (a generator may ask the person for
the next place, a photo tour lists its folders, a scenario its locations). For each place the
runner skips what an earlier run with the same state folder did, puts a robot that is shown
its scenes (the simulated one) in front of the place's frames, tells the listeners, and has
the agent visit it. Whatever ends the tour is mapped to an outcome here, and only here:

    finished     every place of a tour was visited (`end="ended"`: a live session was ended)
    ended        end of input (EOFError), or the person ended it (dialogue.SessionEnded)
    interrupted  Ctrl-C, SIGTERM (normbot.errors.Terminated), a SessionInterrupted
    lost         the robot's connection was lost (RobotConnectionError)
    failed       anything else: it is raised again once the session is stopped

However it ends, like py_trees' `terminate`, the session is stopped: the listeners hear that it
is stopping, the agent saves what was learned and gives the state folder back
(`Agent.stop`), the listeners hear how it ended, then the robot is given back (`close`).

Listeners (`SessionListener`) are the terminal printer, the page (agent.webview.WebView), a
scenario's simulated human and checks, the demo's learning curve: each subclasses
`SessionListener` and overrides the events it needs (the others do nothing).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Protocol, Sequence, TextIO, runtime_checkable

from dialogue import SessionEnded
from dialogue.policies import QuestionPolicy
from normbot.errors import RobotConnectionError, RobotError, SessionInterrupted

from .loop import Agent, Visit, VisitReport

#: How a session ended (agent.webview.WebView.finish words each on the page).
OUTCOMES = ("finished", "ended", "interrupted", "lost", "failed")


@dataclass
class Place:
    """One place of a tour: what the agent visits, and what its source knows of it.

    `where`: the folder or video it was shown from ("" for none); `source`: the frames a robot
    that is shown its scenes (`ShowsScenes`, the simulated one) is put in front of, None for a
    robot that is taken there; `policy`: this place's own questions (a scenario's), None for the
    agent's policy; `data`: the source's own record of the place (a scenario's `Location`)."""

    visit: Visit
    where: str = ""
    source: Any = None
    policy: QuestionPolicy | None = None
    data: Any = None

    @property
    def id(self) -> str:
        return self.visit.id


@dataclass
class SessionResult:
    """How a session went: its `outcome` (OUTCOMES), the reports of the places visited, the ids
    skipped as done before, and the exception that ended it (None when it finished or was
    ended by the places running out)."""

    outcome: str
    reports: list[VisitReport] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    error: BaseException | None = None


class SessionListener(Protocol):
    """What a session tells those who follow it, in this order: `started` once; per place
    `place_started`, `perceived` (when perception has spoken; not for a place given its label),
    `decided` (before the behaviour runs), `place_done`; then `stopping` (before the save) and
    `ended` (after it, the state folder given back; the robot still there). Subclass it and
    override what you need: every event does nothing by default."""

    def started(self, agent: Agent) -> None:
        """The session begins with this agent (its KB, its progress)."""

    def place_started(self, place: Place) -> None:
        """`place` is visited now (not one skipped as done before)."""

    def perceived(self, report: VisitReport) -> None:
        """The scene model's guess, before the person is asked."""

    def decided(self, report: VisitReport) -> None:
        """The place's decisions, before the behaviour runs."""

    def place_done(self, place: Place, report: VisitReport) -> None:
        """The place is done and saved."""

    def stopping(self, outcome: str, error: BaseException | None) -> None:
        """The session stops (`outcome`; `error` what stopped it, if anything): saved next."""

    def ended(self, result: SessionResult) -> None:
        """The session is over and saved."""


@runtime_checkable
class ShowsScenes(Protocol):
    """A robot that is put in front of a place's frames rather than taken there (the simulated
    Pepper: `SimRobot.show`); resolved once, when the session is made."""

    def show(self, source: Any) -> None: ...


class _All(SessionListener):
    """The listeners, each told in turn, in the order given."""

    def __init__(self, listeners: Sequence[SessionListener]) -> None:
        self.listeners = list(listeners)

    def started(self, agent: Agent) -> None:
        for one in self.listeners:
            one.started(agent)

    def place_started(self, place: Place) -> None:
        for one in self.listeners:
            one.place_started(place)

    def perceived(self, report: VisitReport) -> None:
        for one in self.listeners:
            one.perceived(report)

    def decided(self, report: VisitReport) -> None:
        for one in self.listeners:
            one.decided(report)

    def place_done(self, place: Place, report: VisitReport) -> None:
        for one in self.listeners:
            one.place_done(place, report)

    def stopping(self, outcome: str, error: BaseException | None) -> None:
        for one in self.listeners:
            one.stopping(outcome, error)

    def ended(self, result: SessionResult) -> None:
        for one in self.listeners:
            one.ended(result)


def outcome_of(exc: BaseException) -> str:
    """The outcome an exception that stopped a session stands for (the module docstring)."""
    if isinstance(exc, (SessionInterrupted, KeyboardInterrupt)):
        return "interrupted"
    if isinstance(exc, (EOFError, SessionEnded)):
        return "ended"
    if isinstance(exc, RobotConnectionError):
        return "lost"
    return "failed"


class Session:
    """Runs a tour of places on an agent, for every front end (`normbot run`, `normbot scenario
    run`, the demo, the tests); see the module docstring."""

    def __init__(self, agent: Agent, listeners: Sequence[SessionListener] = ()) -> None:
        self.agent = agent
        self.listener = _All(listeners)
        robot = agent.robot
        self._shows: ShowsScenes | None = robot if isinstance(robot, ShowsScenes) else None

    def run(self, places: Iterable[Place], *, end: str = "finished", keep_reports: bool = True) -> SessionResult:
        """Visit each place not done before; `end`: the outcome when the places run out
        ("finished" for a tour, "ended" for a live session that the person ended).
        `keep_reports=False`: the result keeps no report (a live session's memory does not grow
        with its places; the listeners have seen each)."""
        if end not in OUTCOMES:
            raise ValueError(f"end must be one of {OUTCOMES}, got {end!r}")
        result = SessionResult("failed")
        agent, listener = self.agent, self.listener
        try:
            try:
                listener.started(agent)
                for place in places:
                    if place.id in agent.done:  # the result says so (the event log did not, and does not)
                        result.skipped.append(place.id)
                        continue
                    if place.source is not None:
                        if self._shows is None:
                            raise RobotError(f"location {place.id}: this robot is taken to its places; "
                                             "it cannot be shown their frames")
                        self._shows.show(place.source)
                    listener.place_started(place)
                    report = agent.visit(place.visit, policy=place.policy, listener=listener)
                    if keep_reports:
                        result.reports.append(report)
                    listener.place_done(place, report)
                result.outcome = end
            except BaseException as exc:
                result.outcome, result.error = outcome_of(exc), exc
                listener.stopping(result.outcome, exc)
                if result.outcome == "failed":
                    raise
            else:
                listener.stopping(result.outcome, None)
            finally:
                try:
                    agent.stop(close_events=True)
                finally:
                    listener.ended(result)  # saved first: a summary counts what is on disk
        finally:
            if agent.robot is not None:
                agent.robot.close()  # py_trees' terminate: given back however the session ended
        return result


# -- place sources ------------------------------------------------------------------------------
def tour_places(visits: Iterable[Visit]) -> Iterator[Place]:
    """The places of a list of visits, as they are (a test's tour)."""
    for visit in visits:
        yield Place(visit)


def photo_tour(tour: Sequence[tuple[str, str]], sources: dict[str, Any], behaviour: list) -> Iterator[Place]:
    """A photo tour's places: (id, folder or video) in order, each shown its checked frame source."""
    for vid, where in tour:
        yield Place(Visit(vid, behaviour=behaviour), where=where, source=sources[vid])


def live_places(read_line: Callable[[str], str], first: int, behaviour: list, *,
                source: Callable[[str], Any] | None = None, piped: bool = False,
                err: TextIO | None = None) -> Iterator[Place]:
    """The places of a live session, numbered on from the `first` places done before
    (`loc-<n>`), each asked for when the one before is done.

    With `source` (a robot that is shown its scenes), the person names a folder of photos or a
    video for each (empty: the session ends); one that cannot be read is said and asked again.
    Without, the robot is taken to each place, and Enter says it is there (q ends the session);
    `piped` (answers piped in, not typed): the first place is where the robot stands, so the
    first line answers its first question instead of this prompt."""
    n = first
    while True:
        where = ""
        if source is not None:
            where = read_line("\nA folder of photos or a video for the next place (empty to stop): ").strip()
            if not where:
                return
            from normbot.errors import PerceptionError

            try:
                frames = source(where)
            except PerceptionError as exc:
                print(f"normbot: {exc}; try again", file=err or sys.stderr)
                continue
        else:
            frames = None
            if not (n == first and piped) and \
                    read_line("\nTake me to the next place and press Enter (q to stop): ").strip().lower() == "q":
                return
        n += 1
        yield Place(Visit(f"loc-{n}", behaviour=behaviour), where=where, source=frames)


def scenario_places(locations: Iterable[Any]) -> Iterator[Place]:
    """A scenario's locations (agent.scenario_schema.Location) as places: each its visit, its own
    scripted questions as its policy, the location itself as the place's data."""
    from dialogue import ScriptedPolicy

    for loc in locations:
        yield Place(loc.visit, policy=ScriptedPolicy(loc.questions) if loc.questions else None, data=loc)


__all__ = ["OUTCOMES", "Place", "Session", "SessionListener", "SessionResult", "ShowsScenes", "live_places",
           "outcome_of", "photo_tour", "scenario_places", "tour_places"]

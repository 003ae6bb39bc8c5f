"""What each part of the page holds: the JSON the robot sends and static/app.js draws.

One TypedDict per part of the `LiveView` (view.py), in `PART_TYPES` (the parts, in the order
the page receives them at once); the publisher (publisher.py) and the agent's side
(agent/webview.py) build them, and app.js's `draw` table draws them (a test parses it and checks
the part names and the keys it reads against these). The "location" part has one builder,
`location_part`. Plain typing only: importing this costs nothing.
"""

from __future__ import annotations

from typing import Any, Literal, TypedDict


class _SessionPartKeys(TypedDict):
    """SessionPart's keys always sent."""

    title: str
    state: Literal["running", "ended"]
    token: bool
    id: str


class SessionPart(_SessionPartKeys, total=False):
    """The session: its title, whether it runs, whether a token is needed, its id (a page tells
    a restarted session by it) and, once ended, why."""

    reason: str


class Answered(TypedDict):
    """Who answered a question (page, keyboard, speech), what, and which page (its own id)."""

    by: str
    reply: str | None
    client: str | None


class _QuestionPartKeys(TypedDict):
    """QuestionPart's keys always sent."""

    id: str
    text: str
    kind: Literal["yesno", "name", "text"]
    about: dict[str, Any] | None
    open: bool
    answered: Answered | None
    labels: list[str]
    place: str | None


class QuestionPart(_QuestionPartKeys, total=False):
    """The open (or last answered) question (board.OpenQuestion.as_dict), the known place names,
    for a name question the room types shown first, and the place it was asked at."""

    common: list[str]


class _StatusPartKeys(TypedDict):
    """StatusPart's keys always sent."""

    text: str | None


class StatusPart(_StatusPartKeys, total=False):
    """What the robot is doing, or (prompt) what it waits for at its keyboard."""

    prompt: bool


class LocationPart(TypedDict):
    """The place: its id, the scene guess and its distance, its label, whether it is new to the
    robot (None: not known yet)."""

    id: str
    prediction: str | None
    distance: float | None
    label: str | None
    new: bool | None


class FramePart(TypedDict):
    """The latest camera frame's version and size (the page fetches /api/frame), and its place."""

    version: int
    width: int
    height: int
    place: str | None


class DecisionItem(TypedDict):
    """One action's decision (agent.reasoner.Decision.to_dict) and its phrase in words."""

    action: str
    status: str
    permitted: bool
    rule: str
    P: list[float]
    O: list[float]
    reason: str
    detail: str
    prior: Any
    phrase: str


class DecisionsPart(TypedDict):
    """The six decisions at a place (`location`), for its context."""

    location: str
    context: str | None
    items: list[DecisionItem]


class TableCell(TypedDict):
    """A cell of `normbot kb show`, with its interval for its colour (None: never asked)."""

    text: str
    bel: float | None
    pl: float | None
    inherited: bool
    prior: str | None  # a new place's prior alone: where it comes from ("like the bedroom and the office")


class TableRow(TypedDict):
    """An action's row of the norm table."""

    action: str
    phrase: str
    cells: list[TableCell]


class OperatorTable(TypedDict):
    """The norm table for one operator: its name, the contexts (columns: the latest places and
    the one the robot is at, summary.shown_contexts), the rows, and how many other places the
    robot knows (`normbot kb show` lists them)."""

    name: str
    contexts: list[str]
    rows: list[TableRow]
    more: int


class TablePart(TypedDict):
    """The norm table per operator ("P", "O", "F")."""

    operators: dict[str, OperatorTable]


class CurvePoint(TypedDict):
    """One place of the learning curve: the share settled after it, and whether the guess was right."""

    location: str
    label: str | None
    new: bool | None
    prediction: str | None
    prediction_right: bool | None
    settled: float
    questions: int


class CurvePart(TypedDict):
    """The learning curve's latest points."""

    points: list[CurvePoint]


class _LogLineKeys(TypedDict):
    """LogLine's keys always sent."""

    who: str
    text: str


class LogLine(_LogLineKeys, total=False):
    """A line of the dialogue: who said it, what, and (for an answer) where it was given."""

    by: str | None


class Visit(TypedDict):
    """A place in the summary: its label, whether it was new, the guess and whether it was right."""

    location: str
    label: str | None
    new: bool | None
    prediction: str | None
    right: bool | None


class SummaryPart(TypedDict):
    """The session's end: how it ended, places, questions, norms learned, guesses, the latest
    visits (and how many earlier), and the people who contradict each other."""

    outcome: str
    places: int
    questions: int
    norms_new: int
    norms: int
    recognised: int
    guessed: int
    visits: list[Visit]
    earlier: int
    disagreements: list[str]


class RoomsPart(TypedDict):
    """The room-type vocabulary a name question offers (set once)."""

    rooms: list[str]


class ForgetPart(TypedDict):
    """The page's "forget the last place" (forget.py): the last place the robot finished and its
    label, whether this session offers forgetting, whether it can be done now (the robot idle),
    and the correction's id once it was forgotten."""

    place: str | None
    label: str | None
    offered: bool
    ready: bool
    forgotten: str | None


#: Each part of the page, in the order a page receives them at once, with what it holds ("log"
#: is a list of lines).
PART_TYPES: dict[str, Any] = {
    "session": SessionPart, "question": QuestionPart, "status": StatusPart, "location": LocationPart,
    "frame": FramePart, "decisions": DecisionsPart, "table": TablePart, "curve": CurvePart, "log": list[LogLine],
    "summary": SummaryPart, "rooms": RoomsPart, "forget": ForgetPart,
}


def location_part(place_id: str, prediction: str | None = None, distance: float | None = None,
                  label: str | None = None, new: bool | None = None) -> LocationPart:
    """The "location" part (the one place it is built): what is known of the place so far."""
    return {"id": place_id, "prediction": prediction, "distance": distance, "label": label, "new": new}

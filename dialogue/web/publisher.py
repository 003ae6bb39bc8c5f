"""`PagePublisher`: what the page shows, put on its `LiveView` (each part a plain dict, typed in schema.py).

The open question (republished after every change on the `AnswerBoard`, from whichever thread
made it), the robot's words, its latest camera frame, the place, its six decisions, the norm
table of the KB it was given, the learning curve and, at the end, the session's summary. It
knows nothing of the server that sends these parts, nor of who answers.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any, Sequence

from ..questions import Question, Topic
from .board import AnswerBoard, OpenQuestion
from .forget import LastPlace
from .schema import CurvePoint, DecisionsPart, LocationPart, SummaryPart, location_part
from .summary import name_choices, question_kind, rooms_view, table_view, topic_view
from .view import LiveView

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB


class PagePublisher:
    """Publishes the session to `view`; `kb`: the knowledge base whose norm table the page shows."""

    def __init__(self, view: LiveView, board: AnswerBoard, kb: "NormKB | None" = None,
                 last_place: LastPlace | None = None) -> None:
        self.view, self.board, self.kb = view, board, kb
        self._labels: list[str] = []  # the known place names, as of the open question
        self._showing = threading.Lock()  # one question published at a time (see _show_question)
        self._placed: tuple[str | None, str | None] = (None, None)  # (question id, the place it was asked at)
        board.listeners.append(self._show_question)
        #: The page's "forget the last place" (forget.py): offered once the agent's side gives its handler.
        self.last_place = last_place if last_place is not None else LastPlace(view)
        self.last_place.refresh = self.refresh_table
        if view.get("rooms") is None:
            view.set("rooms", rooms_view())  # once: a name question carries only the few shown first

    # -- the dialogue -----------------------------------------------------------------------------
    def said(self, text: str) -> None:
        """The robot said `text` (no reply expected)."""
        self.view.log("robot", text)
        self.view.set("status", {"text": text})

    def question(self, text: str, about: Topic | None) -> OpenQuestion:
        """Put the question `text` (about `about`) on the board, and the page around it: the norm
        table as it is now, the known names, the place's name once a norm question settles it."""
        place = self.view.get("location")
        if isinstance(about, Question) and place and place.get("label") != about.context:
            self.view.set("location", {**place, "label": about.context})  # the place's name is settled
        self.refresh_table()  # (after: the table shows the place the robot is at, summary.shown_contexts)
        self._labels = list(self.kb.read.contexts) if self.kb is not None else []
        self.view.set("status", {"text": None})  # the question says what the robot wants now
        self.view.log("robot", text)
        return self.board.open(text, question_kind(about), topic_view(about))

    def answered(self, reply: str, by: str | None) -> None:
        """The human's `reply`, and who gave it."""
        self.view.log("human", reply, by=by)

    # -- what the page shows besides the question -------------------------------------------------
    def refresh_table(self) -> None:
        """Show the KB's norm table as it is now: the latest places and the one the robot is at
        (summary.shown_contexts)."""
        if self.kb is not None:
            here = (self.view.get("location") or {}).get("label")
            self.view.set("table", table_view(self.kb, here if isinstance(here, str) else None))

    def show_frame(self, image: Any) -> None:
        """The robot's latest camera frame (H x W x 3 RGB uint8), at the place it is at now."""
        self.view.set_frame(image, place=(self.view.get("location") or {}).get("id"))

    def show_status(self, text: str) -> None:
        """What the robot is doing ("looking around", ...)."""
        self.view.set("status", {"text": text})

    def show_location(self, location: LocationPart) -> None:
        """The place: {"id", "prediction", "distance", "label", "new"} (what is known so far)."""
        self.view.set("location", location)

    def show_decisions(self, decisions: DecisionsPart) -> None:
        """{"location", "context", "items": [{"action", "status", "permitted", "reason", "P", "O"}]}."""
        self.view.set("decisions", decisions)
        self.refresh_table()

    def begin_place(self, place_id: str) -> None:
        """The robot goes on to the place `place_id`: the page says it is looking around, and
        shows neither the last place's question nor its camera frame as this one's. The last
        place's decisions stay, named as that place's (the page says so), until this place's
        come: its reasons stay readable while the robot moves on (on a phone, the only place
        they are seen)."""
        self.view.set("location", location_part(place_id))
        self.view.set("status", {"text": "Looking around the next place"})

    def show_prompt(self, prompt: str | None) -> None:
        """The robot waits at its keyboard for `prompt` ("Take me to the next place and press
        Enter"): the page says what the person should do; None: it no longer waits."""
        text = None if prompt is None else prompt.strip().rstrip(":").strip()
        self.last_place.idle(prompt is not None)  # back to work: after a forget in flight
        self.view.set("status", {"text": text, "prompt": text is not None})

    def show_summary(self, summary: SummaryPart) -> None:
        """The session is over: no answer is taken from now on, and every page shows `summary`
        ({"outcome", "places", "questions", "norms", ...}: agent.webview.WebView.finish) until
        the server closes; a page opened or reloaded meanwhile shows it too."""
        self.board.close(f"the session is over ({summary.get('outcome', 'ended')})")
        self.view.set("summary", summary)
        self.last_place.idle(True)  # the robot does nothing more: its last place may be forgotten

    def show_curve(self, points: Sequence[CurvePoint]) -> None:
        """The learning curve: one point per place (see agent.webview)."""
        self.view.set("curve", {"points": list(points)})
        if points:
            self.last_place.finished(points[-1]["location"], points[-1]["label"])

    def _show_question(self, question: OpenQuestion) -> None:
        """Publish `question` on the page, unless a newer one is on the board already.

        Called after each change, outside the board's lock, from whichever thread made it: the
        agent's (a new question) or the server's or the keyboard's (an answer). The agent may open
        the next question before the answer's thread publishes the answer; without this check
        the answered question would cover the open one and the page would wait for nothing."""
        with self._showing:
            current = self.board.current
            if current is not None and current.id != question.id:
                return  # stale: the newer question is (or is about to be) shown by its own call
            # the place it was asked at, noted when it opened (on the agent's thread, before it can move
            # on): the page tells the last place's answered question from the next place's by it
            if self._placed[0] != question.id:
                self._placed = (question.id, (self.view.get("location") or {}).get("id"))
            place = self._placed[1]
            choices = name_choices(self._labels) if question.kind in ("name", "text") else {"labels": self._labels}
            self.view.set("question", {**question.as_dict(), **choices, "place": place})  # a schema.QuestionPart

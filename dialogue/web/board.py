"""The answer board: the one open question, and the first answer to it from any channel.

The robot asks one question at a time. `AnswerBoard.open` gives it an id (random per session,
then counted: "3f9a1c.7"); the page, the keyboard and any other feeder `submit(id, reply, by)`;
the first submission to the open question wins and wakes `wait`. Everything else is refused
and counts nothing: a second tap or a replayed request for the same question
(`ALREADY_ANSWERED`), an answer to an earlier question or to an id this session never gave
(`STALE`), anything after `close` (`CLOSED`). The reply is kept as typed: it is parsed by the
dialogue (`parse_reply`, `normalise_label`) exactly as a reply typed at the terminal.

Thread-safe: the agent waits on the main thread, the web server and the keyboard submit from
their own threads. `wait` wakes every `poll_s` so Ctrl-C reaches the main thread at once.
"""

from __future__ import annotations

import secrets
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from normbot.errors import DialogueError

ACCEPTED = "accepted"
ALREADY_ANSWERED = "already-answered"
STALE = "stale"
CLOSED = "closed"

#: The longest reply a page may send (a place name or a sentence; the terminal has no need of more).
MAX_REPLY = 200


@dataclass
class OpenQuestion:
    """A question on the board: what the page shows, and how it was answered."""

    id: str
    text: str
    kind: str  # "yesno", "name" (a place's name, typed) or "text" (free: either)
    about: dict[str, Any] | None = None
    opened: float = field(default_factory=time.time)
    reply: str | None = None
    by: str | None = None  # "page", "keyboard", "speech", ...
    settled: bool = False  # the robot has the answer on disk (it said so: `settle`)
    client: str | None = None  # which page answered (the page's own random id)

    def as_dict(self) -> dict[str, Any]:
        """The question as the page receives it."""
        answered = None if self.by is None else {"by": self.by, "reply": self.reply, "client": self.client}
        return {"id": self.id, "text": self.text, "kind": self.kind, "about": self.about,
                "open": self.by is None, "answered": answered}


@dataclass(frozen=True)
class Submission:
    """What became of one submitted answer."""

    status: str  # ACCEPTED, ALREADY_ANSWERED, STALE or CLOSED
    question: OpenQuestion | None = None  # the question it was for (or the open one, for STALE)

    @property
    def accepted(self) -> bool:
        return self.status == ACCEPTED


def check_reply(reply: object) -> str:
    """A submitted reply as text, or DialogueError: text of 1 to MAX_REPLY characters, without
    control characters (a newline in a page's reply would forge a second terminal line)."""
    if not isinstance(reply, str):
        raise DialogueError(f"a reply must be text, got {type(reply).__name__}")
    text = reply.strip()
    if not text:
        raise DialogueError("the reply is empty")
    if len(text) > MAX_REPLY:
        raise DialogueError(f"the reply is {len(text)} characters long; at most {MAX_REPLY}")
    if any(ord(c) < 32 or 127 <= ord(c) < 160 for c in text):
        raise DialogueError("the reply holds control characters")
    return text


class AnswerBoard:
    """One open question at a time; the first answer wins (see the module docstring)."""

    def __init__(self, *, session: str | None = None) -> None:
        self.session = session or secrets.token_hex(3)
        self._count = 0
        self._current: OpenQuestion | None = None
        self._recent: dict[str, OpenQuestion] = {}  # the last few questions, by id (wait_settled)
        self._closed: str | None = None
        self._ended: BaseException | None = None  # raised in wait: end of input, ...
        self._cond = threading.Condition()
        self.listeners: list[Any] = []  # called with the question after each change (outside the lock)
        #: Set when a person closes the page's summary (POST /api/close, once the session is over):
        #: the robot's program stops keeping the page served (agent/commands/run.py, linger_on_page).
        self.dismissed = threading.Event()

    @property
    def current(self) -> OpenQuestion | None:
        """The latest question (open or answered), or None before the first."""
        with self._cond:
            return self._current

    def open(self, text: str, kind: str = "yesno", about: dict[str, Any] | None = None) -> OpenQuestion:
        """Put a new question on the board; any earlier one is now stale."""
        if kind not in ("yesno", "name", "text"):
            raise DialogueError(f"unknown question kind {kind!r}")
        with self._cond:
            if self._closed is not None:
                raise DialogueError(f"the answer board is closed: {self._closed}")
            self._count += 1  # the one before stays unsettled unless the robot said its answer is on disk
            question = self._current = OpenQuestion(f"{self.session}.{self._count}", text, kind, about)
            self._recent[question.id] = question  # a sender waiting on an earlier one still finds it
            while len(self._recent) > 8:
                self._recent.pop(next(iter(self._recent)))
            self._cond.notify_all()
        self._changed(question)
        return question

    def submit(self, question_id: str, reply: str, by: str, client: str | None = None) -> Submission:
        """Answer the question `question_id`; only the first answer to the open question counts."""
        text = check_reply(reply)
        with self._cond:
            question = self._current
            if self._closed is not None:
                return Submission(CLOSED, question)
            if question is None or question.id != question_id:
                return Submission(STALE, question)
            if question.by is not None:
                return Submission(ALREADY_ANSWERED, question)
            question.reply, question.by, question.client = text, by, client
            self._cond.notify_all()
        self._changed(question)
        return Submission(ACCEPTED, question)

    def submit_current(self, reply: str, by: str) -> Submission:
        """Answer whatever question is open now (the keyboard: a line answers what it sees)."""
        with self._cond:
            question = self._current
        if question is None or question.by is not None:
            return Submission(STALE, question)
        return self.submit(question.id, reply, by)

    def end_input(self, error: BaseException) -> None:
        """Make `wait` raise `error` (EOFError: the keyboard's end of input ends the session)."""
        with self._cond:
            self._ended = error
            self._cond.notify_all()

    def wait(self, question_id: str, *, timeout_s: float | None = None, poll_s: float = 0.2) -> OpenQuestion:
        """Block until `question_id` is answered; returns the answered question.

        Raises what `end_input` was given, DialogueError when the board closes or the question is
        no longer the open one, TimeoutError after `timeout_s`."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        with self._cond:
            while True:
                question = self._current
                if question is None or question.id != question_id:
                    raise DialogueError(f"question {question_id} is no longer on the board")
                if question.by is not None:
                    return question
                if self._ended is not None:
                    raise self._ended
                if self._closed is not None:
                    raise DialogueError(f"the answer board closed: {self._closed}")
                left = poll_s if deadline is None else min(poll_s, deadline - time.monotonic())
                if left <= 0:
                    raise TimeoutError(f"no answer to {question.text!r} within {timeout_s} s")
                self._cond.wait(left)

    @property
    def closed(self) -> bool:
        """Whether answers are refused now (the session is over)."""
        with self._cond:
            return self._closed is not None

    def close(self, reason: str = "the session ended") -> None:
        """Refuse every answer from now on and wake `wait`."""
        with self._cond:
            self._closed = reason
            self._cond.notify_all()

    def settle(self, question_id: str) -> None:
        """The robot has recorded the answer to `question_id` on disk: its sender may be told so."""
        with self._cond:
            if self._current is not None and self._current.id == question_id:
                self._current.settled = True
                self._cond.notify_all()

    def wait_settled(self, question_id: str, timeout_s: float) -> bool:
        """Block until the answer to `question_id` is on disk (settled: the robot said so); False
        after `timeout_s`, when the session closed first, or when the robot moved on to its next
        question without saying so (a reply asked again because it was not understood, a read-back
        answered no): the page is told "recorded" only for what is on disk."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            target = self._recent.get(question_id)
            while True:
                if target is None:
                    return False
                if target.settled:
                    return True
                if self._current is not target or self._closed is not None:  # moved on, unsettled: not on disk
                    return False
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)

    def _changed(self, question: OpenQuestion) -> None:
        for listener in list(self.listeners):
            listener(question)

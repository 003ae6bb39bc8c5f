"""`WebChannel`: the dialogue's Channel on the web page, beside the keyboard.

Each question is said through the inner channel as before (printed by the terminal channel,
spoken by Pepper's), put on the page (`PagePublisher.question`: an `AnswerBoard` question with
Yes / No / Don't know buttons or, for a place's name, a text field with the known names as
suggestions), and answered by whichever comes first: a tap on any open page, a line typed at
the keyboard (the `Keyboard` reader), or a yes or no heard (`listen`: Pepper's speech
recognition, stopped as soon as another answer came). The answer is returned as typed, so the
dialogue parses it exactly as a terminal reply; the page then shows who answered.

It is one of the page's four parts, each with one job, assembled once (`dialogue.web.open_web`,
or `agent.factory` for a session): `PageServer` (page_server.py: the server's lifecycle and the
page's address), `PagePublisher` (publisher.py: what the page shows), `Keyboard` (keyboard.py:
the lines typed) and this channel (the answers).
"""

from __future__ import annotations

import sys
import threading
from typing import Callable, Protocol, runtime_checkable

from normbot.errors import NormbotError, RobotConnectionError

from ..protocols import Channel, TakesVoice
from ..questions import Topic
from .board import AnswerBoard
from .keyboard import Keyboard, where
from .publisher import PagePublisher


@runtime_checkable
class HearsAnswers(Protocol):
    """A channel that can hear a spoken yes or no beside the page (`PepperChannel.listen`)."""

    def listen(self, stop: threading.Event | None = None) -> str | None:
        """A word heard, or None when nothing was heard or `stop` was set."""


class Printed:
    """The default inner channel: says the robot's words by printing them, as the terminal does."""

    def __init__(self, write: Callable[[str], None]) -> None:
        self.write = write

    def say(self, text: str) -> None:
        self.write(f"robot: {text}\n")


class WebChannel:
    """A Channel whose questions are answered on the web page, at the keyboard or aloud.

    inner: the channel that says the words (default: printed, as the terminal channel does);
    board: where the open question waits for its first answer; page: what the page shows;
    keyboard: the keyboard reader taking typed answers (None: none); listen: also take spoken
    yes/no answers: `listen(stop)` returns a word heard, or None when nothing was heard or `stop`
    was set (Pepper's speech recognition, `PepperChannel.listen`), called on a thread of its own
    after each yes/no question is said; a name is never listened for.
    """

    name = "web"

    def __init__(self, inner: Channel | None, board: AnswerBoard, page: PagePublisher, *,
                 keyboard: Keyboard | None = None, listen: Callable[[threading.Event], str | None] | None = None,
                 write: Callable[[str], None] | None = None) -> None:
        self.write = write or write_stdout
        self.inner = inner if inner is not None else Printed(self.write)
        self._voice = self.inner if isinstance(self.inner, TakesVoice) else None  # resolved once
        self.board, self.page, self.keyboard, self.listen = board, page, keyboard, listen
        self.answered = 0  # questions answered in this session (page, keyboard or aloud): the summary's count

    # -- the Channel protocol -----------------------------------------------------------------
    def say(self, text: str) -> None:
        """Say `text` through the inner channel, and show it."""
        self.page.said(text)
        self.inner.say(text)

    def ask(self, text: str) -> str:
        """Ask `text`, about nothing in particular (a free reply)."""
        return self.ask_about(text, None)

    def ask_about(self, text: str, about: Topic | None) -> str:
        """Put the question on the page and say it, return the first answer from the page or the keyboard.

        On the page first: Pepper takes seconds to say a question, and the tablet should not show
        the last one meanwhile (a tap while it speaks counts)."""
        question = self.page.question(text, about)
        self.inner.say(text)
        if self.keyboard is not None:
            self.write("> ")
            self.keyboard.offer(question.id)  # a line piped ahead of the question answers it now
        stop = threading.Event()
        ear = None
        if self.listen is not None and question.kind != "name":
            ear = threading.Thread(target=self._hear, args=(question.id, stop), name="normbot-listen", daemon=True)
            ear.start()
        try:
            answered = self.board.wait(question.id)
        finally:  # answered (by anyone), Ctrl-C or the end: the robot stops listening before it goes on
            stop.set()
            if ear is not None:
                ear.join(10.0)
        reply = answered.reply or ""
        self.answered += 1
        if answered.by != "keyboard":
            self.write(f"(answered {where(answered)}: {reply})\n")
        self.page.answered(reply, answered.by)
        return reply

    def recorded(self) -> None:
        """The dialogue has the last answer on disk: the page that sent it gets its 200 now."""
        question = self.board.current
        if question is not None:
            self.board.settle(question.id)

    def _hear(self, question_id: str, stop: threading.Event) -> None:
        """The listening thread: a word heard answers `question_id` unless someone was first. A
        lost robot ends the session (the agent's wait raises it); any other failure is said, and
        the question stays open for the page and the keyboard."""
        assert self.listen is not None
        try:
            word = self.listen(stop)
            if word:
                self.board.submit(question_id, word, "speech")
        except RobotConnectionError as exc:
            self.board.end_input(exc)
        except (NormbotError, RuntimeError, OSError) as exc:
            self.write(f"(speech recognition failed: {exc}; answer on the page or type it)\n")

    def set_voice(self, volume: Callable[[], float]) -> None:
        """Hand the agent's speech volume to the inner channel (Pepper's) when it takes one."""
        if self._voice is not None:
            self._voice.set_voice(volume)

    def read_line(self, prompt: str) -> str:
        """A line typed at the keyboard (the agent's prompts between places): through the
        keyboard's reader when it runs, else input(). The page says what the robot waits for
        meanwhile ("Take me to the next place and press Enter", at the robot's keyboard)."""
        self.page.show_prompt(prompt)
        try:
            if self.keyboard is not None:
                return self.keyboard.read_line(prompt)
            return input(prompt)
        finally:
            self.page.show_prompt(None)


def write_stdout(text: str) -> None:
    """Write `text` to standard output at once (the default `write` of the page's parts)."""
    sys.stdout.write(text)
    sys.stdout.flush()

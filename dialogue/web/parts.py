"""The web page's four parts, assembled once: `serve_page` (the server, and the keyboard reader
beside it), then `answer_on_page` (what the page shows, and the channel that takes the answers);
`open_web` does both at once. `agent.factory` takes the two steps apart, so that the page is
served (and a port in use fails) before the robot that will say the words is connected.
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, TextIO

from ..protocols import Channel
from ..questions import Topic
from .board import AnswerBoard
from .channel import WebChannel, write_stdout
from .keyboard import Keyboard, make_keyboard
from .publisher import PagePublisher
from .page_server import PageServer
from .view import LiveView

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB


@dataclass
class Served:
    """The page served, and the keyboard read beside it: what comes before the channel."""

    server: PageServer
    keyboard: Keyboard | None
    write: Callable[[str], None]


@dataclass
class WebParts:
    """The page's parts: `server` (lifecycle, address), `page` (what it shows), `channel` (the
    Channel the dialogue asks through), `keyboard` (the typed lines, or None). The whole may be
    handed where a Channel is wanted (`CHANNELS["web"]`): it asks and says through `channel`."""

    server: PageServer
    page: PagePublisher
    channel: WebChannel
    keyboard: Keyboard | None

    @property
    def board(self) -> AnswerBoard:
        return self.server.board

    @property
    def view(self) -> LiveView:
        return self.server.view

    def say(self, text: str) -> None:
        self.channel.say(text)

    def ask(self, text: str) -> str:
        return self.channel.ask(text)

    def ask_about(self, text: str, about: Topic | None) -> str:
        return self.channel.ask_about(text, about)

    def recorded(self) -> None:
        self.channel.recorded()

    def read_line(self, prompt: str) -> str:
        return self.channel.read_line(prompt)

    def start(self) -> str:
        """Serve the page and read the keyboard (if any); the page's `url`. Safe twice."""
        url = self.server.start()
        if self.keyboard is not None:
            self.keyboard.start()
        return url

    def close(self, reason: str = "the session ended") -> None:
        """Refuse further answers, tell every page the session ended, stop serving. Safe twice."""
        self.server.close(reason)

    def __enter__(self) -> "WebParts":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def serve_page(*, host: str = "127.0.0.1", port: int = 8080, require_token: bool | None = None,
               title: str = "normbot", keyboard: bool | None = None, stdin: TextIO | None = None,
               write: Callable[[str], None] | None = None, start: bool = True,
               token_source: Callable[[], str] | None = None) -> Served:
    """The page's server and the keyboard reader beside it (keyboard None: when `stdin`, default
    sys.stdin, is a terminal or a pipe), both started unless `start` is False (DialogueError when
    the address cannot be served); `token_source` as PageServer's."""
    write = write or write_stdout
    server = PageServer(LiveView(), AnswerBoard(), host=host, port=port, require_token=require_token, title=title,
                        token_source=token_source)
    keys = make_keyboard(server.board, stdin if stdin is not None else sys.stdin, write, keyboard)
    if start:
        server.start()
        if keys is not None:
            keys.start()
    return Served(server, keys, write)


def answer_on_page(served: Served, inner: Channel | None = None, *, kb: "NormKB | None" = None,
                   listen: Callable[[threading.Event], str | None] | None = None) -> WebParts:
    """The page's publisher (showing `kb`'s norm table) and its channel, saying the words
    through `inner` (default: printed) and hearing through `listen` (see WebChannel)."""
    server = served.server
    page = PagePublisher(server.view, server.board, kb, last_place=server.last_place)
    channel = WebChannel(inner, server.board, page, keyboard=served.keyboard, listen=listen, write=served.write)
    return WebParts(server, page, channel, served.keyboard)


def open_web(inner: Channel | None = None, *, host: str = "127.0.0.1", port: int = 8080,
             require_token: bool | None = None, kb: "NormKB | None" = None, keyboard: bool | None = None,
             stdin: TextIO | None = None, write: Callable[[str], None] | None = None, title: str = "normbot",
             listen: Callable[[threading.Event], str | None] | None = None, start: bool = True,
             token_source: Callable[[], str] | None = None) -> WebParts:
    """Every part at once: the web page answering for `inner`, served unless `start` is False
    (then `start()` or `with` serves it)."""
    served = serve_page(host=host, port=port, require_token=require_token, title=title, keyboard=keyboard,
                        stdin=stdin, write=write, start=start, token_source=token_source)
    return answer_on_page(served, inner, kb=kb, listen=listen)
